// The summary of a sweep: per-controller statistics of each metric over the finished runs, the
// paired differences against the reference controller with percentile bootstrap intervals.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <fmt/format.h>

#include "cranelab/output_writer.h"
#include "cranelab/sweep.h"
#include "sweep_internal.h"

namespace cranelab {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The p-quantile of sorted values, linear between order statistics (Hyndman-Fan type 7, the
// default of numpy and R).
double quantile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return kNaN;
  const double h = (static_cast<double>(sorted.size()) - 1.0) * p;
  const auto lo = static_cast<std::size_t>(std::floor(h));
  const std::size_t hi = std::min(lo + 1, sorted.size() - 1);
  return sorted[lo] + (h - static_cast<double>(lo)) * (sorted[hi] - sorted[lo]);
}

bool finished(const SweepRecord& r) { return !r.invalid && r.status == SimulationStatus::kFinished; }

std::string status_of(const SweepRecord& r) {
  return r.invalid ? std::string("invalid_scenario") : std::string(to_string(r.status));
}

}  // namespace

SweepSummary summarize_sweep(const SweepPlan& plan, const std::vector<SweepRecord>& records) {
  SweepSummary s;
  const std::size_t nc = plan.controllers.size(), nm = plan.metrics.size();
  // [controller][sample] -> record index
  std::vector<std::vector<const SweepRecord*>> by(nc, std::vector<const SweepRecord*>(static_cast<std::size_t>(plan.samples), nullptr));
  for (const SweepRecord& r : records) by[static_cast<std::size_t>(r.controller)][static_cast<std::size_t>(r.sample)] = &r;

  for (std::size_t c = 0; c < nc; ++c) {
    std::vector<std::pair<std::string, int>> counts;
    for (const SweepRecord* r : by[c]) {
      if (r == nullptr) continue;
      const std::string key = status_of(*r);
      auto it = std::find_if(counts.begin(), counts.end(), [&](const auto& p) { return p.first == key; });
      if (it == counts.end()) counts.emplace_back(key, 1);
      else ++it->second;
    }
    std::sort(counts.begin(), counts.end());
    for (auto& [k, n] : counts) s.status_counts.emplace_back(plan.controllers[c].name + "/" + k, n);

    for (std::size_t m = 0; m < nm; ++m) {
      MetricSummary ms;
      ms.controller = plan.controllers[c].name;
      ms.metric = plan.metrics[m];
      std::vector<double> v;
      for (const SweepRecord* r : by[c]) {
        if (r == nullptr) continue;
        if (!finished(*r)) { ++ms.failed; continue; }
        ++ms.finished;
        if (std::isfinite(r->metrics[m])) v.push_back(r->metrics[m]);
      }
      std::sort(v.begin(), v.end());
      ms.values = static_cast<int>(v.size());
      if (v.empty()) {
        ms.mean = ms.std = ms.min = ms.q05 = ms.q25 = ms.median = ms.q75 = ms.q95 = ms.max = kNaN;
      } else {
        double sum = 0.0;
        for (double x : v) sum += x;
        ms.mean = sum / static_cast<double>(v.size());
        double ss = 0.0;
        for (double x : v) ss += (x - ms.mean) * (x - ms.mean);
        ms.std = v.size() > 1 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : 0.0;
        ms.min = v.front();
        ms.max = v.back();
        ms.q05 = quantile(v, 0.05);
        ms.q25 = quantile(v, 0.25);
        ms.median = quantile(v, 0.5);
        ms.q75 = quantile(v, 0.75);
        ms.q95 = quantile(v, 0.95);
      }
      s.metrics.push_back(ms);
    }
  }

  // Paired differences (controller - reference) over the samples where both runs finished.
  const auto ref_it = std::find_if(plan.controllers.begin(), plan.controllers.end(),
                                   [&](const SweepController& c) { return c.name == plan.reference; });
  const std::size_t ref = static_cast<std::size_t>(ref_it - plan.controllers.begin());
  for (std::size_t c = 0; c < nc; ++c) {
    if (c == ref) continue;
    for (std::size_t m = 0; m < nm; ++m) {
      PairedDifference pd;
      pd.controller = plan.controllers[c].name;
      pd.reference = plan.reference;
      pd.metric = plan.metrics[m];
      std::vector<double> d;
      for (int i = 0; i < plan.samples; ++i) {
        const SweepRecord* a = by[c][static_cast<std::size_t>(i)];
        const SweepRecord* b = by[ref][static_cast<std::size_t>(i)];
        if (a == nullptr || b == nullptr || !finished(*a) || !finished(*b)) continue;
        const double x = a->metrics[m] - b->metrics[m];
        if (std::isfinite(x)) d.push_back(x);
      }
      pd.pairs = static_cast<int>(d.size());
      if (d.empty()) {
        pd.mean = pd.ci_low = pd.ci_high = kNaN;
      } else {
        double sum = 0.0;
        for (double x : d) sum += x;
        pd.mean = sum / static_cast<double>(d.size());
        // Percentile bootstrap of the mean, with a stream fixed by the seed, controller and metric.
        std::uint64_t state = plan.seed ^ (0x9e3779b97f4a7c15ull * (c + 1)) ^ (0xbf58476d1ce4e5b9ull * (m + 1));
        std::vector<double> means(static_cast<std::size_t>(plan.bootstrap_resamples));
        for (double& mb : means) {
          double acc = 0.0;
          for (std::size_t k = 0; k < d.size(); ++k) acc += d[sweep_detail::bounded(state, d.size())];
          mb = acc / static_cast<double>(d.size());
        }
        std::sort(means.begin(), means.end());
        const double alpha = 1.0 - plan.confidence;
        pd.ci_low = quantile(means, alpha / 2.0);
        pd.ci_high = quantile(means, 1.0 - alpha / 2.0);
      }
      s.paired.push_back(pd);
    }
  }
  return s;
}

void write_sweep_summary(const SweepPlan& plan, const std::vector<SweepRecord>& records,
                         const std::filesystem::path& dir) {
  const SweepSummary s = summarize_sweep(plan, records);
  toml::table j;
  j.insert("sweep", plan.name);
  j.insert("source", plan.source);
  j.insert("base", plan.base_path.string());
  if (!plan.description.empty()) j.insert("description", plan.description);
  j.insert("fingerprint", plan.fingerprint);
  j.insert("design", plan.design);
  j.insert("seed", static_cast<int64_t>(plan.seed));
  j.insert("samples", plan.samples);
  j.insert("runs", plan.runs());
  j.insert("runs_recorded", static_cast<int64_t>(records.size()));
  j.insert("reference", plan.reference);
  j.insert("confidence", plan.confidence);
  j.insert("bootstrap_resamples", plan.bootstrap_resamples);
  toml::array controllers, factors, metrics;
  for (const SweepController& c : plan.controllers) controllers.push_back(c.name);
  for (const SweepFactor& f : plan.factors) {
    toml::table ft;
    ft.insert("name", f.name);
    ft.insert("key", f.key);
    const char* kinds[] = {"range", "log_range", "scale", "levels"};
    ft.insert("kind", kinds[static_cast<int>(f.kind)]);
    if (f.kind == SweepFactor::Kind::kLevels) {
      toml::array lv;
      for (double v : f.levels) lv.push_back(v);
      ft.insert("levels", lv);
    } else {
      ft.insert("low", f.low);
      ft.insert("high", f.high);
    }
    factors.push_back(ft);
  }
  for (const std::string& m : plan.metrics) metrics.push_back(m);
  j.insert("controllers", controllers);
  j.insert("factors", factors);
  j.insert("metrics", metrics);
  toml::table counts;
  for (const auto& [key, n] : s.status_counts) {
    const auto slash = key.rfind('/');  // statuses have no '/'; controller names may
    const std::string c = key.substr(0, slash), st = key.substr(slash + 1);
    if (!counts.contains(c)) counts.insert(c, toml::table{});
    counts.get_as<toml::table>(c)->insert(st, n);
  }
  j.insert("status_counts", counts);
  toml::array summary, paired;
  std::string csv = "controller,metric,finished,failed,values,mean,std,min,q05,q25,median,q75,q95,max\n";
  for (const MetricSummary& m : s.metrics) {
    toml::table t;
    t.insert("controller", m.controller);
    t.insert("metric", m.metric);
    t.insert("finished", m.finished);
    t.insert("failed", m.failed);
    t.insert("values", m.values);
    for (auto [k, v] : {std::pair{"mean", m.mean}, {"std", m.std}, {"min", m.min}, {"q05", m.q05}, {"q25", m.q25},
                        {"median", m.median}, {"q75", m.q75}, {"q95", m.q95}, {"max", m.max}})
      t.insert(k, v);
    summary.push_back(t);
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n", m.controller, m.metric, m.finished, m.failed, m.values, m.mean,
                       m.std, m.min, m.q05, m.q25, m.median, m.q75, m.q95, m.max);
  }
  std::string pcsv = "controller,reference,metric,pairs,mean_difference,ci_low,ci_high\n";
  for (const PairedDifference& p : s.paired) {
    toml::table t;
    t.insert("controller", p.controller);
    t.insert("reference", p.reference);
    t.insert("metric", p.metric);
    t.insert("pairs", p.pairs);
    t.insert("mean_difference", p.mean);
    t.insert("ci_low", p.ci_low);
    t.insert("ci_high", p.ci_high);
    paired.push_back(t);
    pcsv += fmt::format("{},{},{},{},{},{},{}\n", p.controller, p.reference, p.metric, p.pairs, p.mean, p.ci_low, p.ci_high);
  }
  j.insert("summary", summary);
  j.insert("paired_differences", paired);
  std::ostringstream os;
  os << toml::json_formatter{j} << '\n';
  write_file_atomically(dir / "summary.csv", csv);
  write_file_atomically(dir / "paired.csv", pcsv);
  write_file_atomically(dir / "summary.json", os.str());
}

}  // namespace cranelab

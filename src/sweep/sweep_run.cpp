// Running a sweep: one run, batches, the thread pool, and the resumable runs.csv.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <sstream>
#include <thread>

#include <fmt/format.h>

#include "cranelab/crane_model.h"
#include "cranelab/output_writer.h"
#include "cranelab/sweep.h"
#include "sweep_internal.h"

namespace cranelab {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kInvalid = "invalid_scenario";

std::string quote_csv(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += "\"\"";
    else if (c == '\n' || c == '\r') out += ' ';
    else out += c;
  }
  return out + "\"";
}

// Splits one CSV line (no newline) into fields; quoted fields may hold commas and "" quotes.
std::optional<std::vector<std::string>> split_csv(std::string_view line) {
  std::vector<std::string> fields;
  std::string cur;
  bool quoted = false, in_quotes = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (in_quotes) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') { cur += '"'; ++i; }
      else if (c == '"') in_quotes = false;
      else cur += c;
    } else if (c == '"' && cur.empty() && !quoted) {
      in_quotes = quoted = true;
    } else if (c == ',') {
      fields.push_back(std::move(cur));
      cur.clear();
      quoted = false;
    } else {
      cur += c;
    }
  }
  if (in_quotes) return std::nullopt;
  fields.push_back(std::move(cur));
  return fields;
}

std::optional<double> to_double(const std::string& s) {
  if (s.empty()) return std::nullopt;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size()) return std::nullopt;
  return v;
}

}  // namespace

std::vector<std::string> closed_loop_metric_names(const Scenario& scenario) {
  const CraneModel model(scenario.plant);
  const std::unique_ptr<Controller> controller = make_controller(scenario);
  if (controller == nullptr) return {};
  return Simulator(model, *controller, scenario.loop, scenario.simulation).metric_names();
}

SweepRecord run_sweep_item(const SweepPlan& plan, int run) {
  const int controllers = static_cast<int>(plan.controllers.size());
  SweepRecord r;
  r.run = run;
  r.sample = run / controllers;
  r.controller = run % controllers;
  r.metrics.assign(plan.metrics.size(), std::numeric_limits<double>::quiet_NaN());
  try {
    const Scenario scenario = sweep_scenario(plan, run);
    // The metrics are all a sweep keeps of a run: no rows.
    const SimulationResult result = simulate_scenario(scenario, Recording::kMetricsOnly);
    r.status = result.status;
    r.reason = result.reason;
    r.final_time = result.final_time;
    r.simulated_time = result.final_time;
    for (std::size_t m = 0; m < plan.metrics.size(); ++m)
      for (const auto& [name, value] : result.metrics)
        if (name == plan.metrics[m]) r.metrics[m] = value;
  } catch (const SweepError& e) {
    // A sampled crane the scenario rules reject (e.g. a negative mass from a wide range) is a
    // result of the sweep too: recorded, never dropped.
    r.invalid = true;
    r.reason = e.what();
  } catch (const ScenarioError& e) {
    r.invalid = true;
    r.reason = e.what();
  } catch (const std::exception& e) {
    // Anything else (a controller or integrator refusing the sampled crane) is recorded as well,
    // and says that it was not the scenario rules.
    r.invalid = true;
    r.reason = std::string("error while running: ") + e.what();
  }
  return r;
}

std::vector<SweepRecord> run_sweep_items(const SweepPlan& plan, int begin, int end) {
  if (begin < 0 || end > plan.runs() || begin > end)
    throw SweepError(fmt::format("{}: runs [{}, {}) are outside 0..{}", plan.source, begin, end, plan.runs()));
  std::vector<SweepRecord> out;
  out.reserve(static_cast<std::size_t>(end - begin));
  for (int k = begin; k < end; ++k) out.push_back(run_sweep_item(plan, k));
  return out;
}

std::string sweep_csv_header(const SweepPlan& plan) {
  std::string h = "run,sample,controller";
  for (const SweepFactor& f : plan.factors) h += "," + f.name;
  h += ",status,final_time";
  for (const std::string& m : plan.metrics) h += "," + m;
  return h + ",reason";
}

std::string sweep_csv_row(const SweepPlan& plan, const SweepRecord& r) {
  std::string row = fmt::format("{},{},{}", r.run, r.sample, plan.controllers[static_cast<std::size_t>(r.controller)].name);
  for (double v : plan.values[static_cast<std::size_t>(r.sample)]) row += fmt::format(",{}", v);
  row += fmt::format(",{},{}", r.invalid ? kInvalid : to_string(r.status), r.final_time);
  for (double v : r.metrics) row += fmt::format(",{}", v);
  return row + "," + quote_csv(r.reason);
}

std::optional<SweepRecord> parse_sweep_csv_row(const SweepPlan& plan, std::string_view line) {
  const auto fields = split_csv(line);
  const std::size_t nf = plan.factors.size(), nm = plan.metrics.size();
  if (!fields || fields->size() != 3 + nf + 2 + nm + 1) return std::nullopt;
  const auto& f = *fields;
  SweepRecord r;
  const auto run = to_double(f[0]), sample = to_double(f[1]), final_time = to_double(f[4 + nf]);
  if (!run || !sample || !final_time) return std::nullopt;
  r.run = static_cast<int>(*run);
  if (r.run < 0 || r.run >= plan.runs()) return std::nullopt;
  const int controllers = static_cast<int>(plan.controllers.size());
  r.sample = r.run / controllers;
  r.controller = r.run % controllers;
  if (*sample != r.sample || f[2] != plan.controllers[static_cast<std::size_t>(r.controller)].name) return std::nullopt;
  for (std::size_t j = 0; j < nf; ++j)  // the row's factor values are this plan's
    if (f[3 + j] != fmt::format("{}", plan.values[static_cast<std::size_t>(r.sample)][j])) return std::nullopt;
  const std::string& status = f[3 + nf];
  if (status == kInvalid) {
    r.invalid = true;
  } else {
    const auto s = status_from_string(status);
    if (!s) return std::nullopt;
    r.status = *s;
  }
  r.final_time = r.simulated_time = *final_time;
  for (std::size_t m = 0; m < nm; ++m) {
    const auto v = to_double(f[5 + nf + m]);
    if (!v) return std::nullopt;
    r.metrics.push_back(*v);
  }
  r.reason = f.back();
  return r;
}

// ---------------------------------------------------------------------------------------------
// SweepWriter

SweepWriter::SweepWriter(const SweepPlan& plan, fs::path dir, bool resume) : plan_(plan), dir_(std::move(dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw SweepError(fmt::format("cannot create the results directory {}: {}", dir_.string(), ec.message()));
  const fs::path partial = dir_ / "runs.csv.partial", stamp = dir_ / "runs.csv.partial.plan",
                 complete = dir_ / "runs.csv", plan_json = dir_ / "plan.fingerprint";
  const std::string header = sweep_csv_header(plan_);

  // Rows of an earlier call of the same plan: a complete runs.csv or an interrupted partial file.
  auto read_rows = [&](const fs::path& file) -> std::pair<std::vector<SweepRecord>, std::uintmax_t> {
    std::ifstream in(file, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::vector<SweepRecord> rows;
    std::size_t pos = text.find('\n');
    if (pos == std::string::npos) return {std::move(rows), std::uintmax_t{0}};  // no complete header yet
    if (text.substr(0, pos) != header)
      throw SweepError(fmt::format("{}: its header is not this sweep's ({}); remove it or choose another output directory",
                                   file.string(), header));
    std::uintmax_t good = pos + 1;
    while (true) {
      const std::size_t next = text.find('\n', pos + 1);
      if (next == std::string::npos) break;  // a torn last line (killed while writing) is dropped
      auto r = parse_sweep_csv_row(plan_, std::string_view(text).substr(pos + 1, next - pos - 1));
      if (!r || r->run != static_cast<int>(rows.size())) break;
      rows.push_back(std::move(*r));
      good = next + 1;
      pos = next;
    }
    return {std::move(rows), good};
  };
  auto stamp_of = [](const fs::path& p) {
    std::ifstream in(p);
    std::string s;
    std::getline(in, s);
    return s;
  };
  auto different_plan = [&](const fs::path& file, const std::string& found) {
    return SweepError(fmt::format("{} holds the rows of another sweep plan (fingerprint {}, this plan {}); "
                                  "remove it or choose another output directory",
                                  file.string(), found.empty() ? "missing" : found, plan_.fingerprint));
  };

  if (!resume) {
    // A fresh start: no rows of an earlier call survive, complete or not.
    for (const fs::path& f : {partial, stamp, complete, plan_json}) fs::remove(f, ec);
  }
  // A complete runs.csv of this plan: nothing left to run. Its fingerprint is in plan.fingerprint,
  // or still in the partial stamp if the previous call stopped between the rename and that write.
  if (resume && fs::exists(complete) && (fs::exists(plan_json) || fs::exists(stamp))) {
    const std::string found = stamp_of(fs::exists(plan_json) ? plan_json : stamp);
    if (found != plan_.fingerprint) throw different_plan(complete, found);
    auto [rows, good] = read_rows(complete);
    if (static_cast<int>(rows.size()) == plan_.runs()) {
      records_ = std::move(rows);
      write_file_atomically(plan_json, plan_.fingerprint + "\n");
      fs::remove(stamp, ec);
      finished_ = true;  // finish() rewrites the summary
      return;
    }
  }
  if (resume && fs::exists(partial)) {
    const std::string found = stamp_of(stamp);
    if (found != plan_.fingerprint) throw different_plan(partial, found);
    auto [rows, good] = read_rows(partial);
    records_ = std::move(rows);
    if (good == 0) {
      file_ = std::fopen(partial.c_str(), "wb");
      if (file_ != nullptr) std::fputs((header + "\n").c_str(), file_);
    } else {
      fs::resize_file(partial, good, ec);
      if (ec) throw SweepError(fmt::format("cannot truncate {}: {}", partial.string(), ec.message()));
      file_ = std::fopen(partial.c_str(), "ab");
    }
  } else {
    write_file_atomically(stamp, plan_.fingerprint + "\n");
    file_ = std::fopen(partial.c_str(), "wb");
    if (file_ != nullptr) std::fputs((header + "\n").c_str(), file_);
  }
  if (file_ == nullptr) throw SweepError(fmt::format("cannot write {}: {}", partial.string(), std::strerror(errno)));
  std::fflush(file_);
}

SweepWriter::~SweepWriter() {
  if (file_ != nullptr) std::fclose(file_);
}

void SweepWriter::append(const std::vector<SweepRecord>& batch) {
  if (finished_ && !batch.empty()) throw SweepError("SweepWriter::append after the sweep is complete");
  std::string text;
  for (const SweepRecord& r : batch) {
    if (r.run != done() + static_cast<int>(&r - batch.data()))
      throw SweepError(fmt::format("SweepWriter::append: run {} out of order (next is {})", r.run,
                                   done() + static_cast<int>(&r - batch.data())));
    text += sweep_csv_row(plan_, r);
    text += '\n';
  }
  if (std::fwrite(text.data(), 1, text.size(), file_) != text.size() || std::fflush(file_) != 0)
    throw SweepError(fmt::format("cannot write {}: {}", (dir_ / "runs.csv.partial").string(), std::strerror(errno)));
  records_.insert(records_.end(), batch.begin(), batch.end());
}

const std::vector<SweepRecord>& SweepWriter::finish() {
  if (done() != plan_.runs())
    throw SweepError(fmt::format("SweepWriter::finish: {} of {} runs written", done(), plan_.runs()));
  if (!finished_) {
    std::fclose(file_);
    file_ = nullptr;
    std::error_code ec;
    fs::rename(dir_ / "runs.csv.partial", dir_ / "runs.csv", ec);
    if (ec) throw SweepError(fmt::format("cannot rename {}: {}", (dir_ / "runs.csv.partial").string(), ec.message()));
    write_file_atomically(dir_ / "plan.fingerprint", plan_.fingerprint + "\n");
    fs::remove(dir_ / "runs.csv.partial.plan", ec);
    finished_ = true;
  }
  write_sweep_summary(plan_, records_, dir_);
  return records_;
}

// ---------------------------------------------------------------------------------------------
// The thread pool: workers claim run indices in order; the calling thread commits finished runs
// in run order, so the file is the same for any number of threads.

SweepOutcome run_sweep(const SweepPlan& plan, const SweepOptions& options) {
  SweepOutcome out;
  std::optional<SweepWriter> writer;
  int first = 0;
  if (!options.output.empty()) {
    writer.emplace(plan, options.output, options.resume);
    first = writer->done();
    out.resumed = first;
  }
  const int total = plan.runs();
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::optional<SweepRecord>> slots(static_cast<std::size_t>(total - first));
  std::mutex mutex;
  std::condition_variable ready;
  int next = first, running = 0;
  constexpr std::chrono::milliseconds kWakeInterval{10};
  auto last_wake = std::chrono::steady_clock::time_point{};  // the first finished run wakes it
  const int threads = std::max(1, std::min(options.threads > 0 ? options.threads
                                                               : static_cast<int>(std::thread::hardware_concurrency()),
                                           std::max(1, total - first)));
  auto stopped = [&] { return options.stop != nullptr && options.stop->load(); };
  auto worker = [&] {
    while (true) {
      int k;
      {
        std::lock_guard lock(mutex);
        if (next >= total || stopped()) return;
        k = next++;
        ++running;
      }
      SweepRecord r = run_sweep_item(plan, k);
      bool wake;
      {
        std::lock_guard lock(mutex);
        slots[static_cast<std::size_t>(k - first)] = std::move(r);
        --running;
        // The committing thread is woken when everything claimed is done, and otherwise at most
        // every kWakeInterval: a wake per run of ~1 ms took about 2 % of two busy cores
        // (docs/performance.md, fourteenth session). It also wakes by itself every 200 ms.
        const auto now = std::chrono::steady_clock::now();
        wake = ((next >= total || stopped()) && running == 0) || now - last_wake >= kWakeInterval;
        if (wake) last_wake = now;
      }
      if (wake) ready.notify_one();
    }
  };
  std::vector<std::jthread> pool;
  for (int i = 0; i < threads; ++i) pool.emplace_back(worker);

  std::vector<SweepRecord> committed;
  int commit = first, failures = 0;
  if (writer)
    for (const SweepRecord& r : writer->records()) failures += (r.invalid || r.status != SimulationStatus::kFinished);
  std::exception_ptr write_error, callback_error;
  if (options.progress) {  // where this call starts (resumed rows), before any run is committed
    try {
      options.progress(commit, total, failures);
    } catch (...) {
      callback_error = std::current_exception();
      std::lock_guard lock(mutex);
      next = total;
    }
  }
  while (true) {
    std::vector<SweepRecord> batch;
    bool finished_claims;
    {
      std::unique_lock lock(mutex);
      ready.wait_for(lock, std::chrono::milliseconds(200), [&] {
        return (commit < total && slots[static_cast<std::size_t>(commit - first)].has_value()) ||
               ((next >= total || stopped()) && running == 0);
      });
      while (commit < total && slots[static_cast<std::size_t>(commit - first)].has_value()) {
        batch.push_back(std::move(*slots[static_cast<std::size_t>(commit - first)]));
        slots[static_cast<std::size_t>(commit - first)].reset();
        ++commit;
      }
      finished_claims = (next >= total || stopped()) && running == 0;
    }
    for (const SweepRecord& r : batch) failures += (r.invalid || r.status != SimulationStatus::kFinished);
    if (!batch.empty()) {
      if (writer && !write_error) {
        try {
          writer->append(batch);
        } catch (...) {
          write_error = std::current_exception();
          std::lock_guard lock(mutex);
          next = total;  // stop claiming
        }
      }
      committed.insert(committed.end(), std::make_move_iterator(batch.begin()), std::make_move_iterator(batch.end()));
      if (options.progress && !callback_error) {
        try {
          options.progress(commit, total, failures);
        } catch (...) {
          callback_error = std::current_exception();
        }
      }
    }
    if (options.poll && !callback_error) {
      try {
        options.poll();
      } catch (...) {
        callback_error = std::current_exception();
      }
    }
    if (callback_error) {
      std::lock_guard lock(mutex);
      next = total;  // stop claiming; the runs in flight are still committed
    }
    // Everything claimed is done; a stopped sweep may leave finished runs after a gap uncommitted
    // (they are run again on resume, which gives the same rows).
    if (finished_claims && (commit >= total || !slots[static_cast<std::size_t>(commit - first)].has_value())) break;
  }
  pool.clear();
  if (write_error) std::rethrow_exception(write_error);
  if (callback_error) std::rethrow_exception(callback_error);
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.complete = commit == total;
  if (writer) {
    out.records = writer->records();
    if (out.complete) writer->finish();
  } else {
    out.records = std::move(committed);
  }
  return out;
}

}  // namespace cranelab

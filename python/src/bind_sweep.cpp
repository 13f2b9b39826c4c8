// Sweeps for Python (cranelab/sweep.h): the plan, runs by index range (what a Dask task runs), the
// local thread pool, the resumable results directory and the summary. Records cross into Python
// as a batch: a dict of numpy arrays and lists, which pickles, so Dask can ship it between
// processes; batch_to_records turns one back into SweepRecords for the writer and the summary.
#include <algorithm>

#include <fmt/format.h>

#include <pybind11/stl/filesystem.h>

#include "common.h"
#include "cranelab/sweep.h"

namespace cranelab::python {

namespace {

constexpr std::string_view kInvalid = "invalid_scenario";

// Records (in run order) as {"run", "sample", "controller" (index), "status", "final_time",
// "metrics" (runs x metrics), "reason"}.
py::dict records_to_batch(const std::vector<SweepRecord>& records, std::size_t metrics) {
  const auto n = static_cast<py::ssize_t>(records.size());
  py::array_t<long long> run(n), sample(n), controller(n);
  py::array_t<double> final_time(n);
  py::array_t<double> values({n, static_cast<py::ssize_t>(metrics)});
  py::list status, reason;
  auto r = run.mutable_unchecked<1>();
  auto s = sample.mutable_unchecked<1>();
  auto c = controller.mutable_unchecked<1>();
  auto f = final_time.mutable_unchecked<1>();
  auto v = values.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n; ++i) {
    const SweepRecord& rec = records[static_cast<std::size_t>(i)];
    r(i) = rec.run;
    s(i) = rec.sample;
    c(i) = rec.controller;
    f(i) = rec.final_time;
    for (std::size_t m = 0; m < metrics; ++m) v(i, static_cast<py::ssize_t>(m)) = rec.metrics[m];
    status.append(rec.invalid ? std::string(kInvalid) : std::string(to_string(rec.status)));
    reason.append(rec.reason);
  }
  py::dict d;
  d["run"] = run;
  d["sample"] = sample;
  d["controller"] = controller;
  d["status"] = status;
  d["final_time"] = final_time;
  d["metrics"] = values;
  d["reason"] = reason;
  return d;
}

std::vector<SweepRecord> batch_to_records(const SweepPlan& plan, const py::dict& batch) {
  const auto run = batch["run"].cast<std::vector<long long>>();
  const auto final_time = batch["final_time"].cast<std::vector<double>>();
  const auto status = batch["status"].cast<std::vector<std::string>>();
  const auto reason = batch["reason"].cast<std::vector<std::string>>();
  const py::array_t<double, py::array::c_style | py::array::forcecast> values(batch["metrics"]);
  const std::size_t n = run.size(), nm = plan.metrics.size();
  if (final_time.size() != n || status.size() != n || reason.size() != n ||
      values.ndim() != 2 || static_cast<std::size_t>(values.shape(0)) != n ||
      static_cast<std::size_t>(values.shape(1)) != nm)
    throw std::invalid_argument(fmt::format("sweep batch: inconsistent sizes ({} runs, {} metrics expected)", n, nm));
  const auto v = values.unchecked<2>();
  const int controllers = static_cast<int>(plan.controllers.size());
  std::vector<SweepRecord> out(n);
  for (std::size_t i = 0; i < n; ++i) {
    SweepRecord& r = out[i];
    r.run = static_cast<int>(run[i]);
    if (r.run < 0 || r.run >= plan.runs())
      throw std::invalid_argument(fmt::format("sweep batch: run {} outside 0..{}", r.run, plan.runs() - 1));
    r.sample = r.run / controllers;
    r.controller = r.run % controllers;
    r.final_time = r.simulated_time = final_time[i];
    r.reason = reason[i];
    if (status[i] == kInvalid) {
      r.invalid = true;
    } else {
      const auto s = status_from_string(status[i]);
      if (!s) throw std::invalid_argument(fmt::format("sweep batch: unknown status '{}'", status[i]));
      r.status = *s;
    }
    for (std::size_t m = 0; m < nm; ++m) r.metrics.push_back(v(static_cast<py::ssize_t>(i), static_cast<py::ssize_t>(m)));
  }
  return out;
}

py::dict summary_to_dict(const SweepSummary& s) {
  py::list metrics, paired;
  for (const MetricSummary& m : s.metrics) {
    py::dict d;
    d["controller"] = m.controller;
    d["metric"] = m.metric;
    d["finished"] = m.finished;
    d["failed"] = m.failed;
    d["values"] = m.values;
    d["mean"] = m.mean;
    d["std"] = m.std;
    d["min"] = m.min;
    d["q05"] = m.q05;
    d["q25"] = m.q25;
    d["median"] = m.median;
    d["q75"] = m.q75;
    d["q95"] = m.q95;
    d["max"] = m.max;
    metrics.append(d);
  }
  for (const PairedDifference& p : s.paired) {
    py::dict d;
    d["controller"] = p.controller;
    d["reference"] = p.reference;
    d["metric"] = p.metric;
    d["pairs"] = p.pairs;
    d["mean_difference"] = p.mean;
    d["ci_low"] = p.ci_low;
    d["ci_high"] = p.ci_high;
    paired.append(d);
  }
  py::dict counts;
  for (const auto& [key, n] : s.status_counts) counts[py::str(key)] = n;
  py::dict d;
  d["summary"] = metrics;
  d["paired_differences"] = paired;
  d["status_counts"] = counts;
  return d;
}

}  // namespace

void bind_sweep(py::module_& m) {
  py::register_exception<SweepError>(m, "SweepError", PyExc_ValueError);
  m.attr("SweepError").attr("__doc__") = doc::sweep_h;

  py::class_<SweepPlan, std::shared_ptr<SweepPlan>> plan(m, "SweepPlan", doc::SweepPlan);
  plan.def_property_readonly("name", [](const SweepPlan& p) { return p.name; })
      .def_property_readonly("source", [](const SweepPlan& p) { return p.source; })
      .def_property_readonly("description", [](const SweepPlan& p) { return p.description; })
      .def_property_readonly("base_path", [](const SweepPlan& p) { return p.base_path.string(); })
      .def_property_readonly("design", [](const SweepPlan& p) { return p.design; })
      .def_property_readonly("seed", [](const SweepPlan& p) { return p.seed; })
      .def_property_readonly("samples", [](const SweepPlan& p) { return p.samples; })
      .def_property_readonly("runs", &SweepPlan::runs)
      .def_property_readonly("controllers", [](const SweepPlan& p) {
        std::vector<std::string> v;
        for (const SweepController& c : p.controllers) v.push_back(c.name);
        return v;
      })
      .def_property_readonly("factors", [](const SweepPlan& p) {
        std::vector<std::string> v;
        for (const SweepFactor& f : p.factors) v.push_back(f.name);
        return v;
      })
      .def_property_readonly("factor_keys", [](const SweepPlan& p) {
        std::vector<std::vector<std::string>> v;
        for (const SweepFactor& f : p.factors) v.push_back(f.keys());
        return v;
      })
      .def_property_readonly("values", [](const SweepPlan& p) {
        py::array_t<double> a({static_cast<py::ssize_t>(p.samples), static_cast<py::ssize_t>(p.factors.size())});
        auto v = a.mutable_unchecked<2>();
        for (py::ssize_t i = 0; i < a.shape(0); ++i)
          for (py::ssize_t j = 0; j < a.shape(1); ++j) v(i, j) = p.values[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
        return a;
      }, "The design: samples x factors, the value each run of a sample sets.")
      .def_property_readonly("metrics", [](const SweepPlan& p) { return p.metrics; })
      .def_property_readonly("reference", [](const SweepPlan& p) { return p.reference; })
      .def_property_readonly("fingerprint", [](const SweepPlan& p) { return p.fingerprint; })
      .def("scenario", [](const SweepPlan& p, int run) {
        auto s = std::make_shared<PyScenario>();
        s->scenario = sweep_scenario(p, run);
        return s;
      }, py::arg("run"), doc::sweep_scenario)
      .def("__repr__", [](const SweepPlan& p) {
        return fmt::format("<cranelab.SweepPlan {}: {} samples x {} controllers, {} factors>", p.name, p.samples,
                           p.controllers.size(), p.factors.size());
      });

  m.def("load_sweep", [](const std::filesystem::path& path) { return std::make_shared<SweepPlan>(load_sweep(path)); },
        py::arg("path"), doc::load_sweep);
  m.def("parse_sweep",
        [](const std::string& text, const std::string& name, const std::string& base_dir) {
          return std::make_shared<SweepPlan>(parse_sweep(text, name, base_dir));
        },
        py::arg("text"), py::arg("name") = "<string>", py::arg("base_dir") = ".",
        with_note(doc::load_sweep, "Python: base_dir is the directory `base` is relative to.").c_str());

  m.def("_sweep_from_dict",
        [](const py::dict& document, const std::string& name, const std::filesystem::path& base_dir) {
          const toml::table root = table_from_mapping(document, "");
          return std::make_shared<SweepPlan>(sweep_from_table(root, name, base_dir));
        },
        py::arg("document"), py::arg("name") = "<dict>", py::arg("base_dir") = ".",
        with_note(doc::load_sweep, "Python: cranelab.sweep() calls this for a dict.").c_str());

  m.def("run_sweep_items",
        [](const SweepPlan& p, int begin, int end) {
          std::vector<SweepRecord> records;
          {
            py::gil_scoped_release release;
            records = run_sweep_items(p, begin, end);
          }
          return records_to_batch(records, p.metrics.size());
        },
        py::arg("plan"), py::arg("begin"), py::arg("end"),
        with_note(doc::run_sweep_items, "Python: returns a batch, a dict of numpy arrays and lists (picklable): run, "
                                        "sample, controller (index), status, final_time, metrics (runs x metrics), reason. "
                                        "The GIL is released while the runs go on.").c_str());

  m.def("run_sweep_local",
        [](const SweepPlan& p, int threads, const std::filesystem::path& output, bool resume, py::object progress) {
          SweepOptions o;
          o.threads = threads;
          o.output = output;
          o.resume = resume;
          if (!progress.is_none()) {
            o.progress = [progress](int done, int total, int failures) {
              py::gil_scoped_acquire acquire;
              progress(done, total, failures);  // an exception stops the sweep and is raised
            };
          }
          // Ctrl-C (or any pending Python signal) stops the sweep: the runs in flight are written,
          // then KeyboardInterrupt is raised; the partial directory resumes.
          o.poll = [] {
            py::gil_scoped_acquire acquire;
            if (PyErr_CheckSignals() != 0) throw py::error_already_set();
          };
          SweepOutcome out;
          {
            py::gil_scoped_release release;
            out = run_sweep(p, o);
          }
          py::dict d;
          d["batch"] = records_to_batch(out.records, p.metrics.size());
          d["resumed"] = out.resumed;
          d["complete"] = out.complete;
          d["wall_time_s"] = out.wall_time_s;
          return d;
        },
        py::arg("plan"), py::arg("threads") = 0, py::arg("output") = "", py::arg("resume") = true,
        py::arg("progress") = py::none(),
        with_note(doc::run_sweep, "Python: cranelab.sweep() calls this for a local run. progress(done, total, "
                                  "failures) is called with the GIL held.").c_str());

  py::class_<SweepWriter, std::shared_ptr<SweepWriter>>(m, "SweepWriter", doc::SweepWriter)
      .def(py::init([](std::shared_ptr<SweepPlan> p, const std::filesystem::path& dir, bool resume) {
             // The writer keeps a reference to the plan: hold the plan alive with it.
             auto holder = std::shared_ptr<SweepWriter>(new SweepWriter(*p, dir, resume),
                                                        [p](SweepWriter* w) { delete w; });
             return holder;
           }),
           py::arg("plan"), py::arg("directory"), py::arg("resume") = true)
      .def_property_readonly("done", &SweepWriter::done)
      .def("records", [](const SweepWriter& w, const SweepPlan& p) { return records_to_batch(w.records(), p.metrics.size()); },
           py::arg("plan"))
      .def("append", [](SweepWriter& w, const SweepPlan& p, const py::dict& batch) { w.append(batch_to_records(p, batch)); },
           py::arg("plan"), py::arg("batch"))
      .def("finish", [](SweepWriter& w) { (void)w.finish(); });

  m.def("summarize_sweep",
        [](const SweepPlan& p, const py::dict& batch) { return summary_to_dict(summarize_sweep(p, batch_to_records(p, batch))); },
        py::arg("plan"), py::arg("batch"), doc::summarize_sweep);
  m.def("sweep_csv_header", &sweep_csv_header, py::arg("plan"));
}

}  // namespace cranelab::python

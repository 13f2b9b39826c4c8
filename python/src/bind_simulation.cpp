// simulate() and its Result: the time series as read-only numpy views (columns, and blocks q, qdot,
// rho, inputs, controller states), metrics, statistics, and write() through the CLI's writer.
#include <optional>
#include <stdexcept>

#include <fmt/format.h>
#include <pybind11/stl/filesystem.h>

#include "common.h"
#include "cranelab/output_writer.h"

namespace cranelab::python {
namespace {

using namespace py::literals;

const TimeSeries& series(const py::object& self) { return self.cast<const PyResult&>().result.series; }

// Columns [first, first + count) of the series as a read-only array viewing the result's storage
// (kept alive by `self`): shape (rows, count), or (rows,) with squeeze.
py::array view(const py::object& self, int first, int count, bool squeeze) {
  const TimeSeries& ts = series(self);
  const auto rows = static_cast<py::ssize_t>(ts.rows());
  const auto stride = static_cast<py::ssize_t>(sizeof(double)) * ts.columns();
  const double* base = ts.data.empty() ? nullptr : ts.data.data() + first;
  py::array a;
  if (squeeze) {
    a = py::array(py::dtype::of<double>(), {rows}, {stride}, base, self);
  } else {
    a = py::array(py::dtype::of<double>(), {rows, static_cast<py::ssize_t>(count)},
                  {stride, static_cast<py::ssize_t>(sizeof(double))}, base, self);
  }
  a.attr("setflags")("write"_a = false);
  return a;
}

int require_column(const py::object& self, std::string_view name) {
  const int c = series(self).column(name);
  if (c < 0) {
    throw py::key_error(fmt::format("no column '{}' in this result (see Result.names)", name));
  }
  return c;
}

// The block of `count` consecutive columns starting at `first_name`.
py::array block(const py::object& self, std::string_view first_name, int count) {
  const int c = require_column(self, first_name);
  return view(self, c, count, false);
}

int dof_of(const py::object& self) {
  const TimeSeries& ts = series(self);
  return ts.column("xdot_a") - ts.column("x_a");
}

struct ControllerChannels {
  std::vector<std::string> states, diagnostics;
};

// The controller's state and diagnostic column names (the law is built again for its names).
ControllerChannels controller_channels(const PyResult& r) {
  ControllerChannels out;
  const std::unique_ptr<Controller> c = make_controller(r.scenario->scenario);
  if (c == nullptr) return out;
  for (const ChannelName& n : c->state_names()) out.states.push_back(n.name);
  for (const ChannelName& n : c->diagnostic_names()) out.diagnostics.push_back(n.name);
  return out;
}

py::object names_block(const py::object& self, const std::vector<std::string>& names) {
  if (names.empty()) return view(self, 0, 0, false);
  return block(self, names.front(), static_cast<int>(names.size()));
}

constexpr const char* kViewNote =
    "Python: read-only numpy views of the result's storage (np.array(x) for a writable copy).";

}  // namespace

std::shared_ptr<PyResult> run_scenario(std::shared_ptr<const PyScenario> scenario) {
  SimulationResult result;
  {
    py::gil_scoped_release release;
    result = simulate_scenario(scenario->scenario);
  }
  return std::make_shared<PyResult>(PyResult{std::move(result), std::move(scenario)});
}

void bind_simulation(py::module_& m) {
  py::class_<PyResult, std::shared_ptr<PyResult>> r(
      m, "Result",
      with_note(doc::simulator_h,
                fmt::format("{}\n\nPython: the SimulationResult of simulate(scenario). {}", doc::TimeSeries, kViewNote))
          .c_str());
  r.def_property_readonly("status", [](const PyResult& x) { return std::string(to_string(x.result.status)); },
                          "How the run ended: finished, cable_slack, hoist_length_out_of_range, sway_out_of_range, "
                          "non_finite_state, step_size_collapse, too_many_steps.")
      .def_property_readonly("finished", [](const PyResult& x) { return x.result.status == SimulationStatus::kFinished; },
                             "status == 'finished'.")
      .def_property_readonly("reason", [](const PyResult& x) { return x.result.reason; }, doc::SimulationResult_reason)
      .def_property_readonly("final_time", [](const PyResult& x) { return x.result.final_time; },
                             doc::SimulationResult_final_time)
      .def_property_readonly("final_state", [](const PyResult& x) { return x.result.final_state; },
                             doc::SimulationResult_final_state)
      .def_property_readonly("wall_time_s", [](const PyResult& x) { return x.result.wall_time_s; },
                             "Wall-clock time of the run [s] (Simulator::run).")
      .def_property_readonly(
          "stats",
          [](const PyResult& x) {
            const IntegratorStats& s = x.result.stats;
            return py::dict("steps"_a = s.steps, "rejected_steps"_a = s.rejected_steps,
                            "rhs_evaluations"_a = s.rhs_evaluations, "jacobian_evaluations"_a = s.jacobian_evaluations);
          },
          fmt::format("Integrator statistics, a dict: steps ({}), rejected_steps ({}), rhs_evaluations ({}), "
                      "jacobian_evaluations.",
                      doc::IntegratorStats_steps, doc::IntegratorStats_rejected_steps,
                      doc::IntegratorStats_rhs_evaluations)
              .c_str())
      .def_property_readonly(
          "metrics",
          [](const PyResult& x) {
            py::dict d;
            for (const auto& [k, v] : x.result.metrics) d[py::str(k)] = v;
            return d;
          },
          with_note(doc::SimulationResult_metrics, "Python: a dict in that order; empty for an open-loop run.").c_str())
      .def_property_readonly("scenario", [](const PyResult& x) { return std::const_pointer_cast<PyScenario>(x.scenario); },
                             "The Scenario that was run.")
      .def_property_readonly("names", [](const PyResult& x) { return x.result.series.names; },
                             "Column names of the time series, in order (as in timeseries.csv).")
      .def_property_readonly(
          "units",
          [](const PyResult& x) {
            py::dict d;
            const TimeSeries& ts = x.result.series;
            for (int c = 0; c < ts.columns(); ++c) d[py::str(ts.names[c])] = ts.units[c];
            return d;
          },
          "Unit of every column, a dict name -> unit string ('' for dimensionless).")
      .def_property_readonly("rows", [](const PyResult& x) { return x.result.series.rows(); }, "Number of samples.")
      .def_property_readonly(
          "data", [](const py::object& self) { return view(self, 0, series(self).columns(), false); },
          with_note(doc::TimeSeries, fmt::format("Python: the whole series, shape (rows, len(names)). {}", kViewNote))
              .c_str())
      .def_property_readonly(
          "columns",
          [](const py::object& self) {
            py::dict d;
            const TimeSeries& ts = series(self);
            for (int c = 0; c < ts.columns(); ++c) d[py::str(ts.names[c])] = view(self, c, 1, true);
            return d;
          },
          fmt::format("Every column by name, a dict name -> array of shape (rows,). {}", kViewNote).c_str())
      .def(
          "column", [](const py::object& self, std::string_view name) { return view(self, require_column(self, name), 1, true); },
          py::arg("name"), "One column by name, shape (rows,); KeyError if absent.")
      .def("__getitem__",
           [](const py::object& self, std::string_view name) { return view(self, require_column(self, name), 1, true); })
      .def("__contains__", [](const PyResult& x, std::string_view name) { return x.result.series.column(name) >= 0; })
      .def_property_readonly("t", [](const py::object& self) { return view(self, require_column(self, "t"), 1, true); },
                             "Sample times [s], shape (rows,).")
      .def_property_readonly("dof", &dof_of, "3 + modes of the plant.")
      .def_property_readonly(
          "q", [](const py::object& self) { return block(self, "x_a", dof_of(self)); },
          "Generalised coordinates [x_a, phi, theta, q_e1..], shape (rows, dof).")
      .def_property_readonly(
          "qdot", [](const py::object& self) { return block(self, "xdot_a", dof_of(self)); },
          "Generalised velocities, shape (rows, dof).")
      .def_property_readonly(
          "rho", [](const py::object& self) { return block(self, "payload_x", 2); },
          "Payload position [payload_x, payload_y] (horizontal, down) [m], shape (rows, 2).")
      .def_property_readonly(
          "rhodot", [](const py::object& self) { return block(self, "payload_vx", 2); },
          "Payload velocity [m/s], shape (rows, 2).")
      .def_property_readonly(
          "inputs", [](const py::object& self) { return block(self, "f", 2); },
          "Applied inputs [f, tau] [N, N m], shape (rows, 2).")
      .def_property_readonly(
          "energy", [](const py::object& self) { return view(self, require_column(self, "energy"), 1, true); },
          "Total energy E = T + V [J], shape (rows,); with work_in and dissipated, "
          "E(t) - E(0) = work_in - dissipated.")
      .def_property_readonly(
          "rho_d",
          [](const py::object& self) -> py::object {
            if (series(self).column("rho_d_x") < 0) return py::none();
            return block(self, "rho_d_x", 2);
          },
          "Desired payload position of a closed-loop run, shape (rows, 2); None for an open-loop run.")
      .def_property_readonly(
          "controller_state_names", [](const PyResult& x) { return controller_channels(x).states; },
          "Names of the controller's state columns (empty for open loop or a stateless law).")
      .def_property_readonly(
          "controller_states",
          [](const py::object& self) { return names_block(self, controller_channels(self.cast<const PyResult&>()).states); },
          "The controller's states z, shape (rows, len(controller_state_names)).")
      .def_property_readonly(
          "controller_diagnostic_names", [](const PyResult& x) { return controller_channels(x).diagnostics; },
          doc::Controller_diagnostic_names)
      .def_property_readonly(
          "controller_diagnostics",
          [](const py::object& self) {
            return names_block(self, controller_channels(self.cast<const PyResult&>()).diagnostics);
          },
          "The law's diagnostics, shape (rows, len(controller_diagnostic_names)).")
      .def(
          "write",
          [](const PyResult& x, const std::filesystem::path& directory) {
            try {
              py::gil_scoped_release release;
              write_results(directory, x.scenario->scenario, x.result);
            } catch (const std::runtime_error& e) {  // I/O (filesystem_error is one)
              PyErr_SetString(PyExc_OSError, e.what());
              throw py::error_already_set();
            }
          },
          py::arg("directory"),
          with_note(doc::write_results,
                    "Python: the CLI's writer (timeseries.csv, summary.json); OSError if they cannot be written.")
              .c_str())
      .def(
          "timeseries_csv", [](const PyResult& x) { return format_timeseries_csv(x.result.series); },
          with_note(doc::format_timeseries_csv, "Python: returns the file's text.").c_str())
      .def(
          "summary_json", [](const PyResult& x) { return format_summary_json(x.scenario->scenario, x.result); },
          with_note(doc::format_summary_json, "Python: returns the file's text (json.loads() it).").c_str())
      .def("__repr__", [](const PyResult& x) {
        return fmt::format("Result(status={}, final_time={}, rows={}, columns={})",
                           py::repr(py::str(std::string(to_string(x.result.status)))).cast<std::string>(),
                           x.result.final_time, x.result.series.rows(), x.result.series.columns());
      });

  m.def("simulate", &run_scenario, py::arg("scenario"),
        with_note(doc::simulate_scenario,
                  fmt::format("Python: returns a Result with every row (Recording::kSeries; sweep() runs "
                              "metrics-only). The GIL is released while the run goes on, so runs in "
                              "several Python threads proceed in parallel.\n\n{}",
                              doc::Simulator_run))
            .c_str());
}

}  // namespace cranelab::python

// cranelab._cranelab: the C++ library for Python (docs/python.md). The package python/cranelab/
// re-exports it and adds scenario() for dicts and keyword sections.
#include "common.h"
#include "cranelab/trajectory.h"
#include "cranelab/version.h"

PYBIND11_MODULE(_cranelab, m) {
  namespace py = pybind11;
  using namespace cranelab::python;
  m.doc() =
      "Tower crane with a flexible hoist cable: scenarios, the model at numpy states, simulation, "
      "controllers, trajectories and the thesis' analyses (docs/python.md).";
  m.attr("__version__") = cranelab::kVersion;

  // Bad input is a ValueError carrying the C++ message (file, line when known, key, value, allowed);
  // std::invalid_argument maps to ValueError by pybind11's own translator.
  py::register_exception<cranelab::ScenarioError>(m, "ScenarioError", PyExc_ValueError);
  py::register_exception<cranelab::TrajectoryError>(m, "TrajectoryError", PyExc_ValueError);
  m.attr("ScenarioError").attr("__doc__") = cranelab::python::doc::scenario_h;
  m.attr("TrajectoryError").attr("__doc__") = cranelab::python::doc::TrajectoryError;

  bind_scenario(m);
  bind_model(m);
  bind_simulation(m);
  bind_control(m);
  bind_analysis(m);
  bind_sweep(m);

  // Scenario.simulate(): the same as simulate(scenario).
  py::object scenario_class = m.attr("Scenario");
  scenario_class.attr("simulate") = py::cpp_function(
      [](std::shared_ptr<PyScenario> s) { return run_scenario(std::move(s)); }, py::is_method(scenario_class),
      py::name("simulate"), "simulate(self): the same as cranelab.simulate(self).");

  py::list docs;
  for (const auto& e : cranelab::python::doc::kAll) {
    docs.append(py::make_tuple(e.key, e.header, e.declaration, e.text));
  }
  m.attr("_docstrings") = docs;
}

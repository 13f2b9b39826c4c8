// Shared pieces of the Python bindings (docs/python.md): the objects the module wraps, the
// conversions between Python dicts and TOML tables, and the checks of numpy arguments.
//
// Threading: every binding that runs a simulation or an analysis converts its Python arguments
// first, releases the GIL for the C++ call (py::gil_scoped_release) and builds Python objects only
// after it has the GIL back. Nothing between release and reacquire touches a Python object.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include <Eigen/Core>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <toml++/toml.h>

#include "cranelab/scenario.h"
#include "cranelab/simulator.h"
#include "cranelab_python/docstrings.h"

namespace cranelab::python {

namespace py = pybind11;

// A numpy argument, converted (lists, tuples, integer arrays) to a C-contiguous float64 array.
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// A scenario and the TOML document it was read from (what Scenario.to_dict() returns).
struct PyScenario {
  Scenario scenario;
  toml::table document;
};

// A finished run and the scenario it ran (for write() and the controller's channel names).
struct PyResult {
  SimulationResult result;
  std::shared_ptr<const PyScenario> scenario;
};

// ---- Python <-> TOML ------------------------------------------------------------------------------

// A Python mapping as a TOML table: bool -> boolean, int -> integer, float -> floating point, str ->
// string, list / tuple / numpy array -> array (nested for tables of rows), mapping -> table; numpy
// scalars by their value. `path` names the mapping in messages ("" for the document). Throws
// py::type_error (unsupported value or non-string key) or py::value_error (integer beyond 64 bits),
// naming the key path.
toml::table table_from_mapping(py::handle mapping, const std::string& path);

py::object to_python(const toml::node& node);
py::dict dict_from_table(const toml::table& table);

// ---- numpy arguments ------------------------------------------------------------------------------

// The entries of a 1-D array of `size` numbers (size < 0: any). Throws std::invalid_argument
// (Python ValueError) naming the argument, the shape found and the one required; `note` explains
// the size (e.g. "dof = 3 + modes").
Eigen::VectorXd vector_arg(const Array& a, std::string_view name, Eigen::Index size,
                           std::string_view note = "");
// A 2-D array of rows x cols (either < 0: any).
Eigen::MatrixXd matrix_arg(const Array& a, std::string_view name, Eigen::Index rows, Eigen::Index cols,
                           std::string_view note = "");

// ---- plant parameters -----------------------------------------------------------------------------

// CraneParams from a CraneParams, a CraneModel, a Scenario (its plant) or a dict of [plant] keys
// (read by scenario_from_table: same validation and messages as a scenario file).
CraneParams params_from(py::handle obj);

// A docstring from the headers plus what only the binding has to say (numpy shapes, defaults).
std::string with_note(std::string_view doc, std::string_view note);

// Runs the scenario with the GIL released (simulate(), Scenario.simulate()).
std::shared_ptr<PyResult> run_scenario(std::shared_ptr<const PyScenario> scenario);

// ---- the parts of the module ------------------------------------------------------------------
void bind_scenario(py::module_& m);
void bind_model(py::module_& m);
void bind_simulation(py::module_& m);
void bind_control(py::module_& m);
void bind_analysis(py::module_& m);
void bind_sweep(py::module_& m);

}  // namespace cranelab::python

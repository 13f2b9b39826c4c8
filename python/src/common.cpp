#include "common.h"

#include <cstdint>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "cranelab/crane_model.h"
#include "cranelab/scenario_table.h"

namespace cranelab::python {
namespace {

std::string child(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : fmt::format("{}.{}", path, key);
}

std::string repr_of(py::handle v) { return py::repr(v).cast<std::string>(); }

// Calls sink(value) with the TOML value of v (a toml::value<T>, toml::array or toml::table).
template <class Sink>
void emit(py::handle v, const std::string& path, Sink&& sink);

toml::array array_from_sequence(py::handle seq, const std::string& path) {
  toml::array out;
  std::size_t i = 0;
  for (py::handle item : seq) {
    emit(item, fmt::format("{}[{}]", path, i++), [&](auto&& x) { out.push_back(std::move(x)); });
  }
  return out;
}

template <class Sink>
void emit(py::handle v, const std::string& path, Sink&& sink) {
  // bool before int: Python's bool is an int.
  if (PyBool_Check(v.ptr())) {
    sink(toml::value<bool>(v.ptr() == Py_True));
  } else if (PyLong_Check(v.ptr())) {
    int overflow = 0;
    const long long i = PyLong_AsLongLongAndOverflow(v.ptr(), &overflow);
    if (overflow != 0) {
      throw py::value_error(fmt::format("{} = {}: integer out of the 64-bit range of TOML", path, repr_of(v)));
    }
    sink(toml::value<int64_t>(static_cast<int64_t>(i)));
  } else if (PyFloat_Check(v.ptr())) {  // also numpy.float64
    sink(toml::value<double>(PyFloat_AsDouble(v.ptr())));
  } else if (PyUnicode_Check(v.ptr())) {
    sink(toml::value<std::string>(v.cast<std::string>()));
  } else if (PyDict_Check(v.ptr()) || (py::hasattr(v, "items") && py::hasattr(v, "keys") && !py::isinstance<py::array>(v))) {
    sink(table_from_mapping(v, path));
  } else if (py::isinstance<py::array>(v)) {
    // Nested lists of Python scalars of the array's kind (ints stay integers).
    emit(v.attr("tolist")(), path, std::forward<Sink>(sink));
  } else if (py::hasattr(v, "dtype") && py::hasattr(v, "item")) {  // numpy scalar
    emit(v.attr("item")(), path, std::forward<Sink>(sink));
  } else if (PyList_Check(v.ptr()) || PyTuple_Check(v.ptr())) {
    sink(array_from_sequence(v, path));
  } else {
    throw py::type_error(fmt::format(
        "{} = {}: a {} cannot be a scenario value (expected bool, int, float, str, list, tuple, "
        "numpy array or dict)",
        path.empty() ? "<document>" : path, repr_of(v), py::type::of(v).attr("__name__").cast<std::string>()));
  }
}

}  // namespace

toml::table table_from_mapping(py::handle mapping, const std::string& path) {
  if (!PyDict_Check(mapping.ptr()) && !py::hasattr(mapping, "items")) {
    throw py::type_error(fmt::format("{}: expected a dict, got {}", path.empty() ? "scenario" : path,
                                     repr_of(mapping)));
  }
  toml::table out;
  for (py::handle item : mapping.attr("items")()) {
    const py::tuple kv = py::reinterpret_borrow<py::tuple>(item);
    if (!PyUnicode_Check(kv[0].ptr())) {
      throw py::type_error(fmt::format("{}: key {} is not a string", path.empty() ? "scenario" : path,
                                       repr_of(kv[0])));
    }
    const std::string key = kv[0].cast<std::string>();
    emit(kv[1], child(path, key), [&](auto&& x) { out.insert_or_assign(key, std::move(x)); });
  }
  return out;
}

py::object to_python(const toml::node& node) {
  if (const auto* t = node.as_table()) return dict_from_table(*t);
  if (const auto* a = node.as_array()) {
    py::list out;
    for (const toml::node& e : *a) out.append(to_python(e));
    return out;
  }
  if (const auto* i = node.as_integer()) return py::int_(i->get());
  if (const auto* f = node.as_floating_point()) return py::float_(f->get());
  if (const auto* b = node.as_boolean()) return py::bool_(b->get());
  if (const auto* s = node.as_string()) return py::str(s->get());
  std::ostringstream os;  // dates and times, which no scenario key takes
  node.visit([&](const auto& n) { os << n; });
  return py::str(os.str());
}

py::dict dict_from_table(const toml::table& table) {
  py::dict out;
  for (auto&& [k, v] : table) out[py::str(std::string(k.str()))] = to_python(v);
  return out;
}

namespace {

std::string shape_text(const Array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += fmt::format("{}{}", i ? ", " : "", a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

std::string note_text(std::string_view note) { return note.empty() ? "" : fmt::format(" ({})", note); }

}  // namespace

Eigen::VectorXd vector_arg(const Array& a, std::string_view name, Eigen::Index size, std::string_view note) {
  if (a.ndim() != 1 || (size >= 0 && a.shape(0) != size)) {
    const std::string want = size >= 0 ? fmt::format("shape ({},)", size) : "a 1-D array";
    throw std::invalid_argument(
        fmt::format("{}: array of shape {}; required: {}{}", name, shape_text(a), want, note_text(note)));
  }
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
}

Eigen::MatrixXd matrix_arg(const Array& a, std::string_view name, Eigen::Index rows, Eigen::Index cols,
                           std::string_view note) {
  if (a.ndim() != 2 || (rows >= 0 && a.shape(0) != rows) || (cols >= 0 && a.shape(1) != cols)) {
    const std::string want = fmt::format("shape ({}, {})", rows >= 0 ? std::to_string(rows) : "n",
                                         cols >= 0 ? std::to_string(cols) : "m");
    throw std::invalid_argument(
        fmt::format("{}: array of shape {}; required: {}{}", name, shape_text(a), want, note_text(note)));
  }
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(a.data(), a.shape(0), a.shape(1));
}

CraneParams params_from(py::handle obj) {
  if (py::isinstance<CraneParams>(obj)) return obj.cast<CraneParams>();
  if (py::isinstance<CraneModel>(obj)) return obj.cast<const CraneModel&>().params();
  if (py::isinstance<PyScenario>(obj)) return obj.cast<const PyScenario&>().scenario.plant;
  if (PyDict_Check(obj.ptr())) {
    // The [plant] reader itself, so a dict is checked exactly as a scenario file's [plant].
    toml::table root;
    root.insert("plant", table_from_mapping(obj, "plant"));
    root.insert("simulation", toml::table{{"duration", 1.0}});
    return scenario_from_table(root, "<plant>").plant;
  }
  throw py::type_error(fmt::format("expected CraneParams, CraneModel, Scenario or a dict of [plant] keys, got {}",
                                   repr_of(obj)));
}

std::string with_note(std::string_view doc, std::string_view note) {
  return fmt::format("{}\n\n{}", doc, note);
}

}  // namespace cranelab::python

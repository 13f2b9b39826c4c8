// CraneParams and Scenario: scenarios from TOML files, TOML text and Python dicts, all read by the
// same scenario_from_table (include/cranelab/scenario_table.h) as the CLI.
#include <cmath>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <pybind11/stl/filesystem.h>

#include "common.h"
#include "cranelab/crane_model.h"
#include "cranelab/crane_params.h"
#include "cranelab/input_signal.h"
#include "cranelab/integrator.h"
#include "cranelab/scenario_table.h"

namespace cranelab::python {
namespace {

std::string range_text(const ScalarField& f) {
  const char* lo = f.min_exclusive ? "(" : "[";
  if (std::isinf(f.max)) return fmt::format("{}{}, inf)", lo, f.min);
  return fmt::format("{}{}, {}]", lo, f.min, f.max);
}

// The [plant] keys of p, as a scenario file would write them (scenario(plant=p.to_dict()) gives p).
py::dict plant_dict(const CraneParams& p) {
  py::dict d;
  for (const ScalarField& f : plant_scalar_fields()) d[py::str(std::string(f.key))] = p.*f.member;
  d["modes"] = p.modes;
  d["basis"] = std::string(to_string(p.basis));
  if (p.cable_damping.size() > 0) {
    py::list rows;
    for (Eigen::Index i = 0; i < p.cable_damping.rows(); ++i) {
      py::list row;
      for (Eigen::Index j = 0; j < p.cable_damping.cols(); ++j) row.append(p.cable_damping(i, j));
      rows.append(row);
    }
    d["cable_damping"] = rows;
  }
  if (p.cable_damping_ratio >= 0.0) d["cable_damping_ratio"] = p.cable_damping_ratio;
  if (p.cable_damping_length > 0.0) d["cable_damping_length"] = p.cable_damping_length;
  d["allow_indefinite_damping"] = p.allow_indefinite_damping;
  return d;
}

bool same_params(const CraneParams& a, const CraneParams& b) {
  for (const ScalarField& f : plant_scalar_fields())
    if (a.*f.member != b.*f.member) return false;
  return a.modes == b.modes && a.basis == b.basis && a.cable_damping == b.cable_damping &&
         a.cable_damping_ratio == b.cable_damping_ratio && a.cable_damping_length == b.cable_damping_length &&
         a.allow_indefinite_damping == b.allow_indefinite_damping;
}

std::shared_ptr<PyScenario> make(Scenario sc, toml::table document) {
  return std::make_shared<PyScenario>(PyScenario{std::move(sc), std::move(document)});
}

std::string file_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

const char* initial_kind(InitialCondition::Kind k) {
  switch (k) {
    case InitialCondition::Kind::kState: return "state";
    case InitialCondition::Kind::kHangingEquilibrium: return "hanging_equilibrium";
    case InitialCondition::Kind::kTrajectoryStart: return "trajectory_start";
  }
  return "?";
}

py::dict term_dict(const SignalTerm& t) {
  py::dict d;
  d["type"] = to_string(t.kind);
  switch (t.kind) {
    case SignalTerm::Kind::kConstant: d["value"] = t.value; break;
    case SignalTerm::Kind::kStep:
      d["before"] = t.before;
      d["after"] = t.after;
      d["time"] = t.time;
      break;
    case SignalTerm::Kind::kSine:
      d["amplitude"] = t.amplitude;
      d["frequency"] = t.frequency;
      d["phase"] = t.phase;
      d["offset"] = t.offset;
      break;
    case SignalTerm::Kind::kTable:
      d["times"] = t.times;
      d["values"] = t.values;
      break;
    case SignalTerm::Kind::kHolding: d["scale"] = t.scale; break;
  }
  return d;
}

py::list signal_list(const Signal& s) {
  py::list out;
  for (const SignalTerm& t : s.terms) out.append(term_dict(t));
  return out;
}

py::dict simulation_dict(const SimulationOptions& s, bool duration_given) {
  const IntegratorOptions& o = s.integrator_options;
  py::dict d;
  d["duration"] = duration_given ? py::object(py::float_(s.duration)) : py::object(py::none());
  d["integrator"] = std::string(to_string(s.integrator));
  d["rtol"] = o.rtol;
  d["atol"] = o.atol;
  d["fixed_step"] = o.fixed_step;
  d["initial_step"] = o.initial_step;
  d["max_step"] = o.max_step;
  d["min_step"] = o.min_step;
  d["max_steps"] = o.max_steps;
  d["cvode_max_order"] = o.cvode_max_order;
  d["cvode_stability_limit_detection"] = o.cvode_stability_limit_detection;
  d["quadrature_error_control"] = o.quadrature_error_control;
  d["radau5_patient_newton"] = o.radau5_patient_newton;
  d["radau5_jacobian_reuse"] = o.radau5_jacobian_reuse;
  d["output_interval"] = s.output_interval;
  d["min_hoist_length"] = s.min_hoist_length;
  d["slack_tension"] = s.slack_tension;
  return d;
}

py::object controller_dict(const Scenario& sc) {
  if (!sc.closed_loop()) return py::none();
  const ControllerSpec& c = sc.controller;
  const ClosedLoopOptions& loop = sc.loop;
  py::dict d;
  d["law"] = c.law;
  d["mode"] = loop.mode == ControlMode::kSampled ? "sampled" : "continuous";
  d["sample_period"] = loop.sample_period;
  d["design"] = c.design;
  if (c.law == "mu_tip") {
    d["mu"] = c.mu_tip.mu;
    d["lambda"] = c.mu_tip.lambda;
    d["kd"] = c.mu_tip.kd;
    d["jacobian"] = c.mu_tip.jacobian == FlexJacobianForm::kPrinted ? "printed" : "consistent";
  } else if (c.law.starts_with("pd")) {
    d["lambda"] = c.pd.lambda;
    d["kd"] = c.pd.kd;
  } else {
    const SlidingModeConfig& s = c.sliding;
    d["lambda"] = Eigen::Vector2d(s.lambda);
    d["alpha"] = s.alpha;
    d["kd"] = s.kd;
    d["gamma"] = Eigen::MatrixXd(s.gamma);
    d["epsilon"] = s.epsilon;
    d["initial_estimate"] = s.initial_estimate == AdaptiveInit::kZero ? "zero" : "nominal";
    d["delta_rate"] = s.delta_rate == DeltaRate::kSigned ? "signed" : "absolute";
    d["delta_theta"] = s.delta_theta ? py::object(py::float_(*s.delta_theta)) : py::none();
    d["delta_phi"] = s.delta_phi ? py::object(py::float_(*s.delta_phi)) : py::none();
  }
  py::dict sensing;
  sensing["kind"] = loop.sensing.kind == SensingOptions::Kind::kRig ? "rig" : "ideal";
  sensing["resolution"] = Eigen::Vector3d(loop.sensing.resolution);
  sensing["noise_std"] = Eigen::Vector3d(loop.sensing.noise_std);
  sensing["position_cutoff_hz"] = loop.sensing.position_cutoff_hz;
  sensing["rate_cutoff_hz"] = loop.sensing.rate_cutoff_hz;
  sensing["seed"] = loop.sensing.seed;
  d["sensing"] = sensing;
  d["max_force"] = loop.limits.max_force;
  d["max_torque"] = loop.limits.max_torque;
  return d;
}

Eigen::MatrixXd trajectory_table(const std::vector<TrajectorySegment>& rows) {
  Eigen::MatrixXd t(static_cast<Eigen::Index>(rows.size()), 6);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const TrajectorySegment& s = rows[i];
    t.row(static_cast<Eigen::Index>(i)) << s.t_start, s.t_end, s.rho_i(0), s.rho_i(1), s.rho_f(0), s.rho_f(1);
  }
  return t;
}

}  // namespace

void bind_scenario(py::module_& m) {
  // ---- CraneParams --------------------------------------------------------------------------------
  py::class_<CraneParams> params(
      m, "CraneParams",
      with_note(doc::crane_params_h,
                "Python: CraneParams() has the defaults, CraneParams(dict) reads a dict of [plant] keys "
                "exactly as a scenario's [plant] (ValueError naming key, value and range). Attributes "
                "are the [plant] keys; to_dict() gives them back.")
          .c_str());
  params.def(py::init<>())
      .def(py::init([](const py::dict& plant) { return params_from(plant); }), py::arg("plant"))
      .def("validate", &CraneParams::validate, doc::CraneParams_validate)
      .def("cable_area", &CraneParams::cable_area, doc::CraneParams_cable_area)
      .def("cable_mass_per_length", &CraneParams::cable_mass_per_length, doc::CraneParams_cable_mass_per_length)
      .def("to_dict", &plant_dict, "The [plant] keys and values (cable_damping as a list of rows).")
      .def("__eq__", [](const CraneParams& a, const CraneParams& b) { return same_params(a, b); })
      .def("__repr__", [](const CraneParams& p) {
        return fmt::format("CraneParams({})", py::repr(plant_dict(p)).cast<std::string>());
      });
  for (const ScalarField& f : plant_scalar_fields()) {
    double CraneParams::*member = f.member;
    const std::string text = fmt::format("{} ({}) [{}]; allowed {}", f.description, f.symbol,
                                         f.unit.empty() ? "-" : f.unit, range_text(f));
    params.def_property(
        std::string(f.key).c_str(), [member](const CraneParams& p) { return p.*member; },
        [member](CraneParams& p, double v) { p.*member = v; }, text.c_str());
  }
  params.def_readwrite("modes", &CraneParams::modes, doc::CraneParams_modes)
      .def_property(
          "basis", [](const CraneParams& p) { return std::string(to_string(p.basis)); },
          [](CraneParams& p, const std::string& name) { p.basis = parse_ritz_basis_kind(name); },
          with_note(doc::CraneParams_basis, "Python: the string \"sine\" or \"orthonormal\".").c_str())
      .def_property(
          "cable_damping", [](const CraneParams& p) { return p.cable_damping; },
          [](CraneParams& p, const Array& a) {
            p.cable_damping = a.size() == 0 ? Eigen::MatrixXd() : matrix_arg(a, "cable_damping", -1, -1);
          },
          with_note(doc::CraneParams_cable_damping, "Python: a (modes, modes) array, or (0, 0).").c_str())
      .def_readwrite("cable_damping_ratio", &CraneParams::cable_damping_ratio, doc::CraneParams_cable_damping_ratio)
      .def_readwrite("cable_damping_length", &CraneParams::cable_damping_length,
                     doc::CraneParams_cable_damping_length)
      .def_readwrite("allow_indefinite_damping", &CraneParams::allow_indefinite_damping,
                     doc::CraneParams_allow_indefinite_damping);

  // ---- Scenario -----------------------------------------------------------------------------------
  py::class_<PyScenario, std::shared_ptr<PyScenario>> sc(
      m, "Scenario",
      with_note(doc::scenario_h,
                "Python: made by load_scenario(path), parse_scenario(text) or scenario(dict, **sections); "
                "read-only. to_dict() is the document as written; scenario(s, simulation={...}) derives "
                "a modified copy.")
          .c_str());
  sc.def_property_readonly("name", [](const PyScenario& s) { return s.scenario.name; }, doc::Scenario_name)
      .def_property_readonly("source", [](const PyScenario& s) { return s.scenario.source; }, doc::Scenario_source)
      .def_property_readonly("description", [](const PyScenario& s) { return s.scenario.description; },
                             doc::Scenario_description)
      .def_property_readonly("plant", [](const PyScenario& s) { return s.scenario.plant; },
                             "The [plant] parameters (a copy).")
      .def_property_readonly("closed_loop", [](const PyScenario& s) { return s.scenario.closed_loop(); },
                             "True if the scenario has a [controller].")
      .def_property_readonly(
          "law",
          [](const PyScenario& s) -> py::object {
            return s.scenario.closed_loop() ? py::object(py::str(s.scenario.controller.law)) : py::none();
          },
          with_note(doc::ControllerSpec_law, "Python: None for an open-loop scenario.").c_str())
      .def_property_readonly(
          "duration",
          [](const PyScenario& s) {
            return s.scenario.duration_given ? py::object(py::float_(s.scenario.simulation.duration))
                                             : py::object(py::none());
          },
          with_note(doc::SimulationOptions_duration,
                    "Python: None when the scenario gives none (it can then be inspected, not simulated).")
              .c_str())
      .def_property_readonly(
          "integrator", [](const PyScenario& s) { return std::string(to_string(s.scenario.simulation.integrator)); },
          doc::parse_integrator_kind)
      .def_property_readonly(
          "simulation", [](const PyScenario& s) { return simulation_dict(s.scenario.simulation, s.scenario.duration_given); },
          fmt::format("[simulation] and [output] interval as resolved (defaults filled in), a dict: duration ({}), "
                      "integrator, rtol ({}), atol ({}), fixed_step, initial_step, max_step, min_step, max_steps, "
                      "cvode_max_order, cvode_stability_limit_detection, quadrature_error_control, radau5_patient_newton, radau5_jacobian_reuse, output_interval ({}), min_hoist_length ({}), slack_tension ({}).",
                      doc::SimulationOptions_duration, doc::IntegratorOptions_rtol, doc::IntegratorOptions_atol,
                      doc::SimulationOptions_output_interval, doc::SimulationOptions_min_hoist_length,
                      doc::SimulationOptions_slack_tension)
              .c_str())
      .def_property_readonly(
          "initial",
          [](const PyScenario& s) {
            const InitialCondition& ic = s.scenario.initial;
            py::dict d;
            d["type"] = initial_kind(ic.kind);
            d["phi"] = ic.phi;
            d["q"] = ic.q;
            d["qdot"] = ic.qdot;
            return d;
          },
          with_note(doc::InitialCondition_kind,
                    fmt::format("Python: dict with type, phi ({}), q ({}), qdot.", doc::InitialCondition_phi,
                                doc::InitialCondition_q))
              .c_str())
      .def_property_readonly(
          "input",
          [](const PyScenario& s) {
            py::dict d;
            d["f"] = signal_list(s.scenario.input.f);
            d["tau"] = signal_list(s.scenario.input.tau);
            return d;
          },
          "[input] as resolved: {'f': [term, ...], 'tau': [...]}, each term a dict with its type and keys.")
      .def_property_readonly(
          "trajectory", [](const PyScenario& s) { return trajectory_table(s.scenario.trajectory); },
          with_note(doc::Scenario_trajectory,
                    "Python: a (rows, 6) array [t_start, t_end, rho_i_x, rho_i_y, rho_f_x, rho_f_y]; (0, 6) "
                    "open loop.")
              .c_str())
      .def_property_readonly(
          "stretch", [](const PyScenario& s) { return s.scenario.stretch == StretchModel::kStatic ? "static" : "none"; },
          fmt::format("{}: \"none\" or \"static\".\n\n{}", doc::Scenario_stretch, doc::StretchModel).c_str())
      .def_property_readonly("controller", [](const PyScenario& s) { return controller_dict(s.scenario); },
                             with_note(doc::ControllerSpec,
                                       fmt::format("Python: a dict (law, mode, sample_period, design ({}), the "
                                                   "law's gains, sensing, max_force, max_torque), None for an "
                                                   "open-loop scenario. The loop ({}):\n\nmode: {}\n\nsensing: {}",
                                                   doc::ControllerSpec_design, doc::Scenario_loop, doc::ControlMode,
                                                   doc::SensingOptions))
                                 .c_str())
      .def_property_readonly("output_directory", [](const PyScenario& s) { return s.scenario.output.directory; },
                             doc::OutputOptions_directory)
      .def("to_dict", [](const PyScenario& s) { return dict_from_table(s.document); },
           "The scenario document as written (file, text or dict), as nested dicts; keys left out take "
           "their defaults. scenario(s.to_dict()) reads it again.")
      .def(
          "initial_state",
          [](const PyScenario& s) {
            const CraneModel model(s.scenario.plant);
            Eigen::VectorXd q0, qdot0;
            initial_state(s.scenario, model, q0, qdot0);
            return py::make_tuple(q0, qdot0);
          },
          with_note(doc::initial_state, "Python: returns (q0, qdot0), two arrays of dof = 3 + modes.").c_str())
      .def("__repr__", [](const PyScenario& s) {
        const Scenario& c = s.scenario;
        return fmt::format("Scenario(name={}, source={}, law={}, duration={}, integrator={})",
                           py::repr(py::str(c.name)).cast<std::string>(), py::repr(py::str(c.source)).cast<std::string>(),
                           c.closed_loop() ? py::repr(py::str(c.controller.law)).cast<std::string>() : "None",
                           c.duration_given ? fmt::format("{}", c.simulation.duration) : "None",
                           to_string(c.simulation.integrator));
      });

  m.def(
      "load_scenario",
      [](const std::filesystem::path& path) {
        Scenario s = load_scenario(path);
        // Read again for the document (to_dict()); load_scenario has just read and parsed it.
        return make(std::move(s), toml::parse(file_text(path), path.string()));
      },
      py::arg("path"),
      with_note(doc::scenario_h, "Python: load_scenario(path) reads a scenario file; ScenarioError (a ValueError) "
                                 "carries the CLI's message.")
          .c_str());
  m.def(
      "parse_scenario",
      [](std::string_view text, std::string_view name) {
        Scenario s = parse_scenario(text, name);
        return make(std::move(s), toml::parse(text, name));
      },
      py::arg("text"), py::arg("name") = "<string>",
      with_note(doc::scenario_h, "Python: parse_scenario(text, name) reads TOML text; name stands for the file "
                                 "in messages and gives Scenario.name.")
          .c_str());
  m.def(
      "_scenario_from_dict",
      [](const py::handle& document, std::string_view name) {
        toml::table root = table_from_mapping(document, "");
        Scenario s = scenario_from_table(root, name);
        return make(std::move(s), std::move(root));
      },
      py::arg("document"), py::arg("name") = "<dict>",
      with_note(doc::scenario_table_h, "Python: use cranelab.scenario().").c_str());
}

}  // namespace cranelab::python

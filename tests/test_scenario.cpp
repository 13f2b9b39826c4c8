// Scenario loader: every key is read into the struct, every bad value is rejected with a message
// naming the file, the line, the key and the value; unknown keys and sections are errors.
#include "cranelab/scenario.h"

#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

namespace cranelab {
namespace {

constexpr const char* kFile = "scenarios/test.toml";
constexpr const char* kDuration = "[simulation]\nduration = 1\n";

Scenario parse(const std::string& text) { return parse_scenario(text, kFile); }

// The message of the ScenarioError that parsing `text` throws ("" and a test failure if none).
std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no ScenarioError for:\n" << text;
  return {};
}

// One key: a good value and how to see that it landed, a bad value and how it shows in the error.
struct KeyCase {
  std::string header;  // section header on line 1, e.g. "[plant]"
  std::string key;     // on line 2
  std::string good;
  std::function<bool(const Scenario&)> landed;
  std::string bad;
  std::string bad_shown;   // expected in the message (the value as printed)
  std::string extra = "";  // further lines of the same section (other required keys)
  std::string full_key() const {
    std::string h = header;
    h.erase(0, h.find_first_not_of('['));
    h.erase(h.find(']'));
    if (header.starts_with("[[")) h += "[0]";
    return h + "." + key;
  }
  std::string document(const std::string& value) const {
    std::string doc = fmt::format("{}\n{} = {}\n{}\n", header, key, value, extra);
    if (header == "[simulation]") {
      if (key != "duration")
        doc = fmt::format("{}\n{} = {}\nduration = 1\n{}\n", header, key, value, extra);
    } else {
      doc += kDuration;
    }
    return doc;
  }
};

std::vector<KeyCase> all_key_cases() {
  std::vector<KeyCase> c;
  // Every plant scalar from the one field table. Good: a value unlike the default; bad: below min.
  for (const ScalarField& f : plant_scalar_fields()) {
    const double good = CraneParams{}.*f.member * 1.5 + 0.25;
    c.push_back({"[plant]", std::string(f.key), fmt::format("{}", good),
                 [good, m = f.member](const Scenario& s) { return s.plant.*m == good; },
                 fmt::format("{}", f.min - 5.0), fmt::format("{}", f.min - 5.0)});
    c.push_back({"[plant]", std::string(f.key), fmt::format("{}", good),
                 [good, m = f.member](const Scenario& s) { return s.plant.*m == good; }, "\"abc\"",
                 "\"abc\": expected a number"});
  }
  c.push_back({"[plant]", "modes", "3", [](const Scenario& s) { return s.plant.modes == 3; }, "2.0",
               "2.0: expected an integer"});
  c.push_back({"[plant]", "modes", "3", [](const Scenario& s) { return s.plant.modes == 3; },
               "\"two\"", "\"two\": expected an integer"});
  c.push_back({"[plant]", "modes", "0", [](const Scenario& s) { return s.plant.modes == 0; }, "9",
               "9 is out of range"});
  c.push_back({"[plant]", "modes", "1", [](const Scenario& s) { return s.plant.modes == 1; }, "-1",
               "-1 is out of range"});
  c.push_back({"[plant]", "modes", "16", [](const Scenario& s) { return s.plant.modes == 16; },
               "17", "17 is out of range", "basis = \"orthonormal\""});
  c.push_back({"[plant]", "basis", "\"orthonormal\"",
               [](const Scenario& s) { return s.plant.basis == RitzBasisKind::kOrthonormal; },
               "\"legendre\"", "\"legendre\" is not one of: sine, orthonormal"});
  c.push_back({"[plant]", "basis", "\"sine\"",
               [](const Scenario& s) { return s.plant.basis == RitzBasisKind::kSine; }, "1",
               "1: expected a string"});
  c.push_back({"[plant]", "cable_damping", "[[1, 0.5], [0.5, 2]]",
               [](const Scenario& s) {
                 return s.plant.cable_damping.rows() == 2 && s.plant.cable_damping(0, 1) == 0.5 &&
                        s.plant.cable_damping(1, 1) == 2.0;
               },
               "[[1, 0], [0, 1], [0, 0]]", "found 3 rows"});
  c.push_back({"[plant]", "cable_damping", "[[1, 0], [0, 1]]",
               [](const Scenario& s) { return s.plant.cable_damping(1, 1) == 1.0; },
               "[[1, 0], [0]]", "found row 1 = [0]"});
  c.push_back({"[plant]", "cable_damping", "[[1, 0], [0, 1]]",
               [](const Scenario& s) { return s.plant.cable_damping(0, 0) == 1.0; },
               "[[1, \"x\"], [0, 1]]", "plant.cable_damping[0][1] = \"x\": expected a number"});
  c.push_back({"[plant]", "cable_damping_ratio", "0.05",
               [](const Scenario& s) { return s.plant.cable_damping_ratio == 0.05; }, "1.5",
               "1.5 is out of range; allowed: [0, 1)"});
  c.push_back({"[plant]", "cable_damping_ratio", "0",
               [](const Scenario& s) { return s.plant.cable_damping_ratio == 0.0; }, "-0.1",
               "-0.1 is out of range"});
  c.push_back({"[plant]", "cable_damping_length", "4.5",
               [](const Scenario& s) { return s.plant.cable_damping_length == 4.5; }, "6.0",
               "plant.cable_damping_length = 6 [m] is out of range"});
  c.push_back({"[plant]", "cable_damping_length", "4.5",
               [](const Scenario& s) { return s.plant.cable_damping_length == 4.5; }, "0",
               "plant.cable_damping_length = 0"});
  c.push_back({"[plant]", "allow_indefinite_damping", "true",
               [](const Scenario& s) { return s.plant.allow_indefinite_damping; }, "1",
               "1: expected a boolean"});

  // [initial], hanging equilibrium (the default type) and state.
  c.push_back({"[initial]", "type", "\"state\"",
               [](const Scenario& s) { return s.initial.kind == InitialCondition::Kind::kState; },
               "\"bogus\"", "\"bogus\"", "q = [0, 1, 0, 0, 0]"});
  c.push_back({"[initial]", "phi", "0.5", [](const Scenario& s) { return s.initial.phi == 0.5; },
               "-0.1", "-0.1"});
  c.push_back({"[initial]", "phi", "10", [](const Scenario& s) { return s.initial.phi == 10.0; },
               "60", "60"});  // l = 5 - 0.1 * 60 < 0
  c.push_back({"[initial]", "phi", "1", [](const Scenario& s) { return s.initial.phi == 1.0; },
               "\"one\"", "\"one\": expected a number"});
  c.push_back({"[initial]", "q_offset", "[0.1, 0, 0.01, 0, 0]",
               [](const Scenario& s) { return s.initial.q(0) == 0.1 && s.initial.q(2) == 0.01; },
               "[1, 2]", "[1, 2]: found 2 entries; required: 5"});
  c.push_back({"[initial]", "q_offset", "[0, 0, -0.5, 0, 0]",
               [](const Scenario& s) { return s.initial.q(2) == -0.5; }, "[0, 0, 2, 0, 0]",
               "[0, 0, 2, 0, 0]"});  // theta = 2 rad > pi/2
  c.push_back({"[initial]", "qdot", "[0, 0.1, 0, 0, 0]",
               [](const Scenario& s) { return s.initial.qdot(1) == 0.1; }, "[0, 0, 0]",
               "[0, 0, 0]: found 3 entries; required: 5"});
  c.push_back({"[initial]", "q", "[0.5, 1, 0.1, 0, 0]",
               [](const Scenario& s) { return s.initial.q(0) == 0.5 && s.initial.q(2) == 0.1; },
               "[0, 1, 2, 0, 0]", "[0, 1, 2, 0, 0]", "type = \"state\""});
  c.push_back({"[initial]", "q", "[0, 0, 0, 0, 0]",
               [](const Scenario& s) { return s.initial.q.size() == 5; }, "[0, 0, 0, 0, 0, 0]",
               "found 6 entries; required: 5", "type = \"state\""});
  c.push_back({"[initial]", "qdot", "[1, 0, 0, 0, 0]",
               [](const Scenario& s) { return s.initial.qdot(0) == 1.0; }, "[1, \"a\", 0, 0, 0]",
               "initial.qdot[1] = \"a\"", "type = \"state\"\nq = [0, 0, 0, 0, 0]"});

  // [input] terms: every type's keys.
  using K = SignalTerm::Kind;
  const auto f0 = [](const Scenario& s) -> const SignalTerm& { return s.input.f.terms.at(0); };
  const auto tau0 = [](const Scenario& s) -> const SignalTerm& { return s.input.tau.terms.at(0); };
  c.push_back({"[input.f]", "type", "\"sine\"",
               [f0](const Scenario& s) { return f0(s).kind == K::kSine; }, "\"holding\"",
               "\"holding\"", "amplitude = 1\nfrequency = 2"});
  c.push_back({"[input.tau]", "type", "\"holding\"",
               [tau0](const Scenario& s) { return tau0(s).kind == K::kHolding; }, "\"ramp\"",
               "\"ramp\""});
  c.push_back({"[input.f]", "value", "3",
               [f0](const Scenario& s) { return f0(s).kind == K::kConstant && f0(s).value == 3; },
               "\"x\"", "\"x\": expected a number", "type = \"constant\""});
  const std::string step = "type = \"step\"";
  c.push_back({"[input.f]", "before", "1", [f0](const Scenario& s) { return f0(s).before == 1; },
               "true", "true: expected a number", step + "\nafter = 2\ntime = 1"});
  c.push_back({"[input.f]", "after", "2", [f0](const Scenario& s) { return f0(s).after == 2; },
               "\"x\"", "\"x\"", step + "\ntime = 1"});
  c.push_back({"[input.f]", "time", "0.5", [f0](const Scenario& s) { return f0(s).time == 0.5; },
               "-1", "-1 [s] is out of range", step + "\nafter = 2"});
  const std::string sine = "type = \"sine\"";
  c.push_back({"[input.tau]", "amplitude", "4",
               [tau0](const Scenario& s) { return tau0(s).amplitude == 4; }, "[4]", "[4]",
               sine + "\nfrequency = 1"});
  c.push_back({"[input.tau]", "frequency", "0.5",
               [tau0](const Scenario& s) { return tau0(s).frequency == 0.5; }, "-1",
               "-1 [Hz] is out of range", sine + "\namplitude = 1"});
  c.push_back({"[input.tau]", "phase", "0.25",
               [tau0](const Scenario& s) { return tau0(s).phase == 0.25; }, "\"x\"", "\"x\"",
               sine + "\namplitude = 1\nfrequency = 1"});
  c.push_back({"[input.tau]", "offset", "7",
               [tau0](const Scenario& s) { return tau0(s).offset == 7; }, "inf",
               "inf: expected a finite number", sine + "\namplitude = 1\nfrequency = 1"});
  const std::string table = "type = \"table\"";
  c.push_back({"[input.f]", "times", "[0, 1.5]",
               [f0](const Scenario& s) {
                 return f0(s).times == std::vector<double>{0, 1.5};
               },
               "[1, 0]", "[1, 0]: entry 1", table + "\nvalues = [1, 2]"});
  c.push_back({"[input.f]", "values", "[3, 4]",
               [f0](const Scenario& s) {
                 return f0(s).values == std::vector<double>{3, 4};
               },
               "[1]", "[1]: found 1 entries; required: 2", table + "\ntimes = [0, 1]"});
  c.push_back({"[input.tau]", "scale", "2",
               [tau0](const Scenario& s) { return tau0(s).scale == 2; }, "\"x\"", "\"x\"",
               "type = \"holding\""});
  c.push_back({"[[input.tau]]", "value", "5",
               [tau0](const Scenario& s) { return tau0(s).value == 5; }, "nan",
               "nan: expected a finite number", "type = \"constant\""});

  // [simulation]
  using S = const Scenario&;
  c.push_back({"[simulation]", "duration", "2.5", [](S s) { return s.simulation.duration == 2.5; },
               "-1", "-1 [s] is out of range; allowed: (0, inf)"});
  c.push_back({"[simulation]", "duration", "3", [](S s) { return s.simulation.duration == 3; }, "0",
               "0 [s] is out of range"});
  c.push_back({"[simulation]", "integrator", "\"rk4\"",
               [](S s) { return s.simulation.integrator == IntegratorKind::kRk4; }, "\"rk5\"",
               "\"rk5\""});
  c.push_back({"[simulation]", "integrator", "\"cvode\"",
               [](S s) { return s.simulation.integrator == IntegratorKind::kCvodeBdf; }, "4",
               "4: expected a string"});
  c.push_back({"[simulation]", "rtol", "1e-6",
               [](S s) { return s.simulation.integrator_options.rtol == 1e-6; }, "2",
               "2 is out of range; allowed: (0, 1)"});
  c.push_back({"[simulation]", "atol", "1e-9",
               [](S s) { return s.simulation.integrator_options.atol == 1e-9; }, "0", "0"});
  c.push_back({"[simulation]", "fixed_step", "1e-4",
               [](S s) { return s.simulation.integrator_options.fixed_step == 1e-4; }, "0", "0"});
  c.push_back({"[simulation]", "initial_step", "1e-5",
               [](S s) { return s.simulation.integrator_options.initial_step == 1e-5; }, "-1",
               "-1"});
  c.push_back({"[simulation]", "max_step", "0.1",
               [](S s) { return s.simulation.integrator_options.max_step == 0.1; }, "-0.5",
               "-0.5"});
  c.push_back({"[simulation]", "max_steps", "1000",
               [](S s) { return s.simulation.integrator_options.max_steps == 1000; }, "0", "0"});
  c.push_back({"[simulation]", "max_steps", "2000",
               [](S s) { return s.simulation.integrator_options.max_steps == 2000; }, "1.5",
               "1.5: expected an integer"});
  c.push_back({"[simulation]", "cvode_max_order", "3",
               [](S s) { return s.simulation.integrator_options.cvode_max_order == 3; }, "6",
               "6 is out of range; allowed: integer 1..5"});
  c.push_back({"[simulation]", "cvode_stability_limit_detection", "false",
               [](S s) { return !s.simulation.integrator_options.cvode_stability_limit_detection; },
               "1", "expected a boolean"});
  c.push_back({"[simulation]", "quadrature_error_control", "true",
               [](S s) { return s.simulation.integrator_options.quadrature_error_control; },
               "\"yes\"", "expected a boolean"});
  c.push_back({"[simulation]", "radau5_patient_newton", "true",
               [](S s) { return s.simulation.integrator_options.radau5_patient_newton; }, "1",
               "expected a boolean"});
  c.push_back({"[simulation]", "radau5_jacobian_reuse", "0.05",
               [](S s) { return s.simulation.integrator_options.radau5_jacobian_reuse == 0.05; },
               "1", "1 is out of range; allowed: [0, 1)"});
  c.push_back({"[simulation]", "min_hoist_length", "0.5",
               [](S s) { return s.simulation.min_hoist_length == 0.5; }, "5",
               "5 [m] is out of range; allowed: (0, 5)"});
  c.push_back({"[simulation]", "slack_tension", "1",
               [](S s) { return s.simulation.slack_tension == 1; }, "-1", "-1 [N]"});

  // [output]
  c.push_back({"[output]", "interval", "0.05",
               [](S s) { return s.simulation.output_interval == 0.05; }, "0",
               "0 [s] is out of range"});
  c.push_back({"[output]", "directory", "\"results/x\"",
               [](S s) { return s.output.directory == "results/x"; }, "3", "3: expected a string"});
  c.push_back({"[output]", "directory", "\"r\"", [](S s) { return s.output.directory == "r"; },
               "\"\"", "\"\""});

  // [trajectory], [controller], [sensing], [actuator]: a closed-loop document around the key.
  const std::string traj = "[trajectory]\ntable = [[0, 1, 0, 4, 0, 4]]\nstretch = \"none\"\n";
  auto law = [&](const std::string& name, const std::string& more = "") {
    return fmt::format("law = \"{}\"\n{}{}", name, more, traj);
  };
  const std::string sampled = "[controller]\nlaw = \"asmc_5_1\"\nmode = \"sampled\"\nsample_rate = 500\n";
  c.push_back({"[controller]", "law", "\"mu_tip\"", [](S s) { return s.controller.law == "mu_tip"; },
               "\"lqr\"", "\"lqr\": unknown controller; allowed: mu_tip, pd1", traj});
  c.push_back({"[controller]", "mode", "\"sampled\"",
               [](S s) { return s.loop.mode == ControlMode::kSampled; }, "\"discrete\"",
               "\"discrete\": allowed: \"continuous\", \"sampled\"", law("asmc_5_1", "sample_rate = 500\n")});
  c.push_back({"[controller]", "sample_rate", "500",
               [](S s) { return s.loop.sample_period == 1.0 / 500; }, "0", "0 [Hz] is out of range",
               law("asmc_5_1", "mode = \"sampled\"\n")});
  c.push_back({"[controller]", "mu", "0.9", [](S s) { return s.controller.mu_tip.mu == 0.9; }, "1.0",
               "1.0 is out of range; allowed: [0, 1)", law("mu_tip")});
  c.push_back({"[controller]", "mu", "0.9", [](S s) { return s.controller.mu_tip.mu == 0.9; }, "-0.1",
               "-0.1 is out of range", law("mu_tip")});
  c.push_back({"[controller]", "lambda", "[2, 3]",
               [](S s) { return s.controller.mu_tip.lambda == Eigen::Vector2d(2, 3).asDiagonal().toDenseMatrix(); },
               "[1, -1]", "smallest eigenvalue -1", law("mu_tip")});
  c.push_back({"[controller]", "lambda", "[2, 3]",
               [](S s) { return s.controller.mu_tip.lambda(1, 1) == 3; }, "[1, 2, 3]",
               "an array of 2 numbers (the diagonal) or of 2 arrays of 2 numbers", law("mu_tip")});
  c.push_back({"[controller]", "kd", "[[2, 1], [1, 2]]",
               [](S s) { return s.controller.mu_tip.kd(0, 1) == 1; }, "[[1, 2], [0, 1]]",
               "is not symmetric", law("mu_tip")});
  c.push_back({"[controller]", "kd", "[5, 6]", [](S s) { return s.controller.pd.kd(1, 1) == 6; },
               "[0, 1]", "smallest eigenvalue 0", law("pd2")});
  c.push_back({"[controller]", "jacobian", "\"printed\"",
               [](S s) { return s.controller.mu_tip.jacobian == FlexJacobianForm::kPrinted; },
               "\"other\"", "\"other\": allowed: \"consistent\", \"printed\"", law("mu_tip")});
  c.push_back({"[controller]", "lambda", "[16, 4]",
               [](S s) { return s.controller.sliding.lambda == Eigen::Vector2d(16, 4); },
               "[[1, 0.5], [0.5, 1]]", "lambda = diag(lambda_1, lambda_2) with both > 0", law("asmc_qa")});
  c.push_back({"[controller]", "alpha", "2.5", [](S s) { return s.controller.sliding.alpha == 2.5; },
               "\"x\"", "\"x\": expected a number", law("asmc_qa")});
  c.push_back({"[controller]", "gamma", "2.0",
               [](S s) { return s.controller.sliding.gamma == 2.0 * AdaptiveGain::Identity(); },
               "[1, 1, 1, 1, 1, 1, 1, 1, 1, 1, 1, -1]", "smallest eigenvalue -1", law("asmc_qa")});
  c.push_back({"[controller]", "gamma", "[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 5, 5]",
               [](S s) { return s.controller.sliding.gamma(11, 11) == 5 && s.controller.sliding.gamma(0, 0) == 0; },
               "[0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 5, -5]", "positive semidefinite", law("asmc_5_2")});
  c.push_back({"[controller]", "gamma", "1.0", [](S s) { return s.controller.sliding.gamma(3, 3) == 1; },
               "0.0", "positive definite", law("asmc_rho_a")});
  c.push_back({"[controller]", "epsilon", "0.02", [](S s) { return s.controller.sliding.epsilon == 0.02; },
               "0", "0 is out of range; allowed: (0, inf)", law("asmc_boundary")});
  c.push_back({"[controller]", "initial_estimate", "\"zero\"",
               [](S s) { return s.controller.sliding.initial_estimate == AdaptiveInit::kZero; },
               "\"guess\"", "\"guess\": allowed: \"nominal\", \"zero\"", law("asmc_qa")});
  c.push_back({"[controller]", "delta_theta", "500",
               [](S s) { return s.controller.sliding.delta_theta == 500.0; }, "-1", "-1 is out of range",
               law("asmc_qa")});
  c.push_back({"[controller]", "delta_phi", "0.5",
               [](S s) { return s.controller.sliding.delta_phi == 0.5; }, "-2", "-2 is out of range",
               law("asmc_boundary", "epsilon = 0.1\n")});
  c.push_back({"[controller]", "delta_rate", "\"signed\"",
               [](S s) { return s.controller.sliding.delta_rate == DeltaRate::kSigned; }, "\"both\"",
               "\"both\": allowed: \"absolute\"", law("asmc_rho_a")});
  c.push_back({"[controller]", "design", "{ payload_mass = 450.0 }",
               [](S s) { return s.controller.design.payload_mass == 450.0 && s.plant.payload_mass == 500.0; },
               "{ payload_mass = -1.0 }", "plant.payload_mass = -1", law("asmc_qa")});
  c.push_back({"[controller]", "design", "{ payload_mass = 450.0 }",
               [](S s) { return s.controller.design.payload_mass == 450.0; },
               "{ modes = 3 }", "unknown key 'controller.design.modes'", law("asmc_qa")});
  const std::string ctl = "[controller]\nlaw = \"asmc_qa\"\n";
  c.push_back({"[trajectory]", "table", "[[0, 2, 0, 5, 1, 4]]",
               [](S s) { return s.trajectory.size() == 1 && s.trajectory[0].rho_f == Eigen::Vector2d(1, 4); },
               "[[0, 2, 0, 5, 1]]", "found row 1 = [0, 2, 0, 5, 1]", ctl});
  c.push_back({"[trajectory]", "table", "[[0, 2, 0, 5, 1, 4]]",
               [](S s) { return s.loop.reference.has_value(); },
               "[[0, 1, 0, 5, 0, 5], [2, 3, 0, 5, 0, 5]]", "gap in time", ctl});
  c.push_back({"[trajectory]", "table", "[[0, 2, 0, 5, 1, 4]]",
               [](S s) { return s.trajectory[0].t_end == 2; },
               "[[0, 1, 0, 5, 0, 5], [1, 3, 0, 4, 0, 5]]", "discontinuous position", ctl});
  c.push_back({"[trajectory]", "stretch", "\"none\"", [](S s) { return s.stretch == StretchModel::kNone; },
               "\"elastic\"", "\"elastic\": allowed: \"none\"",
               "table = [[0, 1, 0, 4, 0, 4]]\n" + ctl});
  const std::string rig = "resolution = [1e-4, 1e-3, 1e-3]\n" + sampled + traj;
  c.push_back({"[sensing]", "kind", "\"rig\"",
               [](S s) { return s.loop.sensing.kind == SensingOptions::Kind::kRig; }, "\"camera\"",
               "\"camera\": allowed: \"ideal\", \"rig\"", sampled + traj});
  c.push_back({"[sensing]", "resolution", "[1e-4, 2e-3, 3e-3]",
               [](S s) { return s.loop.sensing.resolution(2) == 3e-3; }, "[1, 2]",
               "found 2 entries; required: 3", "kind = \"rig\"\n" + sampled + traj});
  c.push_back({"[sensing]", "noise_std", "[1e-5, 0, 0]",
               [](S s) { return s.loop.sensing.noise_std(0) == 1e-5; }, "[-1, 0, 0]",
               "entries must be >= 0", "kind = \"rig\"\n" + sampled + traj});
  c.push_back({"[sensing]", "position_cutoff_hz", "50",
               [](S s) { return s.loop.sensing.position_cutoff_hz == 50; }, "-1", "-1 [Hz] is out of range",
               "kind = \"rig\"\n" + sampled + traj});
  c.push_back({"[sensing]", "rate_cutoff_hz", "30",
               [](S s) { return s.loop.sensing.rate_cutoff_hz == 30; }, "0", "0 [Hz] is out of range",
               "kind = \"rig\"\n" + sampled + traj});
  c.push_back({"[sensing]", "rate_cutoff_hz", "30",
               [](S s) { return s.loop.sensing.rate_cutoff_hz == 30; }, "400", "below the Nyquist frequency 250 Hz",
               "kind = \"rig\"\n" + sampled + traj});
  c.push_back({"[sensing]", "seed", "7", [](S s) { return s.loop.sensing.seed == 7u; }, "-1",
               "-1 is out of range", "kind = \"rig\"\n" + sampled + traj});
  c.push_back({"[actuator]", "max_force", "100", [](S s) { return s.loop.limits.max_force == 100; }, "0",
               "0 [N] is out of range", sampled + traj});
  c.push_back({"[actuator]", "max_torque", "10", [](S s) { return s.loop.limits.max_torque == 10; }, "-1",
               "-1 [N m] is out of range", sampled + traj});
  c.push_back({"[initial]", "type", "\"trajectory_start\"",
               [](S s) { return s.initial.kind == InitialCondition::Kind::kTrajectoryStart; }, "\"start\"",
               "\"trajectory_start\"", ctl + traj});
  (void)rig;
  return c;
}

class KeyTest : public ::testing::TestWithParam<KeyCase> {};

TEST_P(KeyTest, GoodValueLandsInTheStruct) {
  const KeyCase& c = GetParam();
  const std::string doc = c.document(c.good);
  Scenario s;
  ASSERT_NO_THROW(s = parse(doc)) << doc;
  EXPECT_TRUE(c.landed(s)) << doc;
}

TEST_P(KeyTest, BadValueIsRejectedWithFileLineKeyAndValue) {
  const KeyCase& c = GetParam();
  const std::string doc = c.document(c.bad);
  const std::string msg = error_of(doc);
  EXPECT_NE(msg.find(std::string(kFile) + ":2: "), std::string::npos) << msg << "\n" << doc;
  EXPECT_NE(msg.find(c.full_key()), std::string::npos) << msg << "\n" << doc;
  EXPECT_NE(msg.find(c.bad_shown), std::string::npos) << msg << "\n" << doc;
}

INSTANTIATE_TEST_SUITE_P(AllKeys, KeyTest, ::testing::ValuesIn(all_key_cases()),
                         [](const ::testing::TestParamInfo<KeyCase>& info) {
                           std::string name = info.param.full_key();
                           for (char& ch : name) {
                             if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
                           }
                           return fmt::format("{}_{}", info.index, name);
                         });

TEST(Scenario, DescriptionIsReadAndMustBeAString) {
  EXPECT_EQ(parse(std::string("description = \"a test\"\n") + kDuration).description, "a test");
  const std::string msg = error_of(std::string("description = 3\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:1: description = 3: expected a string"),
            std::string::npos)
      << msg;
}

TEST(Scenario, DefaultsAreTheStructDefaults) {
  const Scenario s = parse(kDuration);
  const CraneParams d;
  for (const ScalarField& f : plant_scalar_fields()) EXPECT_EQ(s.plant.*f.member, d.*f.member);
  EXPECT_EQ(s.plant.modes, d.modes);
  EXPECT_EQ(s.plant.cable_damping.size(), 0);
  EXPECT_LT(s.plant.cable_damping_ratio, 0.0);
  EXPECT_EQ(s.initial.kind, InitialCondition::Kind::kHangingEquilibrium);
  EXPECT_EQ(s.initial.phi, 0.0);
  EXPECT_EQ(s.initial.q, Eigen::VectorXd::Zero(5));
  EXPECT_EQ(s.initial.qdot, Eigen::VectorXd::Zero(5));
  EXPECT_TRUE(s.input.f.terms.empty());
  EXPECT_TRUE(s.input.tau.terms.empty());
  const SimulationOptions so;
  EXPECT_EQ(s.simulation.integrator, so.integrator);
  EXPECT_EQ(s.simulation.integrator_options.rtol, so.integrator_options.rtol);
  EXPECT_EQ(s.simulation.min_hoist_length, so.min_hoist_length);
  EXPECT_EQ(s.simulation.output_interval, 0.01);
  EXPECT_EQ(s.output.directory, "out/test");
  EXPECT_EQ(s.name, "test");
  EXPECT_EQ(s.source, kFile);
}

// BDF stability-limit detection guards against the axial modes: on by default with modes, off for
// the rigid cable; either can be set explicitly.
TEST(Scenario, StabilityLimitDetectionDefaultsToHavingModes) {
  const auto detection = [](const std::string& text) {
    return parse(text).simulation.integrator_options.cvode_stability_limit_detection;
  };
  EXPECT_TRUE(detection("[plant]\nmodes = 2\n[simulation]\nduration = 1\n"));
  EXPECT_FALSE(detection("[plant]\nmodes = 0\n[simulation]\nduration = 1\n"));
  EXPECT_TRUE(detection(
      "[plant]\nmodes = 0\n[simulation]\nduration = 1\ncvode_stability_limit_detection = true\n"));
  EXPECT_FALSE(detection(
      "[plant]\nmodes = 2\n[simulation]\nduration = 1\ncvode_stability_limit_detection = false\n"));
}

// The quadratures stay out of the error test unless a scenario asks (CVODES' default).
TEST(Scenario, QuadratureErrorControlIsOffByDefault) {
  EXPECT_FALSE(parse("[simulation]\nduration = 1\n")
                   .simulation.integrator_options.quadrature_error_control);
}

// The duration is needed to simulate, not to read the model: a scenario without it parses (for
// `cranelab model`, `cranelab analyze`), and simulating it fails naming the key and the file.
TEST(Scenario, DurationIsRequiredToSimulateOnly) {
  const Scenario without = parse("[plant]\nmodes = 1\n");
  EXPECT_FALSE(without.duration_given);
  EXPECT_EQ(without.plant.modes, 1);
  EXPECT_TRUE(parse("[simulation]\nduration = 2\n").duration_given);
  for (const char* text : {"[plant]\nmodes = 1\n", "[simulation]\nrtol = 1e-6\n"}) {
    try {
      simulate_scenario(parse(text));
      ADD_FAILURE() << "simulated without a duration:\n" << text;
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find("scenarios/test.toml: simulation.duration is required to "
                                           "simulate"),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(Scenario, UnknownKeyInEverySectionIsRejected) {
  struct Case {
    std::string doc, key;
    int line;
  };
  const std::vector<Case> cases = {
      {"[plant]\nmodes = 2\npayload_mas = 5\n", "plant.payload_mas", 3},
      {"[initial]\nphi = 0\nq = [0, 0, 0, 0, 0]\n", "initial.q", 3},  // q is for type = state
      {"[initial]\ntype = \"state\"\nq = [0, 0, 0, 0, 0]\nphi = 1\n", "initial.phi", 4},
      {"[input]\nforce = 3\n", "input.force", 2},
      {"[input.f]\ntype = \"constant\"\nvalue = 1\namplitude = 2\n", "input.f.amplitude", 4},
      {"[[input.tau]]\ntype = \"holding\"\n[[input.tau]]\ntype = \"sine\"\namplitude = 1\n"
       "frequency = 1\nvalue = 3\n",
       "input.tau[1].value", 7},
      {"[simulation]\nduration = 1\ndurration = 2\n", "simulation.durration", 3},
      {"[output]\nintervall = 0.1\n", "output.intervall", 2},
  };
  for (const Case& c : cases) {
    const std::string doc =
        c.doc.find("[simulation]") == std::string::npos ? c.doc + kDuration : c.doc;
    const std::string msg = error_of(doc);
    EXPECT_NE(msg.find(fmt::format("{}:{}: unknown key '{}'", kFile, c.line, c.key)),
              std::string::npos)
        << msg;
    EXPECT_NE(msg.find("allowed keys: "), std::string::npos) << msg;
  }
  // The allowed keys of a term are those of its type.
  const std::string msg = error_of(
      std::string("[input.f]\ntype = \"constant\"\nvalue = 1\namplitude = 2\n") + kDuration);
  EXPECT_NE(msg.find("for input.f.type = \"constant\"; allowed keys: type, value"),
            std::string::npos)
      << msg;
  const std::string sim = error_of("[simulation]\nduration = 1\ndurration = 2\n");
  EXPECT_NE(sim.find("allowed keys: duration, integrator, rtol"), std::string::npos) << sim;
}

TEST(Scenario, UnknownSectionAndTopLevelKeyAreRejected) {
  std::string msg = error_of(std::string(kDuration) + "[plotting]\nwidth = 3\n");
  EXPECT_NE(msg.find("scenarios/test.toml:3: unknown section '[plotting]'"), std::string::npos)
      << msg;
  msg = error_of(std::string("speed = 3\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:1: unknown key 'speed'"), std::string::npos) << msg;
  msg = error_of(std::string("plant = 3\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:1: plant = 3: expected a table"), std::string::npos)
      << msg;
}

TEST(Scenario, SyntaxErrorIsReportedWithItsLine) {
  const std::string msg = error_of("[plant]\nmodes = 2\ntrolley_mass = = 3\n");
  EXPECT_NE(msg.find("scenarios/test.toml:3: TOML syntax error"), std::string::npos) << msg;
}

TEST(Scenario, IntegersAreAcceptedForFloats) {
  const Scenario s = parse(
      "[plant]\npayload_mass = 450\ngravity = 10\ncable_damping = [[1, 0], [0, 1]]\n"
      "[initial]\nphi = 1\nq_offset = [1, 0, 0, 0, 0]\n"
      "[input]\nf = { type = \"step\", after = 100, time = 1 }\n"
      "[simulation]\nduration = 2\nmax_step = 1\n[output]\ninterval = 1\n");
  EXPECT_EQ(s.plant.payload_mass, 450.0);
  EXPECT_EQ(s.plant.gravity, 10.0);
  EXPECT_EQ(s.plant.cable_damping(0, 0), 1.0);
  EXPECT_EQ(s.initial.phi, 1.0);
  EXPECT_EQ(s.initial.q(0), 1.0);
  EXPECT_EQ(s.input.f.terms.at(0).after, 100.0);
  EXPECT_EQ(s.simulation.duration, 2.0);
  EXPECT_EQ(s.simulation.integrator_options.max_step, 1.0);
  EXPECT_EQ(s.simulation.output_interval, 1.0);
}

TEST(Scenario, FloatIsRejectedForModes) {
  const std::string msg = error_of(std::string("[plant]\nmodes = 2.0\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:2: plant.modes = 2.0: expected an integer"),
            std::string::npos)
      << msg;
}

TEST(Scenario, ArraySizesFollowModes) {
  // With modes = 3 the state has 3 + 3 = 6 coordinates and D_ee is 3 x 3.
  const std::string ok = std::string(
                             "[plant]\nmodes = 3\ncable_damping = [[1,0,0],[0,1,0],[0,0,1]]\n"
                             "[initial]\nq_offset = [0, 0, 0, 0, 0, 0]\n") +
                         kDuration;
  EXPECT_EQ(parse(ok).initial.q.size(), 6);
  std::string msg =
      error_of(std::string("[plant]\nmodes = 3\n[initial]\nqdot = [0, 0, 0, 0, 0]\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:4: initial.qdot = [0, 0, 0, 0, 0]: found 5 entries; "
                     "required: 6 (3 + plant.modes, plant.modes = 3)"),
            std::string::npos)
      << msg;
  msg = error_of(std::string("[plant]\nmodes = 3\ncable_damping = [[1, 0], [0, 1]]\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:3: plant.cable_damping must be an array of 3 arrays of "
                     "3 numbers (plant.modes = 3); found 2 rows"),
            std::string::npos)
      << msg;
}

TEST(Scenario, ThesisDampingNeedsAllowIndefiniteDamping) {
  // Thesis Section 3.4: D_ee = [[12.4842, 11.5019], [0.5751, 1.2484]] has an indefinite
  // symmetric part (eigenvalue < 0).
  const std::string d = "cable_damping = [[12.4842, 11.5019], [0.5751, 1.2484]]\n";
  const std::string msg = error_of("[plant]\nmodes = 2\n" + d + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:3: plant.cable_damping"), std::string::npos) << msg;
  EXPECT_NE(msg.find("allow_indefinite_damping"), std::string::npos) << msg;
  const Scenario s = parse("[plant]\nmodes = 2\nallow_indefinite_damping = true\n" + d + kDuration);
  EXPECT_EQ(s.plant.cable_damping(0, 1), 11.5019);
  EXPECT_TRUE(s.plant.allow_indefinite_damping);
}

TEST(Scenario, CableDampingAndRatioTogetherAreRejected) {
  const std::string msg = error_of(std::string("[plant]\ncable_damping_ratio = 0.05\n"
                                               "cable_damping = [[1, 0], [0, 1]]\n") +
                                   kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:3: plant.cable_damping and plant.cable_damping_ratio"),
            std::string::npos)
      << msg;
}

TEST(Scenario, ValidateErrorPointsAtTheOffendingKey) {
  // A combination rule of CraneParams::validate(): density 0 only with modes = 0.
  const std::string msg =
      error_of(std::string("[plant]\nmodes = 2\n\ncable_density = 0\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:4: plant.cable_density = 0"), std::string::npos) << msg;
  EXPECT_NO_THROW(parse(std::string("[plant]\nmodes = 0\ncable_density = 0\n") + kDuration));
}

TEST(Scenario, MissingRequiredTermKeysAreNamed) {
  std::string msg =
      error_of(std::string("[input.f]\ntype = \"sine\"\namplitude = 1\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:1: input.f.frequency is required for input.f.type = "
                     "\"sine\""),
            std::string::npos)
      << msg;
  msg = error_of(std::string("[input.tau]\nvalue = 1\n") + kDuration);
  EXPECT_NE(msg.find("input.tau.type is required; allowed: \"constant\""), std::string::npos)
      << msg;
  msg = error_of(std::string("[initial]\ntype = \"state\"\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:1: initial.q is required"), std::string::npos) << msg;
  msg = error_of(std::string("[input]\nf = 3\n") + kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:2: input.f = 3: expected a table"), std::string::npos)
      << msg;
}

TEST(Scenario, InputTermsAreSummedInOrder) {
  const Scenario s =
      parse(std::string("[[input.tau]]\ntype = \"holding\"\nscale = 0.5\n"
                        "[[input.tau]]\ntype = \"sine\"\namplitude = 2\n"
                        "frequency = 0.5\nphase = 1\noffset = 3\n"
                        "[input]\nf = [{ type = \"constant\", value = 1 },\n"
                        "     { type = \"table\", times = [0, 1], values = [2, 4] }]\n") +
            kDuration);
  ASSERT_EQ(s.input.tau.terms.size(), 2u);
  EXPECT_EQ(s.input.tau.terms[0].kind, SignalTerm::Kind::kHolding);
  EXPECT_EQ(s.input.tau.terms[0].scale, 0.5);
  EXPECT_EQ(s.input.tau.terms[1].kind, SignalTerm::Kind::kSine);
  EXPECT_EQ(s.input.tau.terms[1].offset, 3.0);
  ASSERT_EQ(s.input.f.terms.size(), 2u);
  EXPECT_EQ(s.input.f.terms[0].value, 1.0);
  EXPECT_EQ(s.input.f.terms[1].values, (std::vector<double>{2, 4}));
  const std::string msg =
      error_of(std::string("[input]\nf = [{ type = \"constant\", value = 1 },\n"
                           "  { type = \"sine\", amplitude = 1, frequency = -2 }]\n") +
               kDuration);
  EXPECT_NE(msg.find("scenarios/test.toml:3: input.f[1].frequency = -2 [Hz] is out of range"),
            std::string::npos)
      << msg;
}

TEST(Scenario, InitialStateOnTheModel) {
  const Scenario s = parse(std::string("[initial]\nphi = 2\nq_offset = [0.5, 0, 0.1, 1e-4, 0]\n"
                                       "qdot = [1, 0, 0, 0, 0]\n") +
                           kDuration);
  const CraneModel model(s.plant);
  Eigen::VectorXd q0, qdot0;
  initial_state(s, model, q0, qdot0);
  const Eigen::VectorXd expected = model.hanging_equilibrium(2.0).q + s.initial.q;
  EXPECT_EQ(q0, expected);
  EXPECT_EQ(qdot0(0), 1.0);

  const Scenario st =
      parse(std::string("[initial]\ntype = \"state\"\nq = [0, 1, 0.2, 0, 0]\n") + kDuration);
  initial_state(st, model, q0, qdot0);
  EXPECT_EQ(q0, st.initial.q);
  EXPECT_EQ(qdot0, Eigen::VectorXd::Zero(5));

  // A scenario built in code bypasses the parser's checks; initial_state still rejects it.
  Scenario bad = s;
  bad.initial.phi = 100.0;  // l = 5 - 0.1 * 100 < 0
  try {
    initial_state(bad, model, q0, qdot0);
    ADD_FAILURE() << "no ScenarioError";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("initial.phi = 100"), std::string::npos) << e.what();
  }
  bad = st;
  bad.initial.q.resize(4);
  EXPECT_THROW(initial_state(bad, model, q0, qdot0), ScenarioError);
}

TEST(Scenario, LoadScenarioNamesAMissingFile) {
  try {
    load_scenario("/nonexistent/dir/x.toml");
    ADD_FAILURE() << "no ScenarioError";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/x.toml: cannot open"), std::string::npos)
        << e.what();
  }
}

TEST(Scenario, LoadScenarioRefusesADirectory) {
  const auto dir = std::filesystem::temp_directory_path();
  try {
    load_scenario(dir);
    ADD_FAILURE() << "no ScenarioError";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory, not a scenario file"), std::string::npos) << e.what();
  }
}

TEST(Scenario, LoadScenarioReadsAFileAndNamesItsStem) {
  const auto path = std::filesystem::temp_directory_path() /
                    fmt::format("cranelab_test_scenario_{}.toml",
                                ::testing::UnitTest::GetInstance()->random_seed());
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("[simulation]\nduration = 1\n[output]\nintervall = 1\n", f);
    std::fclose(f);
  }
  try {
    load_scenario(path);
    ADD_FAILURE() << "no ScenarioError";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string() + ":4: unknown key 'output.intervall'"),
              std::string::npos)
        << e.what();
  }
  {
    std::FILE* f = std::fopen(path.c_str(), "w");
    std::fputs("[simulation]\nduration = 1\n", f);
    std::fclose(f);
  }
  const Scenario s = load_scenario(path);
  EXPECT_EQ(s.name, path.stem().string());
  EXPECT_EQ(s.output.directory, "out/" + path.stem().string());
  std::filesystem::remove(path);
}

TEST(Scenario, ClosedLoopSectionsMustFitTogether) {
  const std::string traj = "[trajectory]\ntable = [[0, 1, 0, 4, 0, 4]]\n";
  const std::string ctl = "[controller]\nlaw = \"asmc_qa\"\n";
  struct Case { std::string doc, fragment; };
  const std::vector<Case> cases = {
      {ctl, "[controller] needs a [trajectory] to track"},
      {traj, "[trajectory] needs a [controller] to track it"},
      {"[sensing]\nkind = \"rig\"\n", "[sensing] needs a [controller]"},
      {"[actuator]\nmax_force = 3\n", "[actuator] needs a [controller]"},
      {ctl + traj + "[input]\nf = { type = \"constant\", value = 1 }\n", "exclude each other"},
      {"[controller]\nlaw = \"asmc_boundary\"\n" + traj, "controller.epsilon is required"},
      {"[controller]\nlaw = \"asmc_qa\"\nmode = \"sampled\"\n" + traj, "controller.sample_rate is required"},
      {ctl + "sample_rate = 100\n" + traj, "only used with controller.mode = \"sampled\""},
      {ctl + traj + "[sensing]\nkind = \"rig\"\n", "needs controller.mode = \"sampled\""},
      {ctl + traj + "[sensing]\nresolution = [1, 1, 1]\n", "need sensing.kind = \"rig\""},
      {"[controller]\nlaw = \"mu_tip\"\nepsilon = 0.1\n" + traj,
       "unknown key 'controller.epsilon' for controller.law = \"mu_tip\""},
      {"[controller]\nlaw = \"asmc_5_1\"\ngamma = 1\n" + traj, "unknown key 'controller.gamma'"},
      {"[plant]\nmodes = 0\n" + ctl + traj + "stretch = \"static\"\n", "needs a flexible cable"},
      {"[initial]\ntype = \"trajectory_start\"\n", "needs a [trajectory]"},
  };
  for (const Case& c : cases) {
    const std::string msg = error_of(c.doc + kDuration);
    EXPECT_NE(msg.find(c.fragment), std::string::npos) << msg << "\n--\n" << c.doc;
    EXPECT_EQ(msg.rfind(kFile, 0), 0u) << msg;
  }
}

TEST(Scenario, ClosedLoopDefaults) {
  const Scenario s = parse(std::string("[plant]\nmodes = 2\n[controller]\nlaw = \"mu_tip\"\n"
                                       "[trajectory]\ntable = [[0, 1, 0, 4, 0, 4]]\n") + kDuration);
  EXPECT_TRUE(s.closed_loop());
  EXPECT_EQ(s.stretch, StretchModel::kStatic);  // an elastic plant stretches by default
  EXPECT_EQ(s.loop.mode, ControlMode::kContinuous);
  EXPECT_EQ(s.loop.sensing.kind, SensingOptions::Kind::kIdeal);
  EXPECT_EQ(s.controller.mu_tip.mu, MuTipConfig{}.mu);
  EXPECT_EQ(s.controller.design.payload_mass, s.plant.payload_mass);
  const Scenario r = parse(std::string("[plant]\nmodes = 0\n[controller]\nlaw = \"asmc_5_2\"\n"
                                       "[trajectory]\ntable = [[0, 1, 0, 4, 0, 4]]\n") + kDuration);
  EXPECT_EQ(r.stretch, StretchModel::kNone);
  // (5.2): Gamma = diag(0_10, 10, 10) unless given.
  EXPECT_EQ(r.controller.sliding.gamma.diagonal().head<10>().norm(), 0.0);
  EXPECT_EQ(r.controller.sliding.gamma(10, 10), 10.0);
  EXPECT_EQ(r.controller.sliding.feedforward, SlidingFeedforward::kGravity);
}

}  // namespace
}  // namespace cranelab

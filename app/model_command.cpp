// `cranelab model SCENARIO --state x1,...,x2n [--input f,tau]`: the model at one state as JSON,
// for checking the equations of motion against an independent derivation.
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <fmt/format.h>
#include <toml++/toml.h>

#include "commands.h"
#include "cranelab/crane_model.h"
#include "cranelab/scenario.h"

namespace cranelab::app {
namespace {

std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}

// "a,b,c" -> numbers; throws std::invalid_argument naming the option and the bad entry.
std::vector<double> parse_number_list(std::string_view text, std::string_view option) {
  std::vector<double> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    const std::string_view item =
        trim(text.substr(start, comma == std::string_view::npos ? comma : comma - start));
    double v = 0.0;
    const char* end = item.data() + item.size();
    const auto [ptr, ec] = std::from_chars(item.data(), end, v);
    if (item.empty() || ec != std::errc() || ptr != end || !std::isfinite(v)) {
      throw std::invalid_argument(fmt::format(
          "{} = {}: entry {} '{}' is not a finite number; expected comma-separated numbers", option,
          text, out.size() + 1, item));
    }
    out.push_back(v);
    if (comma == std::string_view::npos) return out;
    start = comma + 1;
  }
}

toml::array vector_json(const Eigen::Ref<const Eigen::VectorXd>& v) {
  toml::array a;
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}

toml::array matrix_json(const Eigen::MatrixXd& m) {
  toml::array rows;
  for (Eigen::Index i = 0; i < m.rows(); ++i) rows.push_back(vector_json(m.row(i).transpose()));
  return rows;
}

}  // namespace

int run_model(const ModelArgs& args) {
  const Scenario scenario = load_scenario(args.scenario);
  const CraneModel model(scenario.plant);
  const int n = model.dof();

  const std::vector<double> x = parse_number_list(args.state, "--state");
  if (static_cast<int>(x.size()) != 2 * n) {
    throw std::invalid_argument(fmt::format(
        "--state has {} numbers; required: {} = 2 (3 + plant.modes) with plant.modes = {} "
        "(x_a, phi, theta, q_e1..q_eN, then their time derivatives)",
        x.size(), 2 * n, model.modes()));
  }
  Eigen::Vector2d u = Eigen::Vector2d::Zero();
  if (!args.input.empty()) {
    const std::vector<double> in = parse_number_list(args.input, "--input");
    if (in.size() != 2) {
      throw std::invalid_argument(
          fmt::format("--input has {} numbers; required: 2 (f [N], tau [N m])", in.size()));
    }
    u << in[0], in[1];
  }
  const Eigen::Map<const Eigen::VectorXd> state(x.data(), 2 * n);
  const Eigen::VectorXd q = state.head(n), qdot = state.tail(n);

  // The model's range of validity (the same as the simulator's stopping conditions).
  const CraneParams& p = model.params();
  const double phi = q(coord::kPhi), theta = q(coord::kTheta);
  if (!(phi >= 0.0) || !(model.hoist_length(q) > 0.0)) {
    throw std::invalid_argument(fmt::format(
        "--state: phi = {} rad is out of range; allowed: [0, L/r) = [0, {}) so that the hoist "
        "length l = L - r phi (here {} m) is positive",
        phi, p.nominal_length / p.winch_radius, model.hoist_length(q)));
  }
  if (!(std::abs(theta) < std::numbers::pi / 2)) {
    throw std::invalid_argument(
        fmt::format("--state: theta = {} rad is out of range; allowed: |theta| < pi/2", theta));
  }

  CraneModel::Workspace ws = model.make_workspace();
  Eigen::MatrixXd m(n, n), k(n, n);
  Eigen::VectorXd f_non(n), qddot(n);
  model.mass_matrix(q, m, ws);
  model.stiffness_matrix(q, k);
  model.nonlinear_forces(q, qdot, f_non, ws);
  model.forward_dynamics(q, qdot, u, qddot, ws);
  const double kinetic = model.kinetic_energy(q, qdot, ws);
  const double elastic = model.elastic_energy(q), gravity = model.gravity_energy(q);
  const CableTension tension = model.tension(q, qdot, qddot);

  toml::table out;
  out.insert("scenario", scenario.source);
  out.insert("dof", static_cast<int64_t>(n));
  out.insert("q", vector_json(q));
  out.insert("qdot", vector_json(qdot));
  out.insert("input", vector_json(u));
  out.insert("M", matrix_json(m));
  out.insert("K", matrix_json(k));
  out.insert("D", matrix_json(model.damping_matrix()));
  out.insert("f_non", vector_json(f_non));
  out.insert("qddot", vector_json(qddot));
  toml::table energy;
  energy.insert("kinetic", kinetic);
  energy.insert("potential", elastic + gravity);
  energy.insert("elastic", elastic);
  energy.insert("gravity", gravity);
  energy.insert("total", kinetic + elastic + gravity);
  out.insert("energy", std::move(energy));
  out.insert("input_power", model.input_power(qdot, u));
  out.insert("dissipation_power", model.dissipation_power(qdot));
  out.insert("payload_position", vector_json(model.payload_position(q)));
  out.insert("payload_velocity", vector_json(model.payload_velocity(q, qdot)));
  toml::table t;
  t.insert("winch", tension.winch);
  t.insert("payload", tension.payload);
  out.insert("tension", std::move(t));
  out.insert("hoist_length", model.hoist_length(q));

  std::cout << toml::json_formatter{out} << '\n';
  std::cout.flush();
  if (!std::cout) throw std::runtime_error("cannot write to standard output");
  return kExitFinished;
}

}  // namespace cranelab::app

// A scenario, run: the plant, its initial state and (closed loop) the controller built from the
// [controller] section by the laws' factories.
#include <memory>

#include <fmt/format.h>

#include "cranelab/controllers/mu_tip.h"
#include "cranelab/controllers/sliding_mode.h"
#include "cranelab/scenario.h"

namespace cranelab {

std::unique_ptr<Controller> make_controller(const Scenario& scenario) {
  const ControllerSpec& c = scenario.controller;
  if (c.law.empty()) return nullptr;
  QuinticTrajectory trajectory(scenario.trajectory);
  try {
    if (c.law == "mu_tip")
      return make_mu_tip_controller(c.mu_tip, c.design, std::move(trajectory), scenario.stretch);
    if (c.law.starts_with("pd"))
      return make_pd_controller(c.pd, c.design, std::move(trajectory), scenario.stretch);
    return make_sliding_mode_controller(c.sliding, c.design, std::move(trajectory), scenario.stretch);
  } catch (const std::invalid_argument& e) {
    throw ScenarioError(fmt::format("{}: [controller] law = \"{}\": {}", scenario.source, c.law, e.what()));
  }
}

SimulationResult simulate_scenario(const Scenario& scenario, Recording recording) {
  if (!scenario.duration_given) {
    throw ScenarioError(fmt::format(
        "{}: simulation.duration is required to simulate (a number of seconds > 0 in "
        "[simulation]; `cranelab model` and `cranelab analyze` read the scenario without it)",
        scenario.source));
  }
  const CraneModel model(scenario.plant);
  Eigen::VectorXd q0, qdot0;
  initial_state(scenario, model, q0, qdot0);
  if (!scenario.closed_loop())
    return Simulator(model, scenario.input, scenario.simulation).run(q0, qdot0, recording);
  const std::unique_ptr<Controller> controller = make_controller(scenario);
  try {
    const Simulator sim(model, *controller, scenario.loop, scenario.simulation);
    return sim.run(q0, qdot0, recording);
  } catch (const std::invalid_argument& e) {
    throw ScenarioError(fmt::format("{}: {}", scenario.source, e.what()));
  }
}

}  // namespace cranelab

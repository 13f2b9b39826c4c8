// Scenario files (TOML): [plant], [initial], [input], [simulation], [output], and for closed-loop
// runs [trajectory], [controller] (with [controller.design]), [sensing], [actuator].
// See docs/scenarios.md for every key, its unit, default and allowed range.
//
// Bad input throws ScenarioError whose message names the file, the line, the key, the value and
// what is allowed. Unknown keys are errors.
#pragma once

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cranelab/crane_model.h"
#include "cranelab/crane_params.h"
#include "cranelab/controller.h"
#include "cranelab/controllers/mu_tip.h"
#include "cranelab/controllers/sliding_mode.h"
#include "cranelab/simulator.h"
#include "cranelab/trajectory.h"

namespace cranelab {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct InitialCondition {
  // kTrajectoryStart: the plant's hanging equilibrium with the payload at rho_d(0) of [trajectory]
  // (x_a = rho_x, phi from the plant's static stretch), plus offsets.
  enum class Kind { kState, kHangingEquilibrium, kTrajectoryStart };
  Kind kind = Kind::kHangingEquilibrium;
  Eigen::VectorXd q, qdot;   // kState: the state; otherwise q_offset and qdot
  double phi = 0.0;          // kHangingEquilibrium: winch angle of the equilibrium [rad]
};

// The feedback law of a closed-loop scenario ([controller]); law empty means open loop.
struct ControllerSpec {
  // "mu_tip" (3.18); "pd1", "pd2", "pd3" (Fig. 3.6); "asmc_qa" (4.21); "asmc_rho_a" (4.43);
  // "asmc_boundary" (4.46); "asmc_5_1" (5.1); "asmc_5_2" (5.2).
  std::string law;
  MuTipConfig mu_tip;
  PdConfig pd;
  SlidingModeConfig sliding;
  CraneParams design;        // the crane the law is designed on: the plant with [controller.design]
};

struct OutputOptions {
  std::string directory;     // default: out/<scenario file stem>
};

struct Scenario {
  std::string name;          // file stem
  std::string source;        // file path or "<string>"
  std::string description;   // optional free text
  CraneParams plant;
  InitialCondition initial;
  OpenLoopInput input;
  SimulationOptions simulation;
  // [simulation] duration was given. simulate_scenario and sweeps require it; `cranelab model`,
  // `cranelab analyze` and the model functions read a scenario without it.
  bool duration_given = false;
  OutputOptions output;
  std::vector<TrajectorySegment> trajectory;  // [trajectory] table rows (closed loop)
  StretchModel stretch = StretchModel::kNone;  // [trajectory] stretch
  ControllerSpec controller;
  ClosedLoopOptions loop;    // mode, sample period, sensing, actuator limits, reference
  bool closed_loop() const { return !controller.law.empty(); }
};

Scenario load_scenario(const std::filesystem::path& path);
Scenario parse_scenario(std::string_view toml_text, std::string_view source_name);

// (q0, qdot0) for the scenario's initial condition on the given model (hanging equilibrium plus
// offsets, or the state as given). Throws ScenarioError if the result is outside the model's range.
void initial_state(const Scenario& scenario, const CraneModel& model, Eigen::VectorXd& q0,
                   Eigen::VectorXd& qdot0);

// The scenario's controller (nullptr for an open-loop scenario). Throws ScenarioError.
std::unique_ptr<Controller> make_controller(const Scenario& scenario);

// Builds the plant, the initial state and the controller, and runs the scenario. recording: see
// Simulator::run and Recording.
SimulationResult simulate_scenario(const Scenario& scenario,
                                   Recording recording = Recording::kSeries);

}  // namespace cranelab

// Scenario files (TOML): [plant], [initial], [input], [simulation], [output].
// See docs/scenarios.md for every key, its unit, default and allowed range.
//
// Bad input throws ScenarioError whose message names the file, the line, the key, the value and
// what is allowed. Unknown keys are errors.
#pragma once

#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "cranelab/crane_model.h"
#include "cranelab/crane_params.h"
#include "cranelab/simulator.h"

namespace cranelab {

class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct InitialCondition {
  enum class Kind { kState, kHangingEquilibrium };
  Kind kind = Kind::kHangingEquilibrium;
  Eigen::VectorXd q, qdot;   // kState: the state; kHangingEquilibrium: q_offset and qdot
  double phi = 0.0;          // kHangingEquilibrium: winch angle of the equilibrium [rad]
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
  OutputOptions output;
};

Scenario load_scenario(const std::filesystem::path& path);
Scenario parse_scenario(std::string_view toml_text, std::string_view source_name);

// (q0, qdot0) for the scenario's initial condition on the given model (hanging equilibrium plus
// offsets, or the state as given). Throws ScenarioError if the result is outside the model's range.
void initial_state(const Scenario& scenario, const CraneModel& model, Eigen::VectorXd& q0,
                   Eigen::VectorXd& qdot0);

}  // namespace cranelab

// Wires the crane model, its open-loop input and an integrator; samples the run by dense output
// and ends with a status, never an exception, when the run leaves the model's range of validity.
//
// Integrated state: [q, qdot, W_in, W_diss], with W_in = int (f xdot_a + tau phidot) dt the work of
// the inputs and W_diss = int qdot' D qdot dt the dissipated energy, so that the energy balance
// E(t) - E(0) = W_in - W_diss is checked to integration accuracy.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cranelab/crane_model.h"
#include "cranelab/input_signal.h"
#include "cranelab/integrator.h"

namespace cranelab {

struct SimulationOptions {
  double duration = 10.0;           // [s], > 0
  IntegratorKind integrator = IntegratorKind::kDopri5;
  IntegratorOptions integrator_options;
  double output_interval = 0.01;    // sample period of the written time series [s], > 0
  double min_hoist_length = -1.0;   // [m]; < 0 means 1 % of L
  double slack_tension = 0.0;       // a tension below this [N] is a slack cable
};

enum class SimulationStatus {
  kFinished,
  kCableSlack,
  kHoistLengthOutOfRange,  // l <= min_hoist_length (reeled in) or phi < 0 (drum mass < 0)
  kSwayOutOfRange,         // |theta| >= pi/2
  kNonFiniteState,
  kStepSizeCollapse,
  kTooManySteps,
};
std::string_view to_string(SimulationStatus status);

struct OpenLoopInput {
  Signal f;    // trolley force [N]
  Signal tau;  // winch torque [N m]
};

// The sampled time series: one row per sample, columns as named by column_names()/column_units().
struct TimeSeries {
  std::vector<std::string> names, units;
  std::vector<double> data;  // row-major
  int columns() const { return static_cast<int>(names.size()); }
  int rows() const { return columns() == 0 ? 0 : static_cast<int>(data.size()) / columns(); }
  double at(int row, int col) const { return data[static_cast<size_t>(row) * columns() + col]; }
  int column(std::string_view name) const;  // -1 if absent
};

struct SimulationResult {
  SimulationStatus status = SimulationStatus::kFinished;
  std::string reason;       // human-readable: what happened, when, with the offending value
  double final_time = 0.0;  // [s] last valid time
  Eigen::VectorXd final_state;  // [q, qdot] at final_time
  IntegratorStats stats;
  double wall_time_s = 0.0;
  TimeSeries series;
};

class Simulator {
 public:
  Simulator(const CraneModel& model, OpenLoopInput input, SimulationOptions options);

  // Runs from (q0, qdot0) at t = 0. A kHolding input term is resolved to the holding torque of the
  // hanging equilibrium at phi0 = q0(1).
  SimulationResult run(const Eigen::VectorXd& q0, const Eigen::VectorXd& qdot0) const;

  const SimulationOptions& options() const { return options_; }
  const OpenLoopInput& input() const { return input_; }

 private:
  const CraneModel& model_;
  OpenLoopInput input_;
  SimulationOptions options_;
};

}  // namespace cranelab

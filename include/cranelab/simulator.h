// Wires the crane model, its open-loop input and an integrator; samples the run by dense output
// and ends with a status, never an exception, when the run leaves the model's range of validity.
//
// Integrated state: [q, qdot, W_in, W_diss], with W_in = int (f xdot_a + tau phidot) dt the work of
// the inputs and W_diss = int qdot' D qdot dt the dissipated energy, so that the energy balance
// E(t) - E(0) = W_in - W_diss is checked to integration accuracy.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cranelab/controller.h"
#include "cranelab/crane_model.h"
#include "cranelab/input_signal.h"
#include "cranelab/integrator.h"
#include "cranelab/trajectory.h"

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
// The status whose to_string is `name` (nullopt if none).
std::optional<SimulationStatus> status_from_string(std::string_view name);

struct OpenLoopInput {
  Signal f;    // trolley force [N]
  Signal tau;  // winch torque [N m]
};

// How a controller is connected to the plant (docs/controllers.md, "Running a controller").
enum class ControlMode {
  kContinuous,  // controller state integrated with the plant, input evaluated at every stage
  kSampled,     // measured every sample_period, input held (zero-order hold), z advanced by Euler
};

// Between plant and controller. kIdeal passes the plant state. kRig (sampled mode only) models
// the encoders and filters of a rig on x_a, phi, theta: quantisation to the encoder resolution,
// additive Gaussian noise, a first-order low-pass on the positions and a low-pass derivative
// filter s w / (s + w) for the rates, all discretised at the sample period (Tustin); the axial
// coordinates, which no encoder measures, pass through ideal.
struct SensingOptions {
  enum class Kind { kIdeal, kRig };
  Kind kind = Kind::kIdeal;
  Eigen::Vector3d resolution = Eigen::Vector3d::Zero();   // encoder step of x_a [m], phi, theta [rad]; 0 = none
  Eigen::Vector3d noise_std = Eigen::Vector3d::Zero();    // Gaussian noise on the raw reading
  double position_cutoff_hz = 0.0;   // low-pass on positions; 0 = unfiltered
  double rate_cutoff_hz = 50.0;      // derivative filter bandwidth, > 0 (kRig)
  unsigned seed = 1;                 // noise seed
};

struct ActuatorLimits {
  double max_force = std::numeric_limits<double>::infinity();   // |f| <= [N]
  double max_torque = std::numeric_limits<double>::infinity();  // |tau| <= [N m]
};

struct ClosedLoopOptions {
  ControlMode mode = ControlMode::kContinuous;
  double sample_period = 1e-3;  // [s], > 0 (kSampled)
  SensingOptions sensing;
  ActuatorLimits limits;
  // The payload trajectory the controller tracks, for the desired-trajectory columns and the
  // tracking metrics (the controller holds its own copy).
  std::optional<QuinticTrajectory> reference;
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
  // Closed loop: tracking, sway, effort and passivity metrics (docs/controllers.md), in order.
  std::vector<std::pair<std::string, double>> metrics;
};

// What a run keeps of its samples. kSeries: every row, in SimulationResult::series. kMetricsOnly
// (sweeps): no row; series has its header only, and each sample is folded into the metrics as it
// is taken. The law's storage and diagnostics, which no metric reads between the first and the
// last sample, are then evaluated at those two only. Everything else in the result (status,
// reason, final state, statistics, metrics) is the same to the bit.
enum class Recording { kSeries, kMetricsOnly };

class Simulator {
 public:
  Simulator(const CraneModel& model, OpenLoopInput input, SimulationOptions options);
  // Closed loop: the controller (kept by reference, must outlive the simulator) drives the plant.
  // The time series gains the desired trajectory, the controller's states and diagnostics, and the
  // passivity bookkeeping (supply integral, storage); see docs/controllers.md.
  Simulator(const CraneModel& model, const Controller& controller, ClosedLoopOptions loop,
            SimulationOptions options);

  // Runs from (q0, qdot0) at t = 0. A kHolding input term is resolved to the holding torque of the
  // hanging equilibrium at phi0 = q0(1). See Recording for what the result keeps of the samples.
  SimulationResult run(const Eigen::VectorXd& q0, const Eigen::VectorXd& qdot0,
                       Recording recording = Recording::kSeries) const;

  // The names of SimulationResult::metrics a run reports (closed loop; empty for open loop).
  std::vector<std::string> metric_names() const;

  const SimulationOptions& options() const { return options_; }
  const OpenLoopInput& input() const { return input_; }

 private:
  const CraneModel& model_;
  OpenLoopInput input_;
  const Controller* controller_ = nullptr;
  ClosedLoopOptions loop_;
  SimulationOptions options_;
};

}  // namespace cranelab

// The closed-loop system the simulator integrates: the inputs seen inside an integration segment,
// where they come from (open loop, a continuous controller, a held sample), and the plant with its
// energy and closed-loop integrals as an OdeSystem (closed_loop_system.cpp). Private to the library;
// the tests include it to check the system's Jacobian columns against difference quotients.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

#include "cranelab/controller.h"
#include "cranelab/crane_model.h"
#include "cranelab/ode_system.h"
#include "cranelab/simulator.h"

namespace cranelab::detail {

using Eigen::VectorXd;

// Inputs seen from inside one integration segment (t_start, t_end]: at the segment's end they take
// their left limit, so the stages of the step that lands on a breakpoint never see the value that
// only starts there.
class SegmentClock {
 public:
  void set_end(double t_end) {
    end_ = t_end;
    left_of_end_ = std::nextafter(t_end, -std::numeric_limits<double>::infinity());
  }
  double input_time(double t) const { return t < end_ ? t : left_of_end_; }

 private:
  double end_ = std::numeric_limits<double>::infinity();
  double left_of_end_ = std::numeric_limits<double>::infinity();
};

// Where the plant's input comes from: open-loop signals, a controller evaluated at the state
// (continuous mode), or the value held since the last sample (sampled mode).
class InputSource {
 public:
  enum class Kind { kOpenLoop, kContinuous, kHeld };

  InputSource(const OpenLoopInput* open, const Controller* controller, ControlMode mode,
              const ActuatorLimits& limits, int dof)
      : kind_(controller == nullptr              ? Kind::kOpenLoop
              : mode == ControlMode::kContinuous ? Kind::kContinuous
                                                 : Kind::kHeld),
        open_(open),
        controller_(controller),
        limits_(limits),
        dof_(dof),
        nz_(controller == nullptr ? 0 : controller->state_size()) {}

  Kind kind() const { return kind_; }
  int controller_states() const { return nz_; }
  // Offset of z in the integrated state (continuous mode): after [q, qdot, W_in, W_diss].
  int z_offset() const { return 2 * dof_ + 2; }

  Eigen::Vector2d limit(const Eigen::Vector2d& u) const {
    return {std::clamp(u(0), -limits_.max_force, limits_.max_force),
            std::clamp(u(1), -limits_.max_torque, limits_.max_torque)};
  }

  // The applied input at input time ti for integrated state x. In continuous mode the controller
  // also writes zdot and its output (passivity fields, diagnostics) into `out`.
  Eigen::Vector2d evaluate(double ti, const Eigen::Ref<const VectorXd>& x,
                           Eigen::Ref<VectorXd> zdot, ControlOutput& out) const {
    switch (kind_) {
      case Kind::kOpenLoop:
        return {open_->f.evaluate(ti), open_->tau.evaluate(ti)};
      case Kind::kHeld:
        return held_;
      case Kind::kContinuous:
        controller_->evaluate(ti, x.head(dof_), x.segment(dof_, dof_), x.segment(z_offset(), nz_),
                              zdot, out);
        return limit(out.u);
    }
    return Eigen::Vector2d::Zero();
  }

  // du/dz of the applied input at (ti, x) in continuous mode, where the law offers it
  // (Controller::input_state_slope); a channel the actuator limit clamps at u has slope 0.
  bool input_state_slope(double ti, const Eigen::Ref<const VectorXd>& x,
                         const Eigen::Vector2d& u_law, Eigen::Ref<Eigen::MatrixXd> du_dz) const {
    if (kind_ != Kind::kContinuous || nz_ == 0) return false;
    if (!controller_->input_state_slope(ti, x.head(dof_), x.segment(dof_, dof_),
                                        x.segment(z_offset(), nz_), du_dz)) {
      return false;
    }
    if (std::abs(u_law(0)) > limits_.max_force) du_dz.row(0).setZero();
    if (std::abs(u_law(1)) > limits_.max_torque) du_dz.row(1).setZero();
    return true;
  }

  void hold(const Eigen::Vector2d& u) { held_ = u; }

 private:
  Kind kind_;
  const OpenLoopInput* open_;
  const Controller* controller_;
  ActuatorLimits limits_;
  int dof_;
  int nz_;
  Eigen::Vector2d held_ = Eigen::Vector2d::Zero();
};

// The plant and its inputs, with the energy quadratures appended; in continuous closed loop also
// the controller state z and the quadratures of the supply rate y'w and of f^2 and tau^2:
//   [q, qdot, W_in, W_diss, z, int y'w, int f^2, int tau^2].
class CraneOde final : public OdeSystem {
 public:
  CraneOde(const CraneModel& model, const InputSource& source, const SegmentClock& clock)
      : model_(model),
        source_(source),
        clock_(clock),
        ws_(model.make_workspace()),
        zdot_scratch_(source.controller_states()),
        du_dz_(2, source.controller_states()),
        g_(model.dof(), 2),
        qddot_scratch_(model.dof()) {
    out_.rates_only = true;  // the rates and the supply y' w; rows come from the Probe
  }

  // The columns of the controller state z, where the law's u is affine in z
  // (Controller::input_state_slope).
  ColumnRange exact_jacobian_columns() const override;

  // df/dz: z enters only through u (affine, zdot and the passive pair do not read it), so
  // d(qddot)/dz = G du/dz with G = d(qddot)/du = M^-1 B, and of the integrals
  // d(W_in)/dz = [xdot_a, phidot] du/dz, d(f^2)/dz = 2 f df/dz, d(tau^2)/dz = 2 tau dtau/dz; every
  // other row is 0. G from two more evaluations of the dynamics, which are affine in u.
  bool jacobian_columns(double t, const Eigen::Ref<const VectorXd>& x,
                        const Eigen::Ref<const VectorXd>& f,
                        Eigen::Ref<Eigen::MatrixXd> columns) override;

  // xdot.head(d) = qdot, exactly (derivatives() below).
  int second_order_count() const override { return model_.dof(); }

  int dimension() const override;

  // W_in, W_diss and the closed-loop integrals: no derivative reads them.
  bool is_quadrature(int i) const override;

  // Defined in closed_loop_system.cpp, its own translation unit: the integrators' hot path, whose
  // inlining then does not change with the simulator's code around it.
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override;

 private:
  const CraneModel& model_;
  const InputSource& source_;
  const SegmentClock& clock_;
  CraneModel::Workspace ws_;
  VectorXd zdot_scratch_;
  ControlOutput out_;
  Eigen::MatrixXd du_dz_;  // 2 x nz
  Eigen::MatrixXd g_;      // d(qddot)/du, dof x 2
  VectorXd qddot_scratch_;
};

}  // namespace cranelab::detail

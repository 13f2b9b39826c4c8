// Classic fixed-step fourth-order Runge–Kutta (Hairer, Nørsett & Wanner I, Table 1.2, "RK4").
//
// Steps of options.fixed_step on a grid anchored at the last initialize()/reinitialize() or
// landing point; the step that reaches t_stop is shortened (or stretched by at most a roundoff
// slack) to land on it exactly. Dense output is the cubic Hermite interpolant of x and f at both
// ends of the last step. f at the end is the next step's first stage, so dense output costs no
// extra RHS evaluation: 4 per step.
//
// The Hermite interpolant is a continuous extension of order 3: its local error is O(h^4)
// (h^4 / 384 * max|x''''| for exact end data), so interior values carry an error of the same
// O(h^4) size as the step values, but it is not of the method's order 4 in the local sense.
//
// On a non-kOk status time() and state() stay at the last point where both the state and its
// derivative were finite.
#pragma once

#include "cranelab/integrator.h"

namespace cranelab {

class Rk4Integrator final : public Integrator {
 public:
  explicit Rk4Integrator(const IntegratorOptions& options);

  std::string_view name() const override { return "rk4"; }
  int order() const override { return 4; }
  bool controls_error() const override { return false; }

  void initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) override;
  void reinitialize(double t, const Eigen::VectorXd& x) override;
  StepStatus step(double t_stop) override;

  double time() const override { return t_; }
  double previous_time() const override { return t_previous_; }
  const Eigen::VectorXd& state() const override { return x_; }
  void interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const override;
  const Eigen::VectorXd* derivative_at_end() const override { return &f_; }

  IntegratorStats stats() const override { return stats_; }

 private:
  // Sets (t, x), evaluates f there and forgets the last step.
  void restart(double t, const Eigen::VectorXd& x);

  IntegratorOptions options_;
  OdeSystem* system_ = nullptr;

  double t_ = 0.0;
  double t_previous_ = 0.0;
  bool has_step_ = false;      // dense output exists only after a step since the last restart
  bool start_finite_ = false;  // x and f at the last restart are finite
  double grid_origin_ = 0.0;
  long grid_index_ = 0;  // grid points are grid_origin_ + i * fixed_step: no drift over long runs
  long steps_since_initialize_ = 0;

  Eigen::VectorXd x_, f_;                    // state and f(t_, x_) = next step's first stage
  Eigen::VectorXd x_previous_, f_previous_;  // the same at t_previous_, for dense output
  Eigen::VectorXd k2_, k3_, k4_, stage_, x_new_, f_new_;

  IntegratorStats stats_;
};

}  // namespace cranelab

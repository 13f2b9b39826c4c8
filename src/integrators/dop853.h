// DOP853: Dormand & Prince's explicit Runge-Kutta method of order 8 (Hairer, Norsett & Wanner I,
// §II.5 and §II.6; dop853.f, 2004), 12 stages with FSAL, for smooth non-stiff problems at tight
// tolerances, where its order 8 takes several times fewer steps than DOPRI5.
//
// Error estimate (Hairer's): with err5 = h sum_j er_j k_j (a 5th-order estimate) and
// err3 = h sum_j (b_j - bhh_j) k_j (a 3rd-order one), both scaled componentwise by
// sc_i = atol + rtol * max(|x_i|, |x_new_i|), the error norm is
//   |err5|^2 / sqrt(n (|err5|^2 + 0.01 |err3|^2)),
// with n and the sums over the components that are not quadratures (all of them with
// IntegratorOptions::quadrature_error_control), which behaves like the 5th-order estimate where
// the 3rd-order one is of the same size, and
// never lets a step pass on a vanishing 5th-order estimate alone. Step-size control is dop853.f's:
// h_new = h / fac, fac = err^(1/8) / 0.9 clamped to [1/6, 3] (h_new in [h / 3, 6 h]), no growth
// right after a rejection; the initial step as in Hairer's hinit (with RMS norms).
//
// Dense output: Hairer's continuous extension of order 7 (contd8). It needs three more stages,
// evaluated only for steps at which interpolate() is called (a run sampling every 10 ms with 1 ms
// steps pays them on one step in ten). Cost per accepted step: 11 stage evaluations and the end
// slope (the next step's first stage), plus 3 when the step is interpolated; a rejected step costs
// 11.
//
// Failures as in dopri5: a step whose stages or result are NaN/Inf is retried with a quarter of
// the step; when a retry would go below min_step * (|t| + 1), step() returns kNonFinite, or
// kStepSizeCollapse if the last rejection was the error test. On a non-kOk status time(),
// state() and the dense output stay those of the last accepted step.
#pragma once

#include <Eigen/Core>
#include <array>

#include "cranelab/integrator.h"
#include "integrator_checks.h"
#include "dop853_tableau.h"

namespace cranelab {

class Dop853Integrator final : public Integrator {
 public:
  explicit Dop853Integrator(const IntegratorOptions& options);

  std::string_view name() const override { return "dop853"; }
  int order() const override { return 8; }
  bool controls_error() const override { return true; }

  void initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) override;
  void reinitialize(double t, const Eigen::VectorXd& x) override;
  StepStatus step(double t_stop) override;

  double time() const override { return t_; }
  double previous_time() const override { return t_previous_; }
  const Eigen::VectorXd& state() const override { return x_; }
  // Evaluates the dense output's three extra stages on the first call for a step (counted in
  // stats().rhs_evaluations); the system must still be alive.
  void interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const override;
  const Eigen::VectorXd* derivative_at_end() const override { return &accepted_[kEndStage]; }

  IntegratorStats stats() const override { return stats_; }

 private:
  static constexpr int kEndStage = dop853_tableau::kStages;  // f(t_new, x_new), FSAL
  using Stages = std::array<Eigen::VectorXd, dop853_tableau::kStages + 1>;

  void restart(double t, const Eigen::VectorXd& x);
  // One step of size h from (t_, x_) with the stages in trial_ (trial_[0] = f(t_, x_)) into
  // x_new_; returns the scaled error norm (NaN or Inf if any value was non-finite).
  double attempt(double h);
  void build_dense_output() const;

  IntegratorOptions options_;
  OdeSystem* system_ = nullptr;

  double t_ = 0.0;
  double t_previous_ = 0.0;
  double h_ = 0.0;         // proposal for the next step; 0 = not chosen yet
  bool rejected_ = false;  // the last attempt was rejected: the next accepted step may not grow
  bool has_step_ = false;
  bool start_finite_ = false;
  long steps_since_initialize_ = 0;

  Eigen::VectorXd x_, x_new_, x_old_, stage_, error3_;  // x_old_: the last accepted step's start
  Stages trial_;                                        // stages of the step being attempted
  Stages accepted_;  // stages of the last accepted step; [kEndStage] = f(t_, x_)

  // Dense output of the last accepted step, built on demand.
  mutable bool dense_ready_ = false;
  mutable std::array<Eigen::VectorXd, 3> extra_;  // stages 13..15
  mutable Eigen::VectorXd dense_stage_;
  mutable std::array<Eigen::VectorXd, 7> dense_;  // Hairer's rcont1..8 less x_old_
  // The components the error test reads (all but the quadratures unless they are controlled).
  integrator_checks::ErrorMask mask_;
  mutable IntegratorStats stats_;
};

}  // namespace cranelab

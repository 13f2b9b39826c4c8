// RODAS4: the stiffly accurate, L-stable Rosenbrock method of order 4 with an embedded method of
// order 3 (Hairer & Wanner II, §IV.7, Table 7.2 "RODAS"; rodas.f, 1996), 6 stages.
//
// A Rosenbrock step solves linear systems with the Jacobian instead of iterating Newton: with
// G = I / (h gamma) - J, J = df/dx and f_t = df/dt at the step's start (t0, x0),
//
//   X_i = x0 + sum_{j<i} a_ij K_j,
//   G K_i = f(t0 + alpha_i h, X_i) + sum_{j<i} (c_ij / h) K_j + gamma_i h f_t,
//   x1 = x0 + sum_j m_j K_j,      error estimate = K_6,
//
// the coefficients in the transformed form of rodas.f (so no product J K is needed). One LU of G
// per attempted step; J and f_t by forward differences (Hairer's increments sqrt(eps max(1e-5,
// |x_j|))), once per accepted point (a rejected step retries with the same J). Columns of states
// that OdeSystem::is_quadrature() declares (integrals no derivative depends on) are zero in J and
// are not perturbed; their rows are then solved by substitution, so the LU is only over the states
// that feed back. Columns the system gives exactly (OdeSystem::exact_jacobian_columns: the
// closed loop's adaptive parameters) are taken from it instead of differenced. Cost per accepted
// step: 5 stage evaluations, one at the new point (the next step's first stage and the dense
// output's end slope), n_feedback + 1 for J and f_t, less the exact columns.
//
// The error is measured as in dopri5, sqrt(mean((err_i / sc_i)^2)) with sc_i = atol + rtol *
// max(|x0_i|, |x1_i|), over the components that are not quadratures (all of them with
// IntegratorOptions::quadrature_error_control). Step-size control is Hairer's for rodas: h_new = h / factor with
// factor = err^(1/4) / 0.9 clamped to [1/6, 5] (h_new in [0.2 h, 6 h]), Gustafsson's predictive
// controller from the second accepted step, and no growth right after a rejection. Dense output
// is the cubic Hermite interpolant of x and f at the ends of the step (a continuous extension of
// order 3, like rodas' own).
//
// Failures: a step whose stages or result are non-finite is retried with a quarter of the step;
// when a retry would go below min_step * (|t| + 1) step() returns kNonFinite, or
// kStepSizeCollapse if the last rejection was the error test; a singular G is treated like a
// non-finite step. On a non-kOk status time() and state() stay at the last accepted step.
#pragma once

#include <Eigen/Core>

#include "cranelab/integrator.h"
#include "integrator_checks.h"
#include "dense_lu.h"
#include "difference_jacobian.h"
#include "rodas4_tableau.h"

namespace cranelab {

class Rodas4Integrator final : public Integrator {
 public:
  explicit Rodas4Integrator(const IntegratorOptions& options);

  std::string_view name() const override { return "rodas4"; }
  int order() const override { return 4; }
  bool controls_error() const override { return true; }

  void initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) override;
  void reinitialize(double t, const Eigen::VectorXd& x) override;
  StepStatus step(double t_stop) override;

  double time() const override { return t_; }
  double previous_time() const override { return t_previous_; }
  const Eigen::VectorXd& state() const override { return x_; }
  void interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const override;
  const Eigen::VectorXd* derivative_at_end() const override { return &f0_; }

  IntegratorStats stats() const override { return stats_; }

 private:
  static constexpr int kStages = rodas4_tableau::kStages;

  void restart(double t, const Eigen::VectorXd& x);
  // J (feedback columns) and f_t at (t_, x_), f(t_, x_) being f0_.
  void build_jacobian();
  // One step of size h into x_new_; returns the scaled error norm, NaN if a value was non-finite
  // or G singular.
  double attempt(double h, double t_new);
  // K = G^-1 r, with G factorised for the current h (feedback block by LU, quadratures by
  // substitution). r is overwritten.
  void solve(Eigen::VectorXd& r, Eigen::VectorXd& k);
  // Stage I's state X_I into stage_ and right-hand side into rhs_ (f being f(X_I)), each in one
  // pass over the state with the same sums in the same order as one vector operation per term.
  template <int I>
  void stage_state();
  template <int I>
  void stage_rhs(const Eigen::VectorXd& f, double h);

  IntegratorOptions options_;
  OdeSystem* system_ = nullptr;

  double t_ = 0.0;
  double t_previous_ = 0.0;
  double h_ = 0.0;             // proposal for the next step; 0 = not chosen yet
  double h_accepted_ = 0.0;    // last accepted step, for Gustafsson's controller (0 = none yet)
  double error_accepted_ = 0.0;
  bool rejected_ = false;
  bool has_step_ = false;
  bool start_finite_ = false;
  bool jacobian_current_ = false;  // J and f_t belong to (t_, x_)
  long steps_since_initialize_ = 0;

  DifferenceJacobian jacobian_;  // J at the feedback columns (difference_jacobian.h)
  double gamma_h_inverse_ = 0.0; // 1 / (h gamma) of the factorised G

  Eigen::VectorXd x_, f0_, x_new_, f1_, stage_, rhs_, ft_, scratch_;
  Eigen::VectorXd k_[kStages];
  Eigen::MatrixXd g_block_;      // G restricted to the feedback states
  DenseLu lu_;
  Eigen::VectorXd block_k_;
  // Dense output: the step's end values and slopes.
  Eigen::VectorXd dense_x0_, dense_f0_, dense_x1_, dense_f1_;

  // The components the error test reads (all but the quadratures unless they are controlled).
  integrator_checks::ErrorMask mask_;
  IntegratorStats stats_;
};

}  // namespace cranelab

// Dormand–Prince 5(4) with FSAL, after Hairer's DOPRI5 (Hairer, Nørsett & Wanner I, §II.4-5;
// dopri5.f, 1996).
//
// The 5th-order solution is propagated (local extrapolation) and the embedded 4th-order one only
// estimates the error, measured as sqrt(mean((err_i / sc_i)^2)) with
// sc_i = atol + rtol * max(|x_i|, |x_new_i|), the mean over the components that are not
// quadratures (all with IntegratorOptions::quadrature_error_control). Step-size control is Hairer's PI controller
// (safety 0.9, factor in [0.2, 10], beta 0.04), no growth right after a rejection, initial step
// as in Hairer's hinit (with RMS norms) when initial_step is 0. Dense output is Hairer's
// 4th-order continuous extension ("contd5"), built from the stages already computed.
//
// Failures: a step whose stages or result are NaN/Inf is rejected and retried with a quarter of
// the step. When a rejection asks for a step below min_step * (|t| + 1), step() returns
// kNonFinite if that rejection was due to non-finite values, kStepSizeCollapse if it was the
// error test.
// On a non-kOk status time() and state() stay at the last accepted step.
#pragma once

#include "cranelab/integrator.h"
#include "integrator_checks.h"

namespace cranelab {

class Dopri5Integrator final : public Integrator {
 public:
  explicit Dopri5Integrator(const IntegratorOptions& options);

  std::string_view name() const override { return "dopri5"; }
  int order() const override { return 5; }
  bool controls_error() const override { return true; }

  void initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) override;
  void reinitialize(double t, const Eigen::VectorXd& x) override;
  StepStatus step(double t_stop) override;

  double time() const override { return t_; }
  double previous_time() const override { return t_previous_; }
  const Eigen::VectorXd& state() const override { return x_; }
  void interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const override;
  const Eigen::VectorXd* derivative_at_end() const override { return &k1_; }

  IntegratorStats stats() const override { return stats_; }

 private:
  void restart(double t, const Eigen::VectorXd& x);
  // One Dormand–Prince step of size h into x_new_ and k7_; returns the scaled error norm
  // (NaN or Inf if any value was non-finite).
  double attempt(double h, double t_new);
  void build_dense_output(double h);

  IntegratorOptions options_;
  OdeSystem* system_ = nullptr;

  double t_ = 0.0;
  double t_previous_ = 0.0;
  double h_ = 0.0;  // proposal for the next step; 0 = not chosen yet
  double error_old_ =
      1e-4;                // previous accepted error norm, for the PI controller (Hairer's facold)
  bool rejected_ = false;  // the last attempt was rejected: the next accepted step may not grow
  bool has_step_ = false;
  bool start_finite_ = false;
  long steps_since_initialize_ = 0;

  Eigen::VectorXd x_, k1_;  // state and f(t_, x_) (FSAL: the previous step's 7th stage)
  Eigen::VectorXd k2_, k3_, k4_, k5_, k6_, k7_, stage_, x_new_;
  Eigen::VectorXd dense0_, dense1_, dense2_, dense3_, dense4_;  // Hairer's rcont1..5

  // The components the error test reads (all but the quadratures unless they are controlled).
  integrator_checks::ErrorMask mask_;
  IntegratorStats stats_;
};

}  // namespace cranelab

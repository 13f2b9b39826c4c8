// RADAU5: the 3-stage Radau IIA collocation method of order 5, L-stable and stiffly accurate
// (Hairer & Wanner II, §IV.8; radau5.f, 1996), for the stiff crane: it steps over the cable's
// 2810 rad/s axial mode and the K_d = 1e5 closed loop, and with order 5 takes fewer steps than
// rodas4 at tight tolerances.
//
// A step solves the collocation system for the stage increments Z_i = X_i - x0 (i = 1..3, at
// t0 + c_i h) by a simplified Newton iteration with one Jacobian J = df/dx. Transformed by T^-1
// (radau5_tableau.h), its 3n x 3n matrix splits into a real n x n system E1 = gamma / h I - J and a
// complex one E2 = (alpha + i beta) / h I - J, each factored once per step size. Where the system
// declares kinematic rows qdot = v (OdeSystem::second_order_count: the crane's q), E1 and E2 are
// reduced by them to systems over (v, z) of size n - d, as radau5.f does for second-order
// problems (its M1 > 0; radau5.cpp), halving the plant's part. Per
// iteration: three evaluations of f and one solve of each. The iteration starts from the previous
// step's collocation polynomial, extrapolated, and stops (radau5.f) when theta / (1 - theta) |dW|
// <= kappa with the observed contraction theta and kappa = max(10 eps / rtol', min(0.03,
// rtol'^(1/2))); a predicted failure shrinks the step, theta >= 0.99 or 7 iterations halve it.
// With IntegratorOptions::radau5_patient_newton the first three iterations are not judged,
// theta is the larger of the last two ratios instead of their geometric mean, and the limit is 10
// iterations: where the closed loop's fast poles (K_d = 1e5) make the first corrections of a long
// step no smaller than the last, radau5.f's test rejects steps its error test would accept (the
// rigid sliding-mode sweep run: 237 of 606 attempts rejected at rtol 1e-6, 5 of 205 patient).
// The longer steps it takes are less accurate at the same rtol, and inside a boundary layer of
// gain 1e7 (asmc_boundary_flexible) its error barely falls with rtol (docs/scenarios.md).
//
// The error estimate is radau5.f's: (gamma / h I - J)^-1 (f(x0) + (d1 Z1 + d2 Z2 + d3 Z3) / h), of
// order 3, filtered once more through E1 when it fails on a first or rejected step (so that it
// stays bounded on very stiff components). Its RMS norm uses the scale sc_i = atol' + rtol' |x0_i|
// with radau5.f's transformed tolerances rtol' = 0.1 rtol^(2/3), atol' = rtol' atol / rtol, so that
// the global error comes out near the rtol a user asks for. As in rodas4 the declared quadratures
// (OdeSystem::is_quadrature) are left out of the norms unless
// IntegratorOptions::quadrature_error_control, are not perturbed for J, and their rows are solved
// by substitution. Left out of the norms, they are also out of Newton's convergence test, and their
// rows then drop J_qF: since no rate depends on them, their increments are the collocation sums of
// the current stage rates, the exact fixed point, rather than a linearisation through a J that may
// be several steps old which no test would check; in the error estimate, which no norm then reads
// at those rows, they drop it too. Step control (radau5.f): h_new = h / q, q =
// err^(1/4) / min(0.9, 0.9 (1 + 2 n_it) / (newt + 2 n_it)) clamped to [1/8, 5], Gustafsson's
// predictive controller from the second accepted step, no growth right after a rejection, and a
// first step after initialize() that fails cut tenfold (after reinitialize() the step hint is
// kept, as in the other integrators). Unlike radau5.f, the first step is Hairer's hinit for an
// estimate of order 3 (integrator_checks.h), and a step within 1 % of t_stop is stretched onto it
// (integrator_checks::step_target) and does not shrink the next proposal.
//
// Jacobian and factorisations are reused (radau5.f): J is kept for the next step when the last
// Newton iteration contracted with theta <= radau5_jacobian_reuse (0.01 unless set; radau5.f:
// 0.001), and then the step size too (and so E1 and E2) when the new one would be within [1, 1.2]
// times the old. After a rejection J is
// recomputed for the retried step unless it was computed for this step already. J is the
// difference-quotient Jacobian of difference_jacobian.h, with the columns the system gives exactly.
// Unlike radau5.f, which takes J at the step's start (t0, x0), J for a step of size h is taken at
// its middle node t0 + c2 h (c2 = 0.64), on the last step's collocation polynomial extrapolated
// there (the Newton iteration's starting value), with f there, which the iteration's first
// evaluation at that node then reuses; the first step after (re)initialisation, which has no
// polynomial, takes it at (t0, x0). Where J
// changes within a step, one J for all three stages is then at most about half a step off instead
// of a whole one: on the rigid sliding-mode loops, whose fast poles move with the sway, the Newton
// iterations fell by 14 % and the boundary layer's rejections from 43 to 9 (docs/performance.md,
// thirteenth session). The iteration's fixed point, the collocation solution, is the same.
//
// Dense output is the collocation polynomial of the last step through x0 and the three stage
// values, as radau5.f's CONTR5: a continuous extension of the stage order 3 (local error O(h^4)).
//
// Failures: a non-finite stage or result retries with a quarter of the step, a singular E1 or E2
// likewise; below min_step * (|t| + 1) step() returns kNonFinite, or kStepSizeCollapse if the last
// rejection was the error test or the Newton iteration. On a non-kOk status time() and state() stay
// at the last accepted step.
#pragma once

#include <Eigen/Core>

#include "cranelab/integrator.h"
#include "dense_lu.h"
#include "difference_jacobian.h"
#include "integrator_checks.h"

namespace cranelab {

class Radau5Integrator final : public Integrator {
 public:
  explicit Radau5Integrator(const IntegratorOptions& options);

  std::string_view name() const override { return "radau5"; }
  int order() const override { return 5; }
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
  enum class Newton { kConverged, kSlow, kFailed, kNonFinite };

  void restart(double t, const Eigen::VectorXd& x);
  // J for a step of size h from t_: at the middle node t_ + c2 h, on the last step's collocation
  // polynomial (see above), or at (t_, x_) where there is no last step.
  void build_jacobian(double h);
  bool factor(double h);  // E1 and E2 for h; false if one is singular
  // s I - J over the feedback states, its kinematic rows eliminated (radau5.cpp), into e, whose
  // trailing skip x skip block (at most structural_block_) holds zeros off its diagonal already.
  template <typename Matrix, typename Scalar>
  void reduced_matrix(Scalar s, Matrix& e, int skip) const;
  // f(reduced index, state) for the feedback states after the d eliminated kinematic ones (states
  // 0 .. d - 1, initialize()), which are the unknowns of reduced_matrix's systems, by runs.
  template <typename F>
  void each_reduced(F&& f) const;
  void gather_coupling();  // coupling_ and structural_block_ from the last Jacobian
  // The simplified Newton iteration for a step of size h. kSlow sets h_retry, the step it predicts
  // would converge.
  Newton newton(double h, double t_new, double& h_retry);
  // The scaled error norm of the converged step, NaN if not finite.
  double error_estimate(double h);
  // r <- E1^-1 r, and (re + i im) <- E2^-1 (re + i im): the feedback block by LU, the quadrature
  // rows by substitution, with their coupling J_qF or without it (see above).
  void solve_real(Eigen::VectorXd& r, bool couple_quadratures);
  void solve_complex(Eigen::VectorXd& re, Eigen::VectorXd& im, bool couple_quadratures);
  double scaled_rms(const Eigen::VectorXd& v) const;

  IntegratorOptions options_;
  double rtol_ = 0.0;  // radau5.f's transformed tolerances
  double atol_ = 0.0;
  double newton_tolerance_ = 0.0;
  OdeSystem* system_ = nullptr;

  double t_ = 0.0;
  double t_previous_ = 0.0;
  double h_ = 0.0;           // proposal for the next step; 0 = not chosen yet
  double h_last_ = 0.0;      // the last accepted step (dense output, Newton's starting values)
  double h_accepted_ = 0.0;  // Gustafsson's controller (0 = no accepted step yet)
  double error_accepted_ = 0.0;
  double h_factored_ = 0.0;  // the h of E1, E2 (0 = not factored for the current J)
  // gamma / h, alpha / h, beta / h of E1 and E2 (h = h_factored_), which their solves use.
  double fac1_ = 0.0, alpha_h_ = 0.0, beta_h_ = 0.0;
  double faccon_ = 1.0;  // the last contraction factor theta / (1 - theta)
  double theta_ = 0.0;   // the last observed contraction
  int newton_iterations_ = 0;
  int max_newton_ = 7;    // the iteration limit: radau5.f's 7, or 10 when patient
  int first_judged_ = 2;  // the first iteration whose contraction can fail or shrink the step
  bool rejected_ = false;
  bool has_step_ = false;  // a step since the last (re)start: dense output, extrapolation
  bool start_finite_ = false;
  bool jacobian_current_ = false;  // J is to be used for the next step
  bool jacobian_fresh_ = false;    // J was computed for the step from t_
  // The h whose middle node's predicted point estimate_ holds f at (build_jacobian), 0 if none.
  double h_middle_rates_ = 0.0;
  long steps_since_initialize_ = 0;

  DifferenceJacobian jacobian_;
  Eigen::MatrixXd e1_;
  Eigen::MatrixXcd e2_;
  DenseLu lu1_;
  ComplexDenseLu lu2_;
  int second_order_ = 0;        // d kinematic rows eliminated (OdeSystem::second_order_count)
  Eigen::MatrixXd coupling_;    // [M_vq; M_zq]: -J at the v and z rows and the q columns
  int structural_block_ = 0;    // reduced_matrix's trailing block zero off its diagonal, of this J
  int clean_block_ = 0;         // the trailing block e1_ and e2_ hold zeros in off the diagonal
  Eigen::VectorXd block_real_;  // the feedback states' solution, for J_qF's dot products
  Eigen::VectorXd reduced_real_;
  Eigen::VectorXd reduced_split_;  // the complex system's unknowns: [re | im]

  Eigen::VectorXd x_, f0_, stage_, scratch_, estimate_, inverse_scale_;
  Eigen::VectorXd z_[3];     // stage increments X_i - x0
  Eigen::VectorXd w_[3];     // T^-1 Z
  Eigen::VectorXd f_[3];     // stage rates, then the Newton corrections
  Eigen::VectorXd cont_[3];  // the collocation polynomial of the last step (radau5.f's CONT)

  integrator_checks::ErrorMask mask_;
  IntegratorStats stats_;
};

}  // namespace cranelab

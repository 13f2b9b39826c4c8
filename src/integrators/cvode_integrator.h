// SUNDIALS CVODE (6.4): variable-order BDF, Newton iteration, dense direct linear solver with
// CVODE's difference-quotient Jacobian (Hindmarsh et al., ACM TOMS 31 (2005) 363).
//
// Each step() is one internal CVODE step (CV_ONE_STEP) with the stop time set to t_stop, so no
// step crosses t_stop and the last one lands on it exactly; dense output is CVODE's Nordsieck
// interpolant (CVodeGetDky). The step-size floor min_step * (|t| + 1) is passed to CVODE as hmin
// before every step, so a collapsing step ends with CV_ERR_FAILURE / CV_CONV_FAILURE.
//
// Flags map to statuses as: CV_TOO_MUCH_WORK -> kTooManySteps; CV_RHSFUNC_FAIL,
// CV_QRHSFUNC_FAIL and the *_RHSFUNC_ERR, *_QRHSFUNC_ERR flags -> kNonFinite (the RHS wrapper
// reports a non-finite derivative as a recoverable failure, so CVODE first retries with smaller
// steps); every other failure
// (CV_ERR_FAILURE, CV_CONV_FAILURE, CV_TOO_CLOSE, CV_TOO_MUCH_ACC, linear solver failures)
// -> kStepSizeCollapse. last_flag() and last_message() keep CVODE's own account; CVODE's printing
// to stderr is silenced. On a non-kOk status time() and state() stay at the last step.
//
// reinitialize() calls CVodeReInit: BDF restarts at order 1, so CVODE re-estimates the first step
// (a step that suited order 5 is far too large for order 1); statistics stay cumulative.
//
// Quadratures: components the system declares with OdeSystem::is_quadrature (integrals no
// derivative reads: work done, costs) are integrated by CVODES' quadrature module (CVodeQuadInit),
// outside the Newton system, so its matrix, LU and solves are of the feedback components only
// (18 of the 23 states in a rigid sliding-mode loop). With
// IntegratorOptions::quadrature_error_control they are under error control with the same rtol and
// atol (CVodeSetQuadErrCon), as when they were part of the state; without it (the default, and
// CVODES') they are integrated by the same BDF formula and do not choose the step. If every
// component is a quadrature, all are integrated as CVODE's state. Their rates cost one
// more system evaluation per step, at the corrected state, which derivative_at_end() hands on to
// a caller that needs the rates at the step's end. CVODES is CVODE with this module and
// sensitivities: the same BDF code and flags.
//
// Allocation: stages and the RHS wrapper do not allocate, but CVODE's dense difference-quotient
// Jacobian (cvLsDenseDQJac) creates and destroys an N_Vector header on each Jacobian evaluation:
// three small mallocs every time the Jacobian is refreshed (typically every ~20 steps).
#pragma once

#include <cvodes/cvodes.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nvector.h>

#include <exception>
#include <vector>

#include "cranelab/integrator.h"

namespace cranelab {

class CvodeIntegrator final : public Integrator {
 public:
  explicit CvodeIntegrator(const IntegratorOptions& options);
  ~CvodeIntegrator() override;
  CvodeIntegrator(const CvodeIntegrator&) = delete;  // CVODE holds a pointer to this object
  CvodeIntegrator& operator=(const CvodeIntegrator&) = delete;

  std::string_view name() const override { return "cvode"; }
  int order() const override { return options_.cvode_max_order; }
  bool controls_error() const override { return true; }

  void initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) override;
  void reinitialize(double t, const Eigen::VectorXd& x) override;
  StepStatus step(double t_stop) override;

  double time() const override { return t_; }
  double previous_time() const override { return t_previous_; }
  const Eigen::VectorXd& state() const override { return x_; }
  void interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const override;
  // With declared quadratures: the system's rates from the quadratures' evaluation at the end of
  // the step, when step() returned that very state (nullptr after a landing CVODE interpolated).
  const Eigen::VectorXd* derivative_at_end() const override;

  IntegratorStats stats() const override;

  // CVODE's return flag of the last step() and its last error or warning message.
  int last_flag() const { return last_flag_; }
  const char* last_message() const { return last_message_; }

 private:
  static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data);
  static int quadrature_rhs(sunrealtype t, N_Vector y, N_Vector yq_dot, void* user_data);
  // The system's derivatives at the feedback components y (the quadrature entries of the state
  // passed to the system are stale: nothing reads them), the components `which` written to rates.
  // Returns CVODE's convention: 0; 1 (recoverable, nonfinite_in_step_ set) if any rate is
  // non-finite; -1 with the exception kept in rhs_exception_ if the system threw.
  int evaluate(sunrealtype t, N_Vector y, N_Vector rates, const std::vector<int>& which);
  // x's feedback and quadrature components from (or into) CVODE's two vectors.
  void gather(const double* y, const double* yq, Eigen::Ref<Eigen::VectorXd> x) const;
  void split(const Eigen::VectorXd& x);
  static void on_error(int error_code, const char* module, const char* function, char* message,
                       void* user_data);
  void free_solver();
  void check(int flag, const char* call) const;  // setup failures throw std::runtime_error
  // CVodeReInit zeroes the integrator's counters at once, the linear solver's ones only when the
  // next CVode call redoes its initial setup; they are carried over at those two moments.
  IntegratorStats integrator_counters() const;
  IntegratorStats linear_solver_counters() const;

  IntegratorOptions options_;
  OdeSystem* system_ = nullptr;

  SUNContext context_ = nullptr;
  void* cvode_ = nullptr;
  N_Vector output_ = nullptr;  // wraps output_buffer_: CVode writes the feedback components here
  N_Vector dense_ = nullptr;   // wraps dense_buffer_, for CVodeGetDky
  N_Vector quadrature_ = nullptr;        // wraps quadrature_buffer_ (CVodeGetQuad)
  N_Vector quadrature_dense_ = nullptr;  // wraps quadrature_dense_buffer_ (CVodeGetQuadDky)
  SUNMatrix jacobian_ = nullptr;
  SUNLinearSolver linear_solver_ = nullptr;

  std::vector<int> feedback_index_;    // x indices of CVODE's y
  std::vector<int> quadrature_index_;  // x indices of CVODES' quadratures (may be empty)
  Eigen::VectorXd x_;
  Eigen::VectorXd output_buffer_;  // separate from x_ so that a failed step leaves x_ untouched
  Eigen::VectorXd quadrature_buffer_;
  mutable Eigen::VectorXd dense_buffer_, quadrature_dense_buffer_;  // interpolate()'s scratch
  Eigen::VectorXd rhs_x_, rhs_xdot_;  // the system's full state and rates inside rhs()
  // The last quadrature evaluation: its time, feedback state and the system's full rates.
  Eigen::VectorXd end_y_, end_rates_;
  double end_time_ = 0.0;
  double t_ = 0.0;
  double t_previous_ = 0.0;
  bool has_step_ = false;
  long steps_since_initialize_ = 0;
  IntegratorStats carried_;  // counters CVODE has zeroed since initialize()
  bool linear_solver_reset_pending_ = false;

  int last_flag_ = 0;
  char last_message_[256] = {};
  std::exception_ptr
      rhs_exception_;  // an exception from the system, carried across CVODE's C frames
  bool nonfinite_in_step_ = false;  // a derivative evaluation of the current step was non-finite
};

}  // namespace cranelab

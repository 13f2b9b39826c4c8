#include "cvode_integrator.h"

#include <cvodes/cvodes_ls.h>
#include <nvector/nvector_serial.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cassert>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "compiled_serial_ops.h"
#include "dense_lu_solver.h"
#include "integrator_checks.h"

namespace cranelab {
namespace {

StepStatus status_from_flag(int flag) {
  switch (flag) {
    case CV_TOO_MUCH_WORK:
      return StepStatus::kTooManySteps;
    case CV_RHSFUNC_FAIL:
    case CV_FIRST_RHSFUNC_ERR:
    case CV_REPTD_RHSFUNC_ERR:
    case CV_UNREC_RHSFUNC_ERR:
    case CV_QRHSFUNC_FAIL:  // the same system evaluation, called for the quadratures' rates
    case CV_FIRST_QRHSFUNC_ERR:
    case CV_REPTD_QRHSFUNC_ERR:
    case CV_UNREC_QRHSFUNC_ERR:
      return StepStatus::kNonFinite;
    default:  // CV_ERR_FAILURE, CV_CONV_FAILURE, CV_TOO_CLOSE, CV_TOO_MUCH_ACC, solver failures
      return StepStatus::kStepSizeCollapse;
  }
}

void add(IntegratorStats& sum, const IntegratorStats& more) {
  sum.steps += more.steps;
  sum.rejected_steps += more.rejected_steps;
  sum.rhs_evaluations += more.rhs_evaluations;
  sum.jacobian_evaluations += more.jacobian_evaluations;
}

}  // namespace

CvodeIntegrator::CvodeIntegrator(const IntegratorOptions& options) : options_(options) {
  if (SUNContext_Create(nullptr, &context_) != 0 || context_ == nullptr) {
    throw std::runtime_error("cvode: SUNContext_Create failed");
  }
}

CvodeIntegrator::~CvodeIntegrator() {
  free_solver();
  SUNContext_Free(&context_);
}

void CvodeIntegrator::free_solver() {
  // CVODE first: it refers to the linear solver, the matrix and the vectors.
  if (cvode_ != nullptr) CVodeFree(&cvode_);
  if (linear_solver_ != nullptr) SUNLinSolFree(linear_solver_);
  if (jacobian_ != nullptr) SUNMatDestroy(jacobian_);
  if (output_ != nullptr) N_VDestroy(output_);
  if (dense_ != nullptr) N_VDestroy(dense_);
  if (quadrature_ != nullptr) N_VDestroy(quadrature_);
  if (quadrature_dense_ != nullptr) N_VDestroy(quadrature_dense_);
  cvode_ = nullptr;
  linear_solver_ = nullptr;
  jacobian_ = nullptr;
  output_ = nullptr;
  dense_ = nullptr;
  quadrature_ = nullptr;
  quadrature_dense_ = nullptr;
}

void CvodeIntegrator::check(int flag, const char* call) const {
  if (flag < 0) {
    throw std::runtime_error(
        std::string("cvode: ") + call + " failed with flag " + std::to_string(flag) +
        (last_message_[0] != '\0' ? std::string(": ") + last_message_ : std::string()));
  }
}

void CvodeIntegrator::initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) {
  integrator_checks::require_dimension(name(), system, x0);
  free_solver();  // initialize() may bind a system of another dimension
  system_ = &system;
  feedback_index_.clear();
  quadrature_index_.clear();
  for (int i = 0; i < static_cast<int>(x0.size()); ++i)
    (system.is_quadrature(i) ? quadrature_index_ : feedback_index_).push_back(i);
  if (feedback_index_.empty()) {  // nothing for Newton to solve: integrate everything as y
    feedback_index_.swap(quadrature_index_);
  }
  const auto n = static_cast<sunindextype>(feedback_index_.size());
  const auto nq = static_cast<sunindextype>(quadrature_index_.size());
  x_ = x0;
  rhs_x_ = x0;
  rhs_xdot_.setZero(x0.size());
  end_y_.setZero(static_cast<Eigen::Index>(feedback_index_.size()));
  end_rates_.setZero(x0.size());
  end_time_ = std::numeric_limits<double>::quiet_NaN();
  output_buffer_.resize(n);
  dense_buffer_.resize(n);
  quadrature_buffer_.resize(nq);
  quadrature_dense_buffer_.resize(nq);
  split(x0);
  t_ = t0;
  t_previous_ = t0;
  has_step_ = false;
  steps_since_initialize_ = 0;
  carried_ = {};
  linear_solver_reset_pending_ = false;
  last_flag_ = 0;
  last_message_[0] = '\0';
  rhs_exception_ = nullptr;

  output_ = N_VMake_Serial(n, output_buffer_.data(), context_);
  dense_ = N_VMake_Serial(n, dense_buffer_.data(), context_);
  if (nq > 0) {
    quadrature_ = N_VMake_Serial(nq, quadrature_buffer_.data(), context_);
    quadrature_dense_ = N_VMake_Serial(nq, quadrature_dense_buffer_.data(), context_);
  }
  // Optimised vector operations (Debian's SUNDIALS is built without optimisation); the vectors
  // CVODE clones from these copy the table.
  for (N_Vector v : {output_, dense_, quadrature_, quadrature_dense_})
    if (v != nullptr) use_compiled_serial_ops(v);
  cvode_ = CVodeCreate(CV_BDF, context_);
  if (output_ == nullptr || dense_ == nullptr || cvode_ == nullptr ||
      (nq > 0 && (quadrature_ == nullptr || quadrature_dense_ == nullptr))) {
    free_solver();
    throw std::runtime_error("cvode: could not allocate the solver");
  }
  check(CVodeSetErrHandlerFn(cvode_, &CvodeIntegrator::on_error, this), "CVodeSetErrHandlerFn");
  check(CVodeInit(cvode_, &CvodeIntegrator::rhs, t0, output_), "CVodeInit");
  check(CVodeSetUserData(cvode_, this), "CVodeSetUserData");
  check(CVodeSStolerances(cvode_, options_.rtol, options_.atol), "CVodeSStolerances");
  if (nq > 0) {
    check(CVodeQuadInit(cvode_, &CvodeIntegrator::quadrature_rhs, quadrature_), "CVodeQuadInit");
    if (options_.quadrature_error_control) {
      check(CVodeQuadSStolerances(cvode_, options_.rtol, options_.atol), "CVodeQuadSStolerances");
    }
    check(CVodeSetQuadErrCon(cvode_, options_.quadrature_error_control ? SUNTRUE : SUNFALSE),
          "CVodeSetQuadErrCon");
  }
  jacobian_ = SUNDenseMatrix(n, n, context_);
  if (jacobian_ != nullptr) use_compiled_dense_ops(jacobian_);  // and its clone, CVODE's saved J
  linear_solver_ = make_dense_lu_solver(n, context_);
  if (jacobian_ == nullptr || linear_solver_ == nullptr) {
    free_solver();
    throw std::runtime_error("cvode: could not allocate the dense linear solver");
  }
  // No Jacobian function: CVODE approximates it by difference quotients.
  check(CVodeSetLinearSolver(cvode_, linear_solver_, jacobian_), "CVodeSetLinearSolver");
  check(CVodeSetMaxOrd(cvode_, options_.cvode_max_order), "CVodeSetMaxOrd");
  // BDF orders 3-5 are unstable for lightly damped modes near the imaginary axis (the cable's
  // axial modes); stability-limit detection lets CVODE drop the order there instead of the step.
  check(CVodeSetStabLimDet(cvode_, options_.cvode_stability_limit_detection ? SUNTRUE : SUNFALSE),
        "CVodeSetStabLimDet");
  // Per CVode call, hence moot in CV_ONE_STEP mode; step() counts max_steps itself.
  check(CVodeSetMaxNumSteps(cvode_, options_.max_steps), "CVodeSetMaxNumSteps");
  if (options_.max_step > 0.0) check(CVodeSetMaxStep(cvode_, options_.max_step), "CVodeSetMaxStep");
  if (options_.initial_step > 0.0)
    check(CVodeSetInitStep(cvode_, options_.initial_step), "CVodeSetInitStep");
}

void CvodeIntegrator::reinitialize(double t, const Eigen::VectorXd& x) {
  integrator_checks::require_initialized(name(), cvode_ != nullptr);
  integrator_checks::require_dimension(name(), *system_, x);
  add(carried_, integrator_counters());  // CVodeReInit zeroes these
  linear_solver_reset_pending_ = true;
  x_ = x;
  split(x);
  check(CVodeReInit(cvode_, t, output_), "CVodeReInit");
  if (quadrature_ != nullptr) check(CVodeQuadReInit(cvode_, quadrature_), "CVodeQuadReInit");
  t_ = t;
  t_previous_ = t;
  has_step_ = false;
}

StepStatus CvodeIntegrator::step(double t_stop) {
  integrator_checks::require_initialized(name(), cvode_ != nullptr);
  integrator_checks::require_forward(name(), t_stop, t_);
  if (t_stop == t_) return StepStatus::kOk;
  if (steps_since_initialize_ >= options_.max_steps) return StepStatus::kTooManySteps;

  // hmin is absolute in CVODE; ours is relative to |t| + 1. Failure (hmin > hmax at huge |t|)
  // keeps the previous floor.
  CVodeSetMinStep(cvode_, options_.min_step * (std::abs(t_) + 1.0));
  last_flag_ = CVodeSetStopTime(cvode_, t_stop);             // cleared by CVODE once reached
  if (last_flag_ < 0) return StepStatus::kStepSizeCollapse;  // only if t_stop is behind CVODE's tn

  if (linear_solver_reset_pending_)
    add(carried_, linear_solver_counters());  // this CVode call zeroes them
  sunrealtype t_reached = t_;
  nonfinite_in_step_ = false;
  last_flag_ = CVode(cvode_, t_stop, output_, &t_reached, CV_ONE_STEP);
  long steps = 0;
  CVodeGetNumSteps(cvode_, &steps);
  linear_solver_reset_pending_ =
      steps == 0;  // CVODE redoes its initial setup until a step succeeds
  if (rhs_exception_) {
    std::exception_ptr exception = rhs_exception_;
    rhs_exception_ = nullptr;
    std::rethrow_exception(exception);
  }
  // A step that failed after non-finite derivatives ends as kNonFinite (CVODE itself reports the
  // retries that followed as an error-test or convergence failure).
  if (last_flag_ < 0) return nonfinite_in_step_ ? StepStatus::kNonFinite : status_from_flag(last_flag_);
  if (quadrature_ != nullptr) {
    sunrealtype t_quadrature = t_reached;  // last_flag_ keeps CVode's flag (CV_TSTOP_RETURN below)
    if (CVodeGetQuad(cvode_, &t_quadrature, quadrature_) != CV_SUCCESS)
      return StepStatus::kStepSizeCollapse;
  }
  if (!output_buffer_.allFinite() || !quadrature_buffer_.allFinite()) return StepStatus::kNonFinite;

  gather(output_buffer_.data(), quadrature_buffer_.data(), x_);  // no allocation
  t_previous_ = t_;
  t_ = last_flag_ == CV_TSTOP_RETURN ? t_stop : t_reached;
  has_step_ = true;
  ++steps_since_initialize_;
  return StepStatus::kOk;
}

void CvodeIntegrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const {
  assert(x.size() == x_.size());
  if (integrator_checks::interpolate_without_step(t, t_previous_, t_, has_step_, x_, x)) return;
  if (CVodeGetDky(cvode_, t, 0, dense_) != CV_SUCCESS ||
      (quadrature_dense_ != nullptr &&
       CVodeGetQuadDky(cvode_, t, 0, quadrature_dense_) != CV_SUCCESS)) {
    x.setConstant(std::numeric_limits<double>::quiet_NaN());
    return;
  }
  gather(dense_buffer_.data(), quadrature_dense_buffer_.data(), x);
}

void CvodeIntegrator::gather(const double* y, const double* yq,
                             Eigen::Ref<Eigen::VectorXd> x) const {
  for (size_t k = 0; k < feedback_index_.size(); ++k) x(feedback_index_[k]) = y[k];
  for (size_t k = 0; k < quadrature_index_.size(); ++k) x(quadrature_index_[k]) = yq[k];
}

void CvodeIntegrator::split(const Eigen::VectorXd& x) {
  for (size_t k = 0; k < feedback_index_.size(); ++k) output_buffer_(k) = x(feedback_index_[k]);
  for (size_t k = 0; k < quadrature_index_.size(); ++k)
    quadrature_buffer_(k) = x(quadrature_index_[k]);
}

IntegratorStats CvodeIntegrator::integrator_counters() const {
  long steps = 0, rhs = 0, quadrature_rhs = 0, error_test_failures = 0, solve_failures = 0;
  CVodeGetNumSteps(cvode_, &steps);
  CVodeGetNumRhsEvals(cvode_, &rhs);
  if (quadrature_ != nullptr) CVodeGetQuadNumRhsEvals(cvode_, &quadrature_rhs);
  CVodeGetNumErrTestFails(cvode_, &error_test_failures);
  CVodeGetNumStepSolveFails(cvode_, &solve_failures);  // steps rejected for Newton non-convergence
  IntegratorStats counters;
  counters.steps = steps;
  counters.rhs_evaluations = rhs + quadrature_rhs;  // each a full system evaluation
  counters.rejected_steps = error_test_failures + solve_failures;
  return counters;
}

IntegratorStats CvodeIntegrator::linear_solver_counters() const {
  long linear_rhs = 0, jacobians = 0;
  CVodeGetNumLinRhsEvals(cvode_, &linear_rhs);  // difference-quotient Jacobian columns
  CVodeGetNumJacEvals(cvode_, &jacobians);
  IntegratorStats counters;
  counters.rhs_evaluations = linear_rhs;
  counters.jacobian_evaluations = jacobians;
  return counters;
}

IntegratorStats CvodeIntegrator::stats() const {
  IntegratorStats stats = carried_;
  if (cvode_ == nullptr) return stats;
  add(stats, integrator_counters());
  add(stats, linear_solver_counters());
  return stats;
}

int CvodeIntegrator::evaluate(sunrealtype t, N_Vector y, N_Vector rates,
                              const std::vector<int>& which) {
  const double* yv = N_VGetArrayPointer(y);
  for (size_t k = 0; k < feedback_index_.size(); ++k) rhs_x_(feedback_index_[k]) = yv[k];
  try {
    system_->derivatives(t, rhs_x_, rhs_xdot_);
  } catch (...) {
    rhs_exception_ = std::current_exception();
    return -1;  // unrecoverable: CVode returns at once and step() rethrows
  }
  double* out = N_VGetArrayPointer(rates);
  for (size_t k = 0; k < which.size(); ++k) out[k] = rhs_xdot_(which[k]);
  if (rhs_xdot_.allFinite()) return 0;
  nonfinite_in_step_ = true;
  return 1;  // recoverable: CVODE retries with a smaller step
}

int CvodeIntegrator::rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  auto& self = *static_cast<CvodeIntegrator*>(user_data);
  return self.evaluate(t, y, ydot, self.feedback_index_);
}

int CvodeIntegrator::quadrature_rhs(sunrealtype t, N_Vector y, N_Vector yq_dot, void* user_data) {
  auto& self = *static_cast<CvodeIntegrator*>(user_data);
  const int flag = self.evaluate(t, y, yq_dot, self.quadrature_index_);
  // CVODES evaluates the quadratures' rates at the corrected state of each step attempt, so the
  // last such evaluation of an accepted step is f(t_n, y_n): kept for derivative_at_end().
  if (flag == 0) {
    self.end_time_ = t;
    self.end_y_ = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(y), self.end_y_.size());
    self.end_rates_ = self.rhs_xdot_;
  }
  return flag;
}

const Eigen::VectorXd* CvodeIntegrator::derivative_at_end() const {
  // Only if that evaluation was at exactly the state step() returned: not after a landing on a
  // stop time that CVODE interpolated to, nor after a restart.
  if (!has_step_ || end_time_ != t_ ||
      std::memcmp(end_y_.data(), output_buffer_.data(), sizeof(double) * end_y_.size()) != 0)
    return nullptr;
  return &end_rates_;
}

void CvodeIntegrator::on_error(int /*error_code*/, const char* /*module*/, const char* function,
                               char* message, void* user_data) {
  auto& self = *static_cast<CvodeIntegrator*>(user_data);
  std::snprintf(self.last_message_, sizeof self.last_message_, "%s: %s", function, message);
}

}  // namespace cranelab

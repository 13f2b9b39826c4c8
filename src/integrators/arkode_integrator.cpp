// SUNDIALS ARKODE (6.4) ARKStep, fully implicit: an L-stable, stiffly accurate ESDIRK method
// (IntegratorOptions::arkode_table, default ARKODE_ARK436L2SA_DIRK_6_3_4), Newton iteration on
// each implicit stage, dense direct linear solver with ARKODE's difference-quotient Jacobian
// (Reynolds et al., ACM TOMS 49 (2023); Kennedy & Carpenter, Appl. Numer. Math. 44 (2003) 139).
//
// Why this family: BDF orders > 2 are not A-stable near the imaginary axis, so CVODE crawls at low
// order on the cable's lightly damped axial modes. An L-stable Runge-Kutta method is stable on the
// whole left half plane at every order and damps what it does not resolve (R(inf) = 0), and being
// a one-step method it restarts after a breakpoint at full order. The ESDIRK tables offered
// (integrator.h) have stage order 2 (explicit first stage), which limits order reduction on
// stiff components, and an embedded method one order lower for the error estimate.
//
// Structure, statuses and error handling mirror cvode_integrator.cpp: each step() is one internal
// step (ARK_ONE_STEP) with the stop time set to t_stop; the step-size floor min_step * (|t| + 1)
// is passed as hmin before every step. Flags map to statuses as: ARK_TOO_MUCH_WORK ->
// kTooManySteps; ARK_RHSFUNC_FAIL and the *_RHSFUNC_ERR flags, or any failure of a step during
// which a derivative was non-finite -> kNonFinite (a non-finite derivative is a recoverable RHS
// failure, so ARKODE first retries with smaller steps); every other failure -> kStepSizeCollapse.
// ARKODE's printing is silenced; its last message is kept and appended to setup errors. On a
// non-kOk status time() and state() stay at the last step.
//
// reinitialize() calls ARKStepReset: counters, options and the step-size history are kept (a
// one-step method needs no order restart); the error test corrects a step too large for the new
// right-hand side.
//
// Dense output: ARKStepGetDky on ARKODE's interpolation module (IntegratorOptions::
// arkode_interpolant). Hermite of degree q - 1 (q = method order): for q = 4 the cubic on the end
// values and derivatives of the step, local error O(h^4), i.e. global order q like the solution,
// and no extra RHS evaluations (degree >= 4 would need RHS evaluations at interior points).
// For q = 5 the quartic Hermite costs ARKODE an extra RHS evaluation at an interior point in
// each step whose dense output is used. Measured (test_arkode): dense-output order 4.00 (ARK436L2SA) and 4.98
// (ARK548L2SA) at fixed steps. Lagrange through the last step ends, the alternative ARKODE
// recommends for stiff problems (no derivative data), measured only order 2 here with SUNDIALS
// 6.4.1 (its history is also emptied by every reinitialize()), so it is an option, not the default.
//
// Allocation: as CVODE's, ARKODE's dense difference-quotient Jacobian (arkLsDenseDQJac) creates
// and destroys an N_Vector header on each Jacobian evaluation; the stages do not allocate.
#include <arkode/arkode.h>
#include <arkode/arkode_arkstep.h>
#include <arkode/arkode_butcher_dirk.h>
#include <arkode/arkode_ls.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>
#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nvector.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <cassert>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "cranelab/integrator.h"
#include "compiled_serial_ops.h"
#include "dense_lu_solver.h"
#include "integrator_checks.h"

namespace cranelab {
namespace {

StepStatus status_from_flag(int flag) {
  switch (flag) {
    case ARK_TOO_MUCH_WORK:
      return StepStatus::kTooManySteps;
    case ARK_RHSFUNC_FAIL:
    case ARK_FIRST_RHSFUNC_ERR:
    case ARK_REPTD_RHSFUNC_ERR:
    case ARK_UNREC_RHSFUNC_ERR:
      return StepStatus::kNonFinite;
    default:  // ARK_ERR_FAILURE, ARK_CONV_FAILURE, ARK_TOO_CLOSE, ARK_TOO_MUCH_ACC, solver failures
      return StepStatus::kStepSizeCollapse;
  }
}

ARKODE_DIRKTableID table_id(ArkodeDirkTable table) {
  switch (table) {
    case ArkodeDirkTable::kArk436L2SA:
      return ARKODE_ARK436L2SA_DIRK_6_3_4;
    case ArkodeDirkTable::kArk437L2SA:
      return ARKODE_ARK437L2SA_DIRK_7_3_4;
    case ArkodeDirkTable::kArk548L2SA:
      return ARKODE_ARK548L2SA_DIRK_8_4_5;
    case ArkodeDirkTable::kArk548L2SAb:
      return ARKODE_ARK548L2SAb_DIRK_8_4_5;
  }
  throw std::invalid_argument("arkode_dirk: integrator option arkode_table = " +
                              std::to_string(static_cast<int>(table)) +
                              " is not one of the ArkodeDirkTable values");
}

// Order of the propagated solution, read from SUNDIALS' own table.
int table_order(ArkodeDirkTable table) {
  ARKodeButcherTable butcher = ARKodeButcherTable_LoadDIRK(table_id(table));
  if (butcher == nullptr) throw std::runtime_error("arkode_dirk: could not load the Butcher table");
  const int order = butcher->q;
  ARKodeButcherTable_Free(butcher);
  return order;
}

class ArkodeDirkIntegrator final : public Integrator {
 public:
  explicit ArkodeDirkIntegrator(const IntegratorOptions& options)
      : options_(options), order_(table_order(options.arkode_table)) {
    if (SUNContext_Create(nullptr, &context_) != 0 || context_ == nullptr) {
      throw std::runtime_error("arkode_dirk: SUNContext_Create failed");
    }
  }
  ~ArkodeDirkIntegrator() override {
    free_solver();
    SUNContext_Free(&context_);
  }
  ArkodeDirkIntegrator(const ArkodeDirkIntegrator&) = delete;  // ARKODE holds a pointer to this
  ArkodeDirkIntegrator& operator=(const ArkodeDirkIntegrator&) = delete;

  std::string_view name() const override { return "arkode_dirk"; }
  int order() const override { return order_; }
  bool controls_error() const override { return !options_.arkode_fixed_step; }

  void initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) override;
  void reinitialize(double t, const Eigen::VectorXd& x) override;
  StepStatus step(double t_stop) override;

  double time() const override { return t_; }
  double previous_time() const override { return t_previous_; }
  const Eigen::VectorXd& state() const override { return x_; }
  void interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const override;

  IntegratorStats stats() const override;

 private:
  static int rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data);
  static int error_weights(N_Vector y, N_Vector ewt, void* user_data);
  static void on_error(int error_code, const char* module, const char* function, char* message,
                       void* user_data);
  void free_solver();
  void check(int flag, const char* call) const;  // setup failures throw std::runtime_error

  IntegratorOptions options_;
  int order_;
  OdeSystem* system_ = nullptr;

  SUNContext context_ = nullptr;
  void* arkode_ = nullptr;
  N_Vector output_ = nullptr;  // wraps output_buffer_; ARKStepEvolve writes the new state here
  N_Vector dense_ = nullptr;   // header only: interpolate() points it at the caller's buffer
  SUNMatrix jacobian_ = nullptr;
  SUNLinearSolver linear_solver_ = nullptr;

  Eigen::VectorXd x_;
  Eigen::VectorXd output_buffer_;  // separate from x_ so that a failed step leaves x_ untouched
  Eigen::ArrayXd error_scale_;     // per component: 0 for a quadrature left out of the error test
  double t_ = 0.0;
  double t_previous_ = 0.0;
  bool has_step_ = false;
  long steps_since_initialize_ = 0;

  int last_flag_ = 0;
  char last_message_[256] = {};
  std::exception_ptr rhs_exception_;  // an exception from the system, carried across C frames
  bool nonfinite_in_step_ = false;    // a derivative evaluation of the current step was non-finite
};

void ArkodeDirkIntegrator::free_solver() {
  // ARKODE first: it refers to the linear solver, the matrix and the vectors.
  if (arkode_ != nullptr) ARKStepFree(&arkode_);
  if (linear_solver_ != nullptr) SUNLinSolFree(linear_solver_);
  if (jacobian_ != nullptr) SUNMatDestroy(jacobian_);
  if (output_ != nullptr) N_VDestroy(output_);
  if (dense_ != nullptr) N_VDestroy(dense_);
  arkode_ = nullptr;
  linear_solver_ = nullptr;
  jacobian_ = nullptr;
  output_ = nullptr;
  dense_ = nullptr;
}

void ArkodeDirkIntegrator::check(int flag, const char* call) const {
  if (flag < 0) {
    throw std::runtime_error(
        std::string("arkode_dirk: ") + call + " failed with flag " + std::to_string(flag) +
        (last_message_[0] != '\0' ? std::string(": ") + last_message_ : std::string()));
  }
}

void ArkodeDirkIntegrator::initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) {
  integrator_checks::require_dimension(name(), system, x0);
  free_solver();  // initialize() may bind a system of another dimension
  system_ = &system;
  const auto n = static_cast<sunindextype>(x0.size());
  x_ = x0;
  output_buffer_ = x0;
  t_ = t0;
  t_previous_ = t0;
  has_step_ = false;
  steps_since_initialize_ = 0;
  last_flag_ = 0;
  last_message_[0] = '\0';
  rhs_exception_ = nullptr;

  output_ = N_VMake_Serial(n, output_buffer_.data(), context_);
  dense_ = N_VMake_Serial(n, output_buffer_.data(), context_);
  // Optimised vector operations, as for CVODE (compiled_serial_ops.h).
  for (N_Vector v : {output_, dense_})
    if (v != nullptr) use_compiled_serial_ops(v);
  // fe = nullptr, fi = rhs: the whole right-hand side is treated implicitly (no explicit part).
  if (output_ != nullptr) arkode_ = ARKStepCreate(nullptr, &ArkodeDirkIntegrator::rhs, t0, output_, context_);
  if (output_ == nullptr || dense_ == nullptr || arkode_ == nullptr) {
    free_solver();
    throw std::runtime_error("arkode_dirk: could not allocate the solver");
  }
  check(ARKStepSetErrHandlerFn(arkode_, &ArkodeDirkIntegrator::on_error, this),
        "ARKStepSetErrHandlerFn");
  check(ARKStepSetUserData(arkode_, this), "ARKStepSetUserData");
  check(ARKStepSetTableNum(arkode_, table_id(options_.arkode_table), ARKODE_ERK_NONE),
        "ARKStepSetTableNum");
  // ARKODE integrates the quadratures as states. Left out of the error test
  // (IntegratorOptions::quadrature_error_control), they get a weight of 1e-300 in ARKODE's norms
  // and the others sqrt(n / m) / (rtol |y_i| + atol), m of n controlled, so that ARKODE's RMS over
  // all n components is the RMS over the m (the error test of the system without them).
  const integrator_checks::ErrorMask mask = integrator_checks::error_mask(system, n, options_);
  if (mask.count < static_cast<double>(n)) {
    error_scale_ = mask.weight * std::sqrt(static_cast<double>(n) / mask.count);
    check(ARKStepWFtolerances(arkode_, &ArkodeDirkIntegrator::error_weights),
          "ARKStepWFtolerances");
  } else {
    check(ARKStepSStolerances(arkode_, options_.rtol, options_.atol), "ARKStepSStolerances");
  }
  jacobian_ = SUNDenseMatrix(n, n, context_);
  if (jacobian_ != nullptr) use_compiled_dense_ops(jacobian_);
  linear_solver_ = make_dense_lu_solver(n, context_);
  if (jacobian_ == nullptr || linear_solver_ == nullptr) {
    free_solver();
    throw std::runtime_error("arkode_dirk: could not allocate the dense linear solver");
  }
  // No Jacobian function: ARKODE approximates it by difference quotients.
  check(ARKStepSetLinearSolver(arkode_, linear_solver_, jacobian_), "ARKStepSetLinearSolver");
  if (options_.arkode_interpolant == ArkodeInterpolant::kHermite) {
    check(ARKStepSetInterpolantType(arkode_, ARK_INTERP_HERMITE), "ARKStepSetInterpolantType");
    check(ARKStepSetInterpolantDegree(arkode_, order_ - 1), "ARKStepSetInterpolantDegree");
  } else {
    check(ARKStepSetInterpolantType(arkode_, ARK_INTERP_LAGRANGE), "ARKStepSetInterpolantType");
    check(ARKStepSetInterpolantDegree(arkode_, order_), "ARKStepSetInterpolantDegree");
  }
  // Newton iteration. ARKODE's convergence test reuses the convergence-rate estimate of the
  // previous stage at the first iteration, so after fast-converging stages it accepts a single
  // iteration; with ARKODE's default of rebuilding the Newton matrix I - h a_ii J only every 20
  // steps, that iteration used a matrix for an older step size and left global errors ~1e3 rtol
  // on the unit oscillator (rtol 1e-8: 4e-5 against 1e-7, same steps; ArkodeDirkConvergence).
  // Rebuilding it at every step (an LU of the n x n matrix, no RHS evaluations; the Jacobian
  // itself is still reused by ARKODE's age and step-ratio rules) makes the one-iteration answer
  // right. The alternative cure, ARKODE's "maximum order" predictor (extrapolating the last
  // step's Hermite interpolant), extrapolates the unresolved stiff components by ~h |lambda| and
  // then fails Newton at large steps (LargeStepsOnAStiffLinearSystemStayStableAndDamp), so the
  // stages keep the trivial predictor y_n.
  check(ARKStepSetPredictorMethod(arkode_, 0), "ARKStepSetPredictorMethod");
  check(ARKStepSetLSetupFrequency(arkode_, 1), "ARKStepSetLSetupFrequency");
  // Per ARKStepEvolve call, hence moot in ARK_ONE_STEP mode; step() counts max_steps itself.
  check(ARKStepSetMaxNumSteps(arkode_, options_.max_steps), "ARKStepSetMaxNumSteps");
  if (options_.arkode_fixed_step) {
    check(ARKStepSetFixedStep(arkode_, options_.fixed_step), "ARKStepSetFixedStep");
  } else {
    if (options_.max_step > 0.0)
      check(ARKStepSetMaxStep(arkode_, options_.max_step), "ARKStepSetMaxStep");
    if (options_.initial_step > 0.0)
      check(ARKStepSetInitStep(arkode_, options_.initial_step), "ARKStepSetInitStep");
  }
}

void ArkodeDirkIntegrator::reinitialize(double t, const Eigen::VectorXd& x) {
  integrator_checks::require_initialized(name(), arkode_ != nullptr);
  integrator_checks::require_dimension(name(), *system_, x);
  x_ = x;
  output_buffer_ = x;
  check(ARKStepReset(arkode_, t, output_), "ARKStepReset");  // keeps counters and step history
  t_ = t;
  t_previous_ = t;
  has_step_ = false;
}

StepStatus ArkodeDirkIntegrator::step(double t_stop) {
  integrator_checks::require_initialized(name(), arkode_ != nullptr);
  integrator_checks::require_forward(name(), t_stop, t_);
  if (t_stop == t_) return StepStatus::kOk;
  if (steps_since_initialize_ >= options_.max_steps) return StepStatus::kTooManySteps;

  // hmin is absolute in ARKODE; ours is relative to |t| + 1. Failure (hmin > hmax at huge |t|)
  // keeps the previous floor. With a fixed step there is no floor to enforce.
  if (!options_.arkode_fixed_step)
    ARKStepSetMinStep(arkode_, options_.min_step * (std::abs(t_) + 1.0));
  last_flag_ = ARKStepSetStopTime(arkode_, t_stop);
  if (last_flag_ < 0) return StepStatus::kStepSizeCollapse;

  sunrealtype t_reached = t_;
  nonfinite_in_step_ = false;
  last_flag_ = ARKStepEvolve(arkode_, t_stop, output_, &t_reached, ARK_ONE_STEP);
  if (rhs_exception_) {
    std::exception_ptr exception = rhs_exception_;
    rhs_exception_ = nullptr;
    std::rethrow_exception(exception);
  }
  // A step that failed after non-finite derivatives ends as kNonFinite (ARKODE itself reports the
  // retries that followed as an error-test or convergence failure).
  if (last_flag_ < 0)
    return nonfinite_in_step_ ? StepStatus::kNonFinite : status_from_flag(last_flag_);
  if (!output_buffer_.allFinite()) return StepStatus::kNonFinite;

  x_ = output_buffer_;  // same size: a copy, no allocation
  t_previous_ = t_;
  t_ = last_flag_ == ARK_TSTOP_RETURN ? t_stop : t_reached;
  has_step_ = true;
  ++steps_since_initialize_;
  return StepStatus::kOk;
}

void ArkodeDirkIntegrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const {
  assert(x.size() == x_.size());
  if (integrator_checks::interpolate_without_step(t, t_previous_, t_, has_step_, x_, x)) return;
  N_VSetArrayPointer(x.data(), dense_);  // no copy: ARKODE writes straight into the caller's buffer
  if (ARKStepGetDky(arkode_, t, 0, dense_) != ARK_SUCCESS) {
    x.setConstant(std::numeric_limits<double>::quiet_NaN());
  }
}

IntegratorStats ArkodeDirkIntegrator::stats() const {
  IntegratorStats stats;
  if (arkode_ == nullptr) return stats;
  long steps = 0, rhs_explicit = 0, rhs_implicit = 0, error_test_failures = 0, solve_failures = 0;
  long linear_rhs = 0, jacobians = 0;
  ARKStepGetNumSteps(arkode_, &steps);
  ARKStepGetNumRhsEvals(arkode_, &rhs_explicit, &rhs_implicit);  // rhs_explicit stays 0
  ARKStepGetNumErrTestFails(arkode_, &error_test_failures);
  ARKStepGetNumStepSolveFails(arkode_, &solve_failures);  // steps rejected for Newton failure
  ARKStepGetNumLinRhsEvals(arkode_, &linear_rhs);         // difference-quotient Jacobian columns
  ARKStepGetNumJacEvals(arkode_, &jacobians);
  stats.steps = steps;
  stats.rejected_steps = error_test_failures + solve_failures;
  stats.rhs_evaluations = rhs_explicit + rhs_implicit + linear_rhs;
  stats.jacobian_evaluations = jacobians;
  return stats;
}

int ArkodeDirkIntegrator::error_weights(N_Vector y, N_Vector ewt, void* user_data) {
  const auto& self = *static_cast<const ArkodeDirkIntegrator*>(user_data);
  const Eigen::Index n = self.error_scale_.size();
  const Eigen::Map<const Eigen::ArrayXd> x(N_VGetArrayPointer(y), n);
  Eigen::Map<Eigen::ArrayXd> w(N_VGetArrayPointer(ewt), n);
  const double rtol = self.options_.rtol, atol = self.options_.atol;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double scale = self.error_scale_(i);
    w(i) = scale == 0.0 ? 1e-300 : scale / (rtol * std::abs(x(i)) + atol);
  }
  return 0;
}

int ArkodeDirkIntegrator::rhs(sunrealtype t, N_Vector y, N_Vector ydot, void* user_data) {
  auto& self = *static_cast<ArkodeDirkIntegrator*>(user_data);
  const Eigen::Index n = self.x_.size();
  const Eigen::Map<const Eigen::VectorXd> x(N_VGetArrayPointer(y), n);
  Eigen::Map<Eigen::VectorXd> xdot(N_VGetArrayPointer(ydot), n);
  try {
    self.system_->derivatives(t, x, xdot);
  } catch (...) {
    self.rhs_exception_ = std::current_exception();
    return -1;  // unrecoverable: ARKStepEvolve returns at once and step() rethrows
  }
  if (xdot.allFinite()) return 0;
  self.nonfinite_in_step_ = true;
  return 1;  // recoverable: ARKODE retries with a smaller step
}

void ArkodeDirkIntegrator::on_error(int /*error_code*/, const char* /*module*/,
                                    const char* function, char* message, void* user_data) {
  auto& self = *static_cast<ArkodeDirkIntegrator*>(user_data);
  std::snprintf(self.last_message_, sizeof self.last_message_, "%s: %s", function, message);
}

}  // namespace

std::unique_ptr<Integrator> make_arkode_dirk_integrator(const IntegratorOptions& options) {
  return std::make_unique<ArkodeDirkIntegrator>(options);
}

}  // namespace cranelab

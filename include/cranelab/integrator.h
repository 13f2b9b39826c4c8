// One interface for every time integrator (Crocoddyl integrator/, Drake generic_integrator_test).
//
// Use: initialize(), then repeat step(t_stop) until time() == t_stop. After each step the
// integrator offers dense output on [previous_time(), time()] through interpolate(). When the
// right-hand side has a discontinuity (an input step, a table knot), the caller stops exactly there
// with step(t_break) and calls reinitialize() so that no step straddles it.
#pragma once

#include <memory>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "cranelab/ode_system.h"

namespace cranelab {

enum class IntegratorKind { kRk4, kDopri5, kCvodeBdf, kArkodeDirk, kRodas4, kDop853, kRadau5 };

// "rk4", "dopri5", "cvode", "arkode_dirk", "rodas4", "dop853", "radau5"; throws std::invalid_argument naming
// the allowed values otherwise.
IntegratorKind parse_integrator_kind(std::string_view name);
std::string_view to_string(IntegratorKind kind);

// Butcher tables of the "arkode_dirk" integrator (SUNDIALS 6.4 ARKStep, fully implicit): all
// ESDIRK (explicit first stage, stage order 2), L-stable and stiffly accurate, with an embedded
// method one order lower for the error estimate. Name: order of the propagated solution / of the
// embedding, stages.
enum class ArkodeDirkTable {
  kArk436L2SA,   // ARKODE_ARK436L2SA_DIRK_6_3_4 (Kennedy & Carpenter 2003): order 4/3, 6 stages
  kArk437L2SA,   // ARKODE_ARK437L2SA_DIRK_7_3_4 (Kennedy & Carpenter 2019): order 4/3, 7 stages
  kArk548L2SA,   // ARKODE_ARK548L2SA_DIRK_8_4_5 (Kennedy & Carpenter 2003): order 5/4, 8 stages
  kArk548L2SAb,  // ARKODE_ARK548L2SAb_DIRK_8_4_5 (Kennedy & Carpenter 2019): order 5/4, 8 stages
};

// Dense output of "arkode_dirk" (ARKODE's interpolation modules).
enum class ArkodeInterpolant {
  kHermite,   // Hermite on the last step's end values and derivatives (degree = method order - 1)
  kLagrange,  // Lagrange through the last (degree + 1) step ends (degree = method order requested);
              // measured: only 2nd-order dense output with SUNDIALS 6.4.1 (test_arkode), kept
              // for comparison, not recommended
};

struct IntegratorOptions {
  // Tolerances of the adaptive methods. radau5's error test reads radau5.f's transformed ones,
  // rtol' = 0.1 rtol^(2/3) and atol' = rtol' atol / rtol (radau5.h).
  double rtol = 1e-8;          // relative tolerance (adaptive methods), (0, 1)
  double atol = 1e-10;         // absolute tolerance (adaptive methods), > 0
  double fixed_step = 1e-3;    // step of the fixed-step RK4 [s], > 0
  double initial_step = 0.0;   // first trial step [s]; 0 = chosen by the method
  double max_step = 0.0;       // largest step [s]; 0 = unlimited
  double min_step = 1e-14;     // a step below this (relative to |t|+1) is a step-size collapse
  long max_steps = 100000000;  // internal steps before giving up
  int cvode_max_order = 5;     // BDF order limit, 1..5
  // CVODE's BDF stability-limit detection (CVodeSetStabLimDet): lowers the order where lightly
  // damped modes near the imaginary axis would make orders 3-5 unstable. Scenarios turn it on
  // when the cable has axial modes; the rigid cable's loops never trigger it and it costs ~8 %.
  bool cvode_stability_limit_detection = true;
  // Whether the declared quadratures (OdeSystem::is_quadrature: the energy integrals, the supply
  // rate, the efforts) enter the local error test. Off (CVODES' default), the step is chosen by
  // the states alone and the quadratures are integrated along with them by the same formula; on,
  // they are held to the same rtol and atol, in their own units (J, N^2 s), which from a zero start
  // makes an integral of f^2 or of s' u_bar, not the dynamics, set the step.
  bool quadrature_error_control = false;
  // "radau5" only: a Newton iteration that judges its contraction from the fourth iteration on,
  // with the larger of the last two ratios, up to 10 iterations (radau5.h); off, radau5.f's test
  // from the second, with their geometric mean, up to 7.
  bool radau5_patient_newton = false;
  // "radau5" only: J is kept for the next step when the last Newton iteration contracted with
  // theta at most this (radau5.f's THET, 0.001 there; 0.01 here, radau5.h); smaller rebuilds J
  // more often. In [0, 1).
  double radau5_jacobian_reuse = 0.01;
  ArkodeDirkTable arkode_table = ArkodeDirkTable::kArk436L2SA;  // "arkode_dirk" method
  ArkodeInterpolant arkode_interpolant = ArkodeInterpolant::kHermite;  // "arkode_dirk" dense output
  // "arkode_dirk" only: step at exactly fixed_step with no error control (convergence studies);
  // the tolerances still set the Newton iteration's stopping test.
  bool arkode_fixed_step = false;
};

enum class StepStatus {
  kOk,                // a step was taken
  kStepSizeCollapse,  // the adaptive step fell below min_step (or CVODE failed repeatedly)
  kNonFinite,         // the state or derivative became NaN/Inf
  kTooManySteps,      // max_steps exhausted
};

struct IntegratorStats {
  long steps = 0;             // accepted steps
  long rejected_steps = 0;    // error-test or convergence failures
  long rhs_evaluations = 0;   // calls of OdeSystem::derivatives (including Jacobian approximation)
  long jacobian_evaluations = 0;
};

class Integrator {
 public:
  virtual ~Integrator() = default;

  virtual std::string_view name() const = 0;
  virtual int order() const = 0;                // order of the propagated solution
  virtual bool controls_error() const = 0;      // true for adaptive methods

  // Binds the system (must outlive the integrator) and sets the initial value.
  virtual void initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) = 0;
  // Restarts from (t, x) after a discontinuity of f; keeps the statistics and the step-size hint.
  virtual void reinitialize(double t, const Eigen::VectorXd& x) = 0;

  // Takes one internal step, never past t_stop; lands exactly on t_stop when it reaches it.
  virtual StepStatus step(double t_stop) = 0;

  virtual double time() const = 0;
  virtual double previous_time() const = 0;
  virtual const Eigen::VectorXd& state() const = 0;
  // Dense output of the last step, valid for previous_time() <= t <= time(). No allocation.
  virtual void interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const = 0;
  // f(time(), state()) if the method has it at hand (the next step's first stage), else nullptr:
  // lets a caller that needs the rates at the step's end skip evaluating them again.
  virtual const Eigen::VectorXd* derivative_at_end() const { return nullptr; }

  virtual IntegratorStats stats() const = 0;
};

std::unique_ptr<Integrator> make_integrator(IntegratorKind kind, const IntegratorOptions& options);

}  // namespace cranelab

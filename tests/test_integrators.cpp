// One test suite for the three integrators over closed-form systems (after Drake's
// generic_integrator_test.h): accuracy against closed forms, measured orders of convergence, dense
// output, landing on stop times, restarts, stiffness, energy drift, failure statuses, option
// checks and a no-allocation check of the step loop.
//
// Every tolerance is a named constant with the reason for its value. The only random test prints
// its seed; set CRANELAB_TEST_SEED to replay it.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "cranelab/integrator.h"

#include "allocation_counter.h"
#include "integrator_test_systems.h"

namespace cranelab {
namespace {

using Eigen::Vector2d;
using Eigen::VectorXd;
using namespace test_systems;

// ---------------------------------------------------------------------------------------------
// Closed-form systems
// ---------------------------------------------------------------------------------------------

// x' = -lambda x.
class ExponentialDecay final : public OdeSystem {
 public:
  explicit ExponentialDecay(double lambda) : lambda_(lambda) {}
  int dimension() const override { return 1; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = -lambda_ * x[0];
  }
  VectorXd exact(double t, const VectorXd& x0) const { return x0 * std::exp(-lambda_ * t); }

 private:
  double lambda_;
};

// x' = A x with A = [[a, b], [-b, a]]: exp(A t) = e^{a t} [[cos bt, sin bt], [-sin bt, cos bt]].
class DampedRotation final : public OdeSystem {
 public:
  DampedRotation(double a, double b) : a_(a), b_(b) {}
  int dimension() const override { return 2; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = a_ * x[0] + b_ * x[1];
    xdot[1] = -b_ * x[0] + a_ * x[1];
  }
  VectorXd exact(double t, const VectorXd& x0) const {
    const double e = std::exp(a_ * t), c = std::cos(b_ * t), s = std::sin(b_ * t);
    return Vector2d(e * (c * x0[0] + s * x0[1]), e * (-s * x0[0] + c * x0[1]));
  }

 private:
  double a_, b_;
};

// x' = A x, A = V diag(-1, -1e4) V^-1 with V = [[1, 1], [1, -1]] (V^-1 = V / 2): a stiffness
// ratio of 1e4 with coupled components.
class StiffLinear final : public OdeSystem {
 public:
  static constexpr double kSlow = -1.0;
  static constexpr double kFast = -1e4;
  int dimension() const override { return 2; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    const double sum = 0.5 * (kSlow + kFast), difference = 0.5 * (kSlow - kFast);
    xdot[0] = sum * x[0] + difference * x[1];
    xdot[1] = difference * x[0] + sum * x[1];
  }
  VectorXd exact(double t, const VectorXd& x0) const {
    const double slow = 0.5 * (x0[0] + x0[1]) * std::exp(kSlow * t);
    const double fast = 0.5 * (x0[0] - x0[1]) * std::exp(kFast * t);
    return Vector2d(slow + fast, slow - fast);
  }
};

// x' = t^p: quadrature of a monomial.
class Monomial final : public OdeSystem {
 public:
  explicit Monomial(int power) : power_(power) {}
  int dimension() const override { return 1; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>&,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = std::pow(t, power_);
  }

 private:
  int power_;
};

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

IntegratorOptions make_options(double rtol, double atol, double fixed_step = 1e-3) {
  IntegratorOptions options;
  options.rtol = rtol;
  options.atol = atol;
  options.fixed_step = fixed_step;
  return options;
}

RunResult solve(IntegratorKind kind, const IntegratorOptions& options, OdeSystem& system,
                const VectorXd& x0, double t_end) {
  auto integrator = make_integrator(kind, options);
  integrator->initialize(system, 0.0, x0);
  return integrate(*integrator, t_end);
}

std::string label(IntegratorKind kind) { return std::string(to_string(kind)); }

// Default accuracy settings of the parameterised tests.
constexpr double kRtol = 1e-8;
constexpr double kAtol = 1e-10;
constexpr double kRk4Step = 1e-3;
// Error-per-step control bounds local errors, not the global error; how the two relate is a
// property of each method, so each gets its own factor, set from the largest global error / rtol
// observed on the systems of this file times a margin of ~10:
// DOPRI5 (observed <= 2: it propagates the 5th-order solution, the estimate is 4th order).
constexpr double kDopri5GlobalErrorFactor = 20.0;
// CVODE (observed <= 75, oscillator at rtol 1e-8: BDF's error test is looser and its steps more
// numerous).
constexpr double kCvodeGlobalErrorFactor = 1000.0;
// RODAS4 (observed <= 2.1: it propagates the 4th-order solution, the estimate is 3rd order).
constexpr double kRodas4GlobalErrorFactor = 20.0;
// DOP853 (observed <= 1.5: it propagates the 8th-order solution; its estimate is of order 5).
constexpr double kDop853GlobalErrorFactor = 20.0;
// RADAU5 (observed <= 0.65: its error test reads radau5.f's transformed tolerance 0.1 rtol^(2/3),
// 46x rtol at rtol 1e-8, but its 3rd-order estimate of a 5th-order solution is conservative).
constexpr double kRadau5GlobalErrorFactor = 20.0;
// RK4 at h = 1e-3 on systems with rates <= 2 1/s is accurate to ~3e-12; allow 1e-9.
constexpr double kRk4Error = 1e-9;

double global_error_factor(IntegratorKind kind) {
  switch (kind) {
    case IntegratorKind::kCvodeBdf:
      return kCvodeGlobalErrorFactor;
    case IntegratorKind::kRodas4:
      return kRodas4GlobalErrorFactor;
    case IntegratorKind::kDop853:
      return kDop853GlobalErrorFactor;
    case IntegratorKind::kRadau5:
      return kRadau5GlobalErrorFactor;
    default:
      return kDopri5GlobalErrorFactor;
  }
}

double allowed_error(IntegratorKind kind) {
  return kind == IntegratorKind::kRk4 ? kRk4Error : global_error_factor(kind) * kRtol;
}

class IntegratorTest : public ::testing::TestWithParam<IntegratorKind> {
 protected:
  IntegratorOptions options() const { return make_options(kRtol, kAtol, kRk4Step); }
  std::unique_ptr<Integrator> make() const { return make_integrator(GetParam(), options()); }
};

// ---------------------------------------------------------------------------------------------
// Accuracy against closed forms
// ---------------------------------------------------------------------------------------------

TEST_P(IntegratorTest, ExponentialDecayMatchesClosedForm) {
  ExponentialDecay system(2.0);
  const VectorXd x0 = VectorXd::Constant(1, 1.0);
  constexpr double kEnd = 3.0;
  const RunResult run = solve(GetParam(), options(), system, x0, kEnd);
  ASSERT_EQ(run.status, StepStatus::kOk);
  EXPECT_EQ(run.t, kEnd);
  // Relative: x(3) = e^-6 ~ 2.5e-3 is well above atol.
  const double relative_error =
      max_abs_error(run.x, system.exact(kEnd, x0)) / system.exact(kEnd, x0)[0];
  std::printf("[ decay    ] %s: relative error %.2e (allowed %.0e)\n", to_string(GetParam()).data(),
              relative_error, allowed_error(GetParam()));
  EXPECT_LT(relative_error, allowed_error(GetParam()));
}

TEST_P(IntegratorTest, HarmonicOscillatorMatchesClosedForm) {
  HarmonicOscillator system(2.0);
  const VectorXd x0 = Vector2d(1.0, 0.5);
  constexpr double kEnd = 5.0;  // ~1.6 periods
  const RunResult run = solve(GetParam(), options(), system, x0, kEnd);
  ASSERT_EQ(run.status, StepStatus::kOk);
  EXPECT_EQ(run.t, kEnd);
  const double error = max_abs_error(run.x, system.exact(kEnd, x0));
  std::printf("[ harmonic ] %s: error %.2e (allowed %.0e)\n", to_string(GetParam()).data(), error,
              allowed_error(GetParam()));
  EXPECT_LT(error, allowed_error(GetParam()));
}

TEST_P(IntegratorTest, RandomLinearSystemMatchesMatrixExponential) {
  unsigned seed = 20240611u;
  if (const char* text = std::getenv("CRANELAB_TEST_SEED"))
    seed = static_cast<unsigned>(std::strtoul(text, nullptr, 10));
  std::printf("[ seed     ] CRANELAB_TEST_SEED=%u\n", seed);
  RecordProperty("seed", static_cast<int>(seed));
  std::mt19937 generator(seed);
  std::uniform_real_distribution<double> damping(-0.5, 0.0), frequency(0.5, 2.0),
      initial(-1.0, 1.0);
  constexpr int kCases = 5;
  constexpr double kEnd = 4.0;
  double largest = 0.0;
  for (int i = 0; i < kCases; ++i) {
    DampedRotation system(damping(generator), frequency(generator));
    const VectorXd x0 = Vector2d(initial(generator), initial(generator));
    const RunResult run = solve(GetParam(), options(), system, x0, kEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    // |x| <= sqrt(2): the absolute error bound is the relative one at order-one amplitude.
    const double error = max_abs_error(run.x, system.exact(kEnd, x0));
    EXPECT_LT(error, allowed_error(GetParam())) << "case " << i;
    largest = std::max(largest, error);
  }
  std::printf("[ linear   ] %s: largest error %.2e (allowed %.0e)\n", to_string(GetParam()).data(),
              largest, allowed_error(GetParam()));
}

// ---------------------------------------------------------------------------------------------
// Stop times, restarts, dense output
// ---------------------------------------------------------------------------------------------

TEST_P(IntegratorTest, LandsExactlyOnEveryStopTime) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  auto integrator = make();
  integrator->initialize(system, 0.0, x0);
  // Irregular, not representable on any step grid, one of them very close to its predecessor.
  const std::vector<double> stops = {0.1, 0.37, 1.0 / 3.0, 1.0 / 3.0 + 1e-13, std::numbers::pi,
                                     4.0};
  double previous = 0.0;
  for (double stop : stops) {
    if (stop <= previous) continue;
    while (integrator->time() < stop) {
      ASSERT_EQ(integrator->step(stop), StepStatus::kOk);
      ASSERT_LE(integrator->time(), stop);  // never past t_stop
    }
    EXPECT_EQ(integrator->time(), stop);
    EXPECT_LT(max_abs_error(integrator->state(), system.exact(stop, x0)),
              allowed_error(GetParam()));
    previous = stop;
  }
  // Stepping to the current time is a no-op; stepping backwards is a caller error.
  EXPECT_EQ(integrator->step(integrator->time()), StepStatus::kOk);
  EXPECT_EQ(integrator->time(), 4.0);
  EXPECT_THROW(integrator->step(3.0), std::invalid_argument);
  EXPECT_THROW(integrator->step(std::numeric_limits<double>::infinity()), std::invalid_argument);
}

TEST_P(IntegratorTest, StepsRespectTheirLimit) {
  HarmonicOscillator system(1.0);
  IntegratorOptions limited = options();
  constexpr double kMaxStep = 0.05;  // far below the ~0.3 s steps DOPRI5 and CVODE take here
  limited.max_step = kMaxStep;
  limited.fixed_step = kMaxStep;
  auto integrator = make_integrator(GetParam(), limited);
  integrator->initialize(system, 0.0, Vector2d(1.0, 0.0));
  // Roundoff allowance for landing on t_stop instead of leaving a sliver step.
  constexpr double kLandingSlack = 1e-6;
  double longest = 0.0;
  for (double stop : {0.5, 1.0 / 3.0 + 1.0, 10.0}) {
    while (integrator->time() < stop) {
      ASSERT_EQ(integrator->step(stop), StepStatus::kOk);
      longest = std::max(longest, integrator->time() - integrator->previous_time());
    }
  }
  EXPECT_LE(longest, kMaxStep * (1.0 + kLandingSlack));
  EXPECT_GT(longest, 0.5 * kMaxStep);  // the limit was the binding constraint, not something else
}

TEST_P(IntegratorTest, ReinitializeAtDiscontinuityContinuesCorrectly) {
  SwitchedInput system;
  const VectorXd x0 = VectorXd::Constant(1, 2.0);
  auto integrator = make();
  integrator->initialize(system, 0.0, x0);
  constexpr double kSwitch = 1.0, kEnd = 3.0;
  RunResult first = integrate(*integrator, kSwitch);
  ASSERT_EQ(first.status, StepStatus::kOk);
  EXPECT_EQ(first.t, kSwitch);
  const double x_switch = 2.0 * std::exp(-kSwitch);
  EXPECT_LT(std::abs(first.x[0] - x_switch), allowed_error(GetParam()));

  system.u = 1.0;
  integrator->reinitialize(kSwitch, integrator->state());
  const IntegratorStats restarted =
      integrator->stats();  // cumulative: nothing is lost in a restart
  EXPECT_EQ(restarted.steps, first.stats.steps);
  EXPECT_EQ(restarted.rejected_steps, first.stats.rejected_steps);
  EXPECT_EQ(restarted.jacobian_evaluations, first.stats.jacobian_evaluations);
  EXPECT_GE(restarted.rhs_evaluations, first.stats.rhs_evaluations);
  EXPECT_EQ(integrator->time(), kSwitch);
  EXPECT_EQ(integrator->previous_time(), kSwitch);
  VectorXd x(1);
  integrator->interpolate(kSwitch, x);
  EXPECT_EQ(x[0], first.x[0]);

  const RunResult second = integrate(*integrator, kEnd);
  ASSERT_EQ(second.status, StepStatus::kOk);
  EXPECT_EQ(second.t, kEnd);
  const double exact = 1.0 + (x_switch - 1.0) * std::exp(-(kEnd - kSwitch));
  EXPECT_LT(std::abs(second.x[0] - exact), allowed_error(GetParam()));
  EXPECT_GT(second.stats.steps, restarted.steps);
  EXPECT_GT(second.stats.rhs_evaluations, restarted.rhs_evaluations);
  EXPECT_GE(second.stats.jacobian_evaluations, restarted.jacobian_evaluations);
}

TEST_P(IntegratorTest, DenseOutputMatchesClosedForm) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kRk4DenseStep = 1e-2;  // 1000 steps are enough; RK4 global error ~1e-9 at t = 10
  auto integrator = make_integrator(GetParam(), make_options(kRtol, kAtol, kRk4DenseStep));
  integrator->initialize(system, 0.0, x0);
  constexpr double kEnd = 10.0;
  constexpr int kPointsPerStep = 7;
  double max_grid_error = 0.0, max_dense_error = 0.0;
  VectorXd x(2);
  while (integrator->time() < kEnd) {
    ASSERT_EQ(integrator->step(kEnd), StepStatus::kOk);
    const double t0 = integrator->previous_time(), t1 = integrator->time();
    max_grid_error =
        std::max(max_grid_error, max_abs_error(integrator->state(), system.exact(t1, x0)));
    for (int i = 0; i <= kPointsPerStep + 1; ++i) {
      const double t = t0 + (t1 - t0) * i / (kPointsPerStep + 1);
      integrator->interpolate(t, x);
      max_dense_error = std::max(max_dense_error, max_abs_error(x, system.exact(t, x0)));
    }
    integrator->interpolate(t1, x);
    // The interpolant passes through the step end: only the roundoff of its evaluation, a few
    // ulps of |x| ~ 1.
    constexpr double kEndpointRoundoff = 1e-14;
    EXPECT_LT(max_abs_error(x, integrator->state()), kEndpointRoundoff);
  }
  std::printf("[ dense    ] %s: max error at step ends %.2e, inside steps %.2e\n",
              to_string(GetParam()).data(), max_grid_error, max_dense_error);
  // Inside a step the dense output adds its own local error to the global error at the ends.
  // DOPRI5's 4th-order extension and CVODE's Nordsieck interpolant have local errors of the order
  // the controller allows per step (~rtol |x|); 10 covers their larger error constants. RK4's
  // Hermite cubic adds ~h^4 / 384 ~ 3e-11 here, far below kRk4Error.
  constexpr double kDenseLocalFactor = 10.0;
  const double local = GetParam() == IntegratorKind::kRk4 ? kRk4Error : kDenseLocalFactor * kRtol;
  EXPECT_LT(max_dense_error, max_grid_error + local);

  // Outside the last step there is no dense output: NaN makes misuse visible.
  integrator->interpolate(integrator->previous_time() - 1.0, x);
  EXPECT_TRUE(x.array().isNaN().all());
}

// ---------------------------------------------------------------------------------------------
// Failure statuses
// ---------------------------------------------------------------------------------------------

TEST_P(IntegratorTest, BlowUpInFiniteTimeIsReportedNotCrashed) {
  QuadraticBlowUp system;
  const VectorXd x0 = VectorXd::Constant(1, 1.0);
  const RunResult run = solve(GetParam(), options(), system, x0, 2.0);
  std::printf("[ blow-up  ] %s: status %d at t = %.15f, x = %.3e, %ld steps\n",
              to_string(GetParam()).data(), static_cast<int>(run.status), run.t, run.x[0],
              run.stats.steps);
  EXPECT_NE(run.status, StepStatus::kOk);
  // The adaptive methods follow 1/(1 - t) until the step collapses next to the numerical
  // solution's own singularity. That one is displaced from t = 1 by sum(local relative error *
  // (1 - t_n)) ~ rtol / (h_n / (1 - t_n)) ~ 1e-8 / 1e-2 = 1e-6; the window is 10 times that.
  // RK4 at fixed h overflows within a few steps of the singularity.
  constexpr double kAdaptiveWindow = 1e-5;
  constexpr double kRk4Window = 10.0 * kRk4Step;
  const double window = GetParam() == IntegratorKind::kRk4 ? kRk4Window : kAdaptiveWindow;
  EXPECT_NEAR(run.t, 1.0, window);
  EXPECT_TRUE(run.x.allFinite());  // time() and state() stay at the last good step
}

TEST_P(IntegratorTest, NonFiniteDerivativeIsReported) {
  constexpr double kNanTime = 0.5;
  NanAfter system(kNanTime);
  const VectorXd x0 = VectorXd::Constant(1, 1.0);
  const RunResult run = solve(GetParam(), options(), system, x0, 1.0);
  std::printf("[ nan      ] %s: status %d at t = %.15f\n", to_string(GetParam()).data(),
              static_cast<int>(run.status), run.t);
  EXPECT_NE(run.status, StepStatus::kOk);
  EXPECT_LE(run.t, kNanTime);
  // Got close to the wall before giving up: RK4 reaches it on its grid, the adaptive methods
  // approach it until the shrinking step collapses.
  constexpr double kApproach = 10.0 * kRk4Step;
  EXPECT_GT(run.t, kNanTime - kApproach);
  EXPECT_TRUE(run.x.allFinite());
  if (GetParam() != IntegratorKind::kCvodeBdf) {
    EXPECT_EQ(run.status, StepStatus::kNonFinite);
  }
}

TEST_P(IntegratorTest, NonFiniteInitialStateIsReported) {
  ExponentialDecay system(1.0);
  const VectorXd x0 = VectorXd::Constant(1, std::numeric_limits<double>::quiet_NaN());
  const RunResult run = solve(GetParam(), options(), system, x0, 1.0);
  EXPECT_EQ(run.status, StepStatus::kNonFinite);
  EXPECT_EQ(run.t, 0.0);
}

TEST_P(IntegratorTest, MaxStepsIsReported) {
  HarmonicOscillator system(1.0);
  IntegratorOptions limited = options();
  limited.max_steps = 5;
  const RunResult run = solve(GetParam(), limited, system, Vector2d(1.0, 0.0), 100.0);
  EXPECT_EQ(run.status, StepStatus::kTooManySteps);
  EXPECT_EQ(run.stats.steps, 5);
}

TEST_P(IntegratorTest, ExceptionFromSystemPropagates) {
  ThrowingSystem system;
  auto integrator = make();
  integrator->initialize(system, 0.0, VectorXd::Zero(1));
  EXPECT_THROW(integrate(*integrator, 1.0), std::runtime_error);
}

TEST_P(IntegratorTest, ReportsItsProperties) {
  auto integrator = make();
  EXPECT_EQ(integrator->name(), to_string(GetParam()));
  EXPECT_EQ(integrator->controls_error(), GetParam() != IntegratorKind::kRk4);
  const int expected_order = GetParam() == IntegratorKind::kRk4      ? 4
                             : GetParam() == IntegratorKind::kRodas4 ? 4
                             : GetParam() == IntegratorKind::kDopri5 ? 5
                             : GetParam() == IntegratorKind::kDop853 ? 8
                             : GetParam() == IntegratorKind::kRadau5 ? 5
                                                                     : options().cvode_max_order;
  EXPECT_EQ(integrator->order(), expected_order);
}

// ---------------------------------------------------------------------------------------------
// No allocation in the step loop
// ---------------------------------------------------------------------------------------------

TEST(AllocationCounter, SeesAllocations) {
  AllocationCount count;
  VectorXd v(100);
  v.setZero();
  auto* p = new int(3);
  delete p;
  EXPECT_GE(count.stop(), 2);  // the counter is not vacuous
}

// The simulation loop: step, dense output and restarts at discontinuities.
TEST_P(IntegratorTest, StepInterpolateAndReinitializeDoNotAllocate) {
  HarmonicOscillator system(1.0);
  auto integrator = make();
  integrator->initialize(system, 0.0, Vector2d(1.0, 0.0));
  VectorXd x(2);
  constexpr double kEnd = 20.0;
  constexpr double kStops[] = {0.5, 3.0, 7.25,
                               kEnd};  // landings on stop times, each followed by a restart
  // CVODE's first step after initialize() clones the Jacobian matrix for its own bookkeeping
  // (cvLsInitialize: 5 mallocs, once), so every integrator is measured from its second step on.
  AllocationCount first_step_count;
  ASSERT_EQ(integrator->step(kStops[0]), StepStatus::kOk);
  const long first_step = first_step_count.stop();
  // CVODE's dense difference-quotient Jacobian (cvLsDenseDQJac) clones an empty N_Vector on each
  // evaluation: 3 mallocs every time it refreshes the Jacobian. Counted per step to attribute them.
  constexpr long kMallocsPerDqJacobian = 3;
  long total = 0, in_steps_without_jacobian = 0;
  const long jacobians_at_start = integrator->stats().jacobian_evaluations;
  for (double stop : kStops) {
    while (integrator->time() < stop) {
      const long jacobians_before = integrator->stats().jacobian_evaluations;
      AllocationCount count;
      const StepStatus status = integrator->step(stop);
      integrator->interpolate(0.5 * (integrator->previous_time() + integrator->time()), x);
      if (integrator->time() == stop)
        integrator->reinitialize(integrator->time(), integrator->state());
      const long allocations = count.stop();
      ASSERT_EQ(status, StepStatus::kOk);
      total += allocations;
      if (integrator->stats().jacobian_evaluations == jacobians_before)
        in_steps_without_jacobian += allocations;
    }
  }
  EXPECT_EQ(integrator->time(), kEnd);
  const IntegratorStats stats = integrator->stats();
  const long jacobians = stats.jacobian_evaluations - jacobians_at_start;
  std::printf(
      "[ alloc    ] %s: first step %ld mallocs; then %ld mallocs in %ld steps with %ld Jacobian "
      "evaluations\n",
      to_string(GetParam()).data(), first_step, total, stats.steps - 1, jacobians);
  EXPECT_EQ(in_steps_without_jacobian, 0);
  EXPECT_LE(total, kMallocsPerDqJacobian * jacobians);
  if (GetParam() != IntegratorKind::kCvodeBdf) {
    EXPECT_EQ(first_step, 0);
    EXPECT_EQ(total, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(AllKinds, IntegratorTest,
                         ::testing::Values(IntegratorKind::kRk4, IntegratorKind::kDopri5,
                                           IntegratorKind::kCvodeBdf, IntegratorKind::kRodas4,
                                           IntegratorKind::kDop853, IntegratorKind::kRadau5),
                         [](const ::testing::TestParamInfo<IntegratorKind>& info) {
                           return label(info.param);
                         });

// ---------------------------------------------------------------------------------------------
// Orders of convergence
// ---------------------------------------------------------------------------------------------

// The log-log slope of error against step size over three halvings (or tolerance over six decades)
// is within 0.3 of the theoretical value: the remaining higher-order terms move a four-point
// fit by less than that in the asymptotic range chosen below.
constexpr double kSlopeTolerance = 0.3;

TEST(IntegratorConvergence, Rk4IsFourthOrder) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kEnd = 8.0;  // a multiple of every step below: no shortened last step
  std::vector<double> steps, errors;
  for (double h : {1.0 / 8, 1.0 / 16, 1.0 / 32, 1.0 / 64}) {
    const RunResult run =
        solve(IntegratorKind::kRk4, make_options(kRtol, kAtol, h), system, x0, kEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    EXPECT_EQ(run.stats.steps, static_cast<long>(std::lround(kEnd / h)));
    steps.push_back(h);
    errors.push_back(max_abs_error(run.x, system.exact(kEnd, x0)));
  }
  const double slope = log_log_slope(steps, errors);
  std::printf("[ order    ] rk4: slope %.3f (errors %.2e .. %.2e)\n", slope, errors.front(),
              errors.back());
  EXPECT_NEAR(slope, 4.0, kSlopeTolerance);
}

// The Hermite cubic is a continuous extension of order 3: local error O(h^4). Its interior error
// adds to RK4's O(h^4) global error, so the measured dense-output slope is 4 as well.
TEST(IntegratorConvergence, Rk4HermiteDenseOutputIsOrderFourGlobally) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kEnd = 8.0;
  std::vector<double> steps, errors;
  VectorXd x(2);
  for (double h : {1.0 / 8, 1.0 / 16, 1.0 / 32, 1.0 / 64}) {
    auto integrator = make_integrator(IntegratorKind::kRk4, make_options(kRtol, kAtol, h));
    integrator->initialize(system, 0.0, x0);
    double max_error = 0.0;
    while (integrator->time() < kEnd) {
      ASSERT_EQ(integrator->step(kEnd), StepStatus::kOk);
      for (double s : {0.25, 0.5, 0.75}) {
        const double t = integrator->previous_time() + s * h;
        integrator->interpolate(t, x);
        max_error = std::max(max_error, max_abs_error(x, system.exact(t, x0)));
      }
    }
    steps.push_back(h);
    errors.push_back(max_error);
  }
  const double slope = log_log_slope(steps, errors);
  std::printf("[ order    ] rk4 Hermite dense output: slope %.3f\n", slope);
  EXPECT_NEAR(slope, 4.0, kSlopeTolerance);
}

// DOPRI5 forced to fixed steps through the public options: initial_step = max_step = h and an
// atol so large that every step passes the error test. Checks the propagated 5th-order solution.
TEST(IntegratorConvergence, Dopri5IsFifthOrderAtFixedSteps) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kEnd = 8.0;
  constexpr double kAcceptEverything = 1e6;  // error norm ~ |err| / 1e6 << 1 for |x| ~ 1
  std::vector<double> steps, errors;
  for (double h : {1.0 / 4, 1.0 / 8, 1.0 / 16, 1.0 / 32}) {
    IntegratorOptions options = make_options(0.5, kAcceptEverything);
    options.initial_step = h;
    options.max_step = h;
    const RunResult run = solve(IntegratorKind::kDopri5, options, system, x0, kEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    EXPECT_EQ(run.stats.steps, static_cast<long>(std::lround(kEnd / h)));
    EXPECT_EQ(run.stats.rejected_steps, 0);
    steps.push_back(h);
    errors.push_back(max_abs_error(run.x, system.exact(kEnd, x0)));
  }
  const double slope = log_log_slope(steps, errors);
  std::printf("[ order    ] dopri5 fixed step: slope %.3f (errors %.2e .. %.2e)\n", slope,
              errors.front(), errors.back());
  EXPECT_NEAR(slope, 5.0, kSlopeTolerance);
}

// With error-per-step control, h ~ tol^(1/5) and the 5th-order local error ~ h^6, so the global
// error ~ (1/h) h^6 ~ tol: DOPRI5 is tolerance proportional, slope 1.
TEST(IntegratorConvergence, Dopri5ErrorIsProportionalToTolerance) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kEnd = 10.0;
  std::vector<double> tolerances, errors;
  for (double rtol : {1e-4, 1e-6, 1e-8, 1e-10}) {
    const RunResult run =
        solve(IntegratorKind::kDopri5, make_options(rtol, rtol * 1e-2), system, x0, kEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    tolerances.push_back(rtol);
    errors.push_back(max_abs_error(run.x, system.exact(kEnd, x0)));
  }
  const double slope = log_log_slope(tolerances, errors);
  std::printf("[ order    ] dopri5 error vs rtol: slope %.3f (errors %.2e .. %.2e)\n", slope,
              errors.front(), errors.back());
  EXPECT_NEAR(slope, 1.0, kSlopeTolerance);
}

// CVODE is not tolerance proportional in a clean way (variable order); check the error falls
// with every hundredfold tightening of rtol.
TEST(IntegratorConvergence, CvodeErrorFallsWithTolerance) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kEnd = 10.0;
  double previous_error = std::numeric_limits<double>::infinity();
  for (double rtol : {1e-4, 1e-6, 1e-8, 1e-10}) {
    const RunResult run =
        solve(IntegratorKind::kCvodeBdf, make_options(rtol, rtol * 1e-2), system, x0, kEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    const double error = max_abs_error(run.x, system.exact(kEnd, x0));
    std::printf("[ order    ] cvode rtol %.0e: error %.2e in %ld steps\n", rtol, error,
                run.stats.steps);
    EXPECT_LT(error, previous_error);
    previous_error = error;
  }
}

// RK4 is exact for x' = p(t) with deg p <= 3 (it is Simpson's rule), DOPRI5 for deg p <= 4.
TEST(IntegratorConvergence, ExactForPolynomialsUpToTheOrder) {
  constexpr double kEnd = 2.0;
  // Roundoff of ~16 to 100 steps on values ~ 2^5 / 5 ~ 6.
  constexpr double kRoundoff = 1e-12;
  {
    Monomial system(3);
    const RunResult run = solve(IntegratorKind::kRk4, make_options(kRtol, kAtol, 0.125), system,
                                VectorXd::Zero(1), kEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    EXPECT_NEAR(run.x[0], std::pow(kEnd, 4) / 4.0, kRoundoff);
  }
  {
    Monomial system(4);
    const RunResult run =
        solve(IntegratorKind::kDopri5, make_options(kRtol, kAtol), system, VectorXd::Zero(1), kEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    EXPECT_NEAR(run.x[0], std::pow(kEnd, 5) / 5.0, kRoundoff);
  }
}

// ---------------------------------------------------------------------------------------------
// Comparisons between the integrators
// ---------------------------------------------------------------------------------------------

TEST(IntegratorComparison, StiffSystemCvodeTakesFarFewerSteps) {
  StiffLinear system;
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kEnd = 2.0;
  constexpr double kStiffRtol = 1e-6, kStiffAtol = 1e-8;
  const RunResult dopri5 =
      solve(IntegratorKind::kDopri5, make_options(kStiffRtol, kStiffAtol), system, x0, kEnd);
  const RunResult cvode =
      solve(IntegratorKind::kCvodeBdf, make_options(kStiffRtol, kStiffAtol), system, x0, kEnd);
  ASSERT_EQ(dopri5.status, StepStatus::kOk);
  ASSERT_EQ(cvode.status, StepStatus::kOk);
  std::printf(
      "[ stiff    ] dopri5: %ld steps (%ld rejected, %ld f), cvode: %ld steps (%ld rejected, %ld "
      "f, %ld J)\n",
      dopri5.stats.steps, dopri5.stats.rejected_steps, dopri5.stats.rhs_evaluations,
      cvode.stats.steps, cvode.stats.rejected_steps, cvode.stats.rhs_evaluations,
      cvode.stats.jacobian_evaluations);
  // DOPRI5 is held to h <~ 3.3 / 1e4 by stability over 2 s (~6000 steps); BDF follows the slow
  // mode with O(100) steps. A factor of 20 is far inside that gap.
  constexpr double kStepRatio = 20.0;
  EXPECT_LT(kStepRatio * static_cast<double>(cvode.stats.steps),
            static_cast<double>(dopri5.stats.steps));
  // Both are accurate: x(2) ~ e^-2 / 2 ~ 0.07 in each component.
  const VectorXd exact = system.exact(kEnd, x0);
  const double scale = kStiffRtol * exact.cwiseAbs().maxCoeff();
  std::printf("[ stiff    ] global error / (rtol |x|): dopri5 %.2f, cvode %.2f\n",
              max_abs_error(dopri5.x, exact) / scale, max_abs_error(cvode.x, exact) / scale);
  EXPECT_LT(max_abs_error(dopri5.x, exact), kDopri5GlobalErrorFactor * scale);
  EXPECT_LT(max_abs_error(cvode.x, exact), kCvodeGlobalErrorFactor * scale);
}

// x' = -k (x - cos t) - sin t (x = cos t from x(0) = 1, stiff for k = 1e3) and nq quadratures
// y_j' = c_j x (y_j = c_j sin t) that may be declared as such (OdeSystem::is_quadrature).
class StiffWithQuadratures final : public OdeSystem {
 public:
  StiffWithQuadratures(int quadratures, bool declare) : nq_(quadratures), declare_(declare) {}
  int dimension() const override { return 1 + nq_; }
  bool is_quadrature(int i) const override { return declare_ && i > 0; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    ++evaluations;
    xdot[0] = -kStiffness * (x[0] - std::cos(t)) - std::sin(t);
    for (int j = 1; j <= nq_; ++j) xdot[j] = weight(j) * x[0];
  }
  VectorXd exact(double t) const {
    VectorXd x(1 + nq_);
    x[0] = std::cos(t);
    for (int j = 1; j <= nq_; ++j) x[j] = weight(j) * std::sin(t);
    return x;
  }
  static double weight(int j) { return 1.0 + 0.25 * j; }
  long evaluations = 0;

 private:
  static constexpr double kStiffness = 1e3;
  int nq_;
  bool declare_;
};

// CVODE integrates declared quadratures with CVODES' quadrature module, outside the Newton system:
// the same answers (states, quadratures, dense output) as with them in the state, to the same
// accuracy, and every Jacobian costs one difference quotient instead of 1 + nq.
TEST(IntegratorComparison, CvodeIntegratesDeclaredQuadraturesOutsideItsNewtonSystem) {
  constexpr int kQuadratures = 200;
  constexpr double kEnd = 10.0, kQuadRtol = 1e-8, kQuadAtol = 1e-10;
  struct Outcome {
    IntegratorStats stats;
    long evaluations;
    double error, dense_error;
  };
  auto run = [&](bool declare) {
    StiffWithQuadratures system(kQuadratures, declare);
    auto integrator = make_integrator(IntegratorKind::kCvodeBdf, make_options(kQuadRtol, kQuadAtol));
    integrator->initialize(system, 0.0, system.exact(0.0));
    VectorXd mid(system.dimension());
    double dense_error = 0.0;
    for (double t_stop : {0.37, 2.0 / 3.0, kEnd}) {  // lands exactly on each stop time
      while (integrator->time() < t_stop) {
        if (integrator->step(t_stop) != StepStatus::kOk) {
          ADD_FAILURE() << "step failed at t = " << integrator->time();
          break;
        }
        const double tm = 0.5 * (integrator->previous_time() + integrator->time());
        integrator->interpolate(tm, mid);
        dense_error = std::max(dense_error, max_abs_error(mid, system.exact(tm)));
      }
      EXPECT_EQ(integrator->time(), t_stop);
    }
    return Outcome{integrator->stats(), system.evaluations,
                   max_abs_error(integrator->state(), system.exact(kEnd)), dense_error};
  };
  const Outcome in_state = run(false), declared = run(true);
  std::printf(
      "[ quadrature] cvode, %d quadratures in the state: %ld steps, %ld J, %ld f, error %.2e "
      "(dense %.2e); declared: %ld steps, %ld J, %ld f, error %.2e (dense %.2e)\n",
      kQuadratures, in_state.stats.steps, in_state.stats.jacobian_evaluations,
      in_state.evaluations, in_state.error, in_state.dense_error, declared.stats.steps,
      declared.stats.jacobian_evaluations, declared.evaluations, declared.error,
      declared.dense_error);
  // Every system call is counted in the statistics, including the quadratures' rates.
  EXPECT_EQ(in_state.stats.rhs_evaluations, in_state.evaluations);
  EXPECT_EQ(declared.stats.rhs_evaluations, declared.evaluations);
  // Equally accurate, states, quadratures (values up to 51) and dense output alike.
  const double allowed = kCvodeGlobalErrorFactor * kQuadRtol * StiffWithQuadratures::weight(kQuadratures);
  for (const Outcome* o : {&in_state, &declared}) {
    EXPECT_LT(o->error, allowed);
    EXPECT_LT(o->dense_error, allowed);
  }
  // Outside the Newton system: a difference-quotient Jacobian of the in-state run costs 1 + nq
  // calls, of the declared run 1, while the declared run's Newton iterations and quadrature rates
  // cost about 2 calls per step (~500 here), far below the nq J / 2 (~500 for J = 5) of
  // Jacobian columns it saves at nq = 200.
  ASSERT_GT(in_state.stats.jacobian_evaluations, 0);
  EXPECT_GE(in_state.evaluations, (1 + kQuadratures) * in_state.stats.jacobian_evaluations);
  EXPECT_LT(declared.evaluations,
            in_state.evaluations - kQuadratures * in_state.stats.jacobian_evaluations / 2);
}

// derivative_at_end(), where an integrator offers it, is f(time(), state()) to the bit: the
// simulator checks the model's validity at each step's end with it instead of evaluating f again.
// Each method has it at hand after (nearly) every step; CVODE from its quadratures' evaluation,
// except after a landing on a stop time that it interpolated to.
TEST(IntegratorComparison, DerivativeAtEndIsTheSystemsRatesAtTheStepsEnd) {
  for (const IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5,
                                    IntegratorKind::kCvodeBdf, IntegratorKind::kRodas4,
                                    IntegratorKind::kDop853, IntegratorKind::kRadau5}) {
    StiffWithQuadratures system(3, true);
    auto integrator = make_integrator(kind, make_options(1e-7, 1e-9, 1e-4));
    integrator->initialize(system, 0.0, system.exact(0.0));
    VectorXd f(system.dimension());
    long steps = 0, offered = 0;
    for (double t_stop : {0.37, 2.0 / 3.0, 2.0}) {
      while (integrator->time() < t_stop) {
        ASSERT_EQ(integrator->step(t_stop), StepStatus::kOk) << label(kind);
        ++steps;
        const VectorXd* rates = integrator->derivative_at_end();
        if (rates == nullptr) continue;
        ++offered;
        system.derivatives(integrator->time(), integrator->state(), f);
        ASSERT_EQ(rates->size(), f.size());
        EXPECT_TRUE((rates->array() == f.array()).all())
            << label(kind) << " at t = " << integrator->time() << ": " << rates->transpose()
            << " against f = " << f.transpose();
      }
      integrator->reinitialize(integrator->time(), integrator->state());
      // After a restart: nothing, or the rates at the restart state.
      if (const VectorXd* rates = integrator->derivative_at_end(); rates != nullptr) {
        system.derivatives(integrator->time(), integrator->state(), f);
        EXPECT_TRUE((rates->array() == f.array()).all()) << label(kind) << " after a restart";
      }
    }
    std::printf("[ rates end] %s: offered after %ld of %ld steps\n", label(kind).c_str(), offered,
                steps);
    EXPECT_GE(offered, steps - 3) << label(kind);  // all but the landings, at most
  }
}

// IntegratorOptions::quadrature_error_control. Off (the default), a declared quadrature does not
// enter the error test: however rough its integrand, the steps, and the states to the bit, are
// those of the system without it, and a smooth integral is still integrated to about rtol by the
// same formula. On, the rough integrand chooses the step. x' = -x, Q1' = 1e4 sin(200 t) x (rough),
// Q2' = x^2, Q2 = (1 - exp(-2 t)) / 2.
TEST(IntegratorComparison, QuadraturesLeftOutOfTheErrorTestDoNotChooseTheStep) {
  class Decay final : public OdeSystem {
   public:
    explicit Decay(bool with_quadratures) : with_(with_quadratures) {}
    int dimension() const override { return with_ ? 3 : 1; }
    bool is_quadrature(int i) const override { return i > 0; }
    void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                     Eigen::Ref<VectorXd> xdot) override {
      xdot[0] = -x[0];
      if (!with_) return;
      xdot[1] = 1e4 * std::sin(200.0 * t) * x[0];
      xdot[2] = x[0] * x[0];
    }

   private:
    bool with_;
  };
  constexpr double kEnd = 3.0;
  const double q2_exact = 0.5 * (1.0 - std::exp(-2.0 * kEnd));
  for (const IntegratorKind kind : {IntegratorKind::kDopri5, IntegratorKind::kDop853,
                                    IntegratorKind::kRodas4, IntegratorKind::kCvodeBdf,
                                    IntegratorKind::kArkodeDirk, IntegratorKind::kRadau5}) {
    IntegratorOptions o = make_options(1e-8, 1e-10);
    Decay plain(false), with(true);
    const RunResult alone = solve(kind, o, plain, VectorXd::Ones(1), kEnd);
    VectorXd x0 = VectorXd::Zero(3);
    x0[0] = 1.0;
    const RunResult off = solve(kind, o, with, x0, kEnd);
    o.quadrature_error_control = true;
    const RunResult on = solve(kind, o, with, x0, kEnd);
    std::printf("[ quad err ] %s: %ld steps alone, %ld with the quadratures left out, %ld with "
                "them controlled; Q2 error %.1e (left out), %.1e (controlled)\n",
                label(kind).c_str(), alone.stats.steps, off.stats.steps, on.stats.steps,
                std::abs(off.x[2] - q2_exact), std::abs(on.x[2] - q2_exact));
    for (const RunResult* r : {&alone, &off, &on}) ASSERT_EQ(r->status, StepStatus::kOk);
    EXPECT_EQ(off.stats.steps, alone.stats.steps) << label(kind);
    EXPECT_EQ(off.stats.rejected_steps, alone.stats.rejected_steps) << label(kind);
    if (kind == IntegratorKind::kArkodeDirk) {
      // ARKODE solves the quadratures in its Newton system: round-off of a 3 x 3 solve.
      EXPECT_NEAR(off.x[0], alone.x[0], 1e-14) << label(kind);
    } else {
      EXPECT_EQ(off.x[0], alone.x[0]) << label(kind);
    }
    // The tolerance each method's error test reads: radau5's is radau5.f's 0.1 rtol^(2/3) (46x
    // rtol here), and a quadrature out of its test gets the accuracy of steps chosen for x: 3.5x
    // that (Q2 decays twice as fast as x).
    const double tolerance =
        kind == IntegratorKind::kRadau5 ? 0.1 * std::pow(o.rtol, 2.0 / 3.0) : o.rtol;
    EXPECT_LT(std::abs(off.x[2] - q2_exact), 100.0 * tolerance) << label(kind);
    EXPECT_LT(std::abs(on.x[2] - q2_exact), 100.0 * tolerance) << label(kind);
    // Resolving 200 rad/s over 3 s to rtol 1e-8 takes many more steps than the decay alone.
    EXPECT_GT(on.stats.steps, 3 * alone.stats.steps) << label(kind);
    // A system of quadratures only keeps them under control (nothing else could choose the step):
    // Q' = cos(20 t), Q = sin(20 t) / 20.
    class OnlyQuadrature final : public OdeSystem {
     public:
      int dimension() const override { return 1; }
      bool is_quadrature(int) const override { return true; }
      void derivatives(double t, const Eigen::Ref<const VectorXd>&,
                       Eigen::Ref<VectorXd> xdot) override {
        xdot[0] = std::cos(20.0 * t);
      }
    } only;
    o.quadrature_error_control = false;
    const RunResult q = solve(kind, o, only, VectorXd::Zero(1), kEnd);
    ASSERT_EQ(q.status, StepStatus::kOk) << label(kind);
    EXPECT_LT(std::abs(q.x[0] - std::sin(20.0 * kEnd) / 20.0), 1e-6) << label(kind);
  }
}

// A quadrature's rate that turns non-finite ends the run as kNonFinite, as the state's would, also
// when CVODES integrates it outside the Newton system (its own failure flags).
TEST(IntegratorComparison, CvodeReportsANonFiniteQuadratureRate) {
  class NanQuadrature final : public OdeSystem {
   public:
    int dimension() const override { return 2; }
    bool is_quadrature(int i) const override { return i == 1; }
    void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                     Eigen::Ref<VectorXd> xdot) override {
      xdot[0] = -x[0];
      xdot[1] = t < 1.0 ? x[0] : std::numeric_limits<double>::quiet_NaN();
    }
  } system;
  auto integrator = make_integrator(IntegratorKind::kCvodeBdf, make_options(kRtol, kAtol));
  integrator->initialize(system, 0.0, Vector2d(1.0, 0.0));
  StepStatus status = StepStatus::kOk;
  while (status == StepStatus::kOk && integrator->time() < 2.0) status = integrator->step(2.0);
  EXPECT_EQ(status, StepStatus::kNonFinite);
  EXPECT_LT(integrator->time(), 1.0 + 1e-9);
  EXPECT_TRUE(integrator->state().allFinite());
}

TEST(IntegratorComparison, AgreeOnNonlinearPendulumAtTightTolerance) {
  Pendulum system;
  const VectorXd x0 = Vector2d(1.0, 0.0);  // 1 rad: well outside the linear range
  constexpr double kEnd = 10.0;            // ~5 periods
  const RunResult reference =
      solve(IntegratorKind::kDopri5, make_options(1e-13, 1e-15), system, x0, kEnd);
  ASSERT_EQ(reference.status, StepStatus::kOk);
  constexpr double kTightRtol = 1e-10, kTightAtol = 1e-12;
  // RK4 at h = 1e-3: error ~ (3.1 * 1e-3)^4 * 10 ~ 1e-9.
  const RunResult rk4 =
      solve(IntegratorKind::kRk4, make_options(kTightRtol, kTightAtol, 1e-3), system, x0, kEnd);
  const RunResult dopri5 =
      solve(IntegratorKind::kDopri5, make_options(kTightRtol, kTightAtol), system, x0, kEnd);
  const RunResult cvode =
      solve(IntegratorKind::kCvodeBdf, make_options(kTightRtol, kTightAtol), system, x0, kEnd);
  for (const RunResult* run : {&rk4, &dopri5, &cvode}) ASSERT_EQ(run->status, StepStatus::kOk);
  const double e_rk4 = max_abs_error(rk4.x, reference.x);
  const double e_dopri5 = max_abs_error(dopri5.x, reference.x);
  const double e_cvode = max_abs_error(cvode.x, reference.x);
  std::printf("[ pendulum ] vs dopri5(1e-13): rk4 %.2e, dopri5 %.2e, cvode %.2e\n", e_rk4, e_dopri5,
              e_cvode);
  // |x| ~ 3 (angular rate) and the phase error grows over the 5 periods: global errors of
  // 10 x rtol (DOPRI5) and 130 x rtol (CVODE) are observed; 1e-7 = 1000 x rtol keeps a margin of
  // ~8 over CVODE. For RK4 it is the estimate above with a margin of 100.
  constexpr double kAdaptiveAgreement = 1e-7;
  constexpr double kRk4Agreement = 1e-7;
  EXPECT_LT(e_dopri5, kAdaptiveAgreement);
  EXPECT_LT(e_cvode, kAdaptiveAgreement);
  EXPECT_LT(e_rk4, kRk4Agreement);
  EXPECT_LT(max_abs_error(dopri5.x, cvode.x), 2.0 * kAdaptiveAgreement);
}

TEST(IntegratorComparison, EnergyDriftOnHarmonicOscillator) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr int kPeriods = 100;
  const double end = kPeriods * 2.0 * std::numbers::pi;
  const double energy0 = system.energy(x0);
  constexpr double kTightRtol = 1e-10, kTightAtol = 1e-12;
  struct Entry {
    IntegratorKind kind;
    double drift;
    long steps;
  };
  std::vector<Entry> entries;
  for (IntegratorKind kind :
       {IntegratorKind::kRk4, IntegratorKind::kDopri5, IntegratorKind::kCvodeBdf}) {
    // RK4 at h = 0.02 (~31000 steps): |R(ih)|^2 = 1 - h^6 / 72 gives a drift of ~3e-8.
    const RunResult run = solve(kind, make_options(kTightRtol, kTightAtol, 0.02), system, x0, end);
    ASSERT_EQ(run.status, StepStatus::kOk);
    entries.push_back({kind, std::abs(system.energy(run.x) - energy0) / energy0, run.stats.steps});
  }
  std::sort(entries.begin(), entries.end(),
            [](const Entry& a, const Entry& b) { return a.drift < b.drift; });
  for (const Entry& e : entries) {
    std::printf("[ drift    ] %-6s relative energy drift over %d periods: %.2e (%ld steps)\n",
                to_string(e.kind).data(), kPeriods, e.drift, e.steps);
  }
  // None of the three is symplectic: each changes the energy by up to its local error per step,
  // and on this neutral system the local errors add up. The controllers keep them below
  // ~rtol |x| per step, so the relative drift is bounded by ~2 x steps x rtol (energy is
  // quadratic) = 2 x 25000 x 1e-10 = 5e-6 for the larger step count; 1e-5 adds a margin of 2.
  constexpr double kTightDriftBound = 1e-5;
  double drift_dopri5 = 0.0, drift_cvode = 0.0;
  for (const Entry& e : entries) {
    if (e.kind == IntegratorKind::kDopri5) drift_dopri5 = e.drift;
    if (e.kind == IntegratorKind::kCvodeBdf) drift_cvode = e.drift;
  }
  EXPECT_LT(drift_dopri5, kTightDriftBound);
  EXPECT_LT(drift_cvode, kTightDriftBound);
  // BDF damps oscillations (its stability region hugs the imaginary axis from the left), so at
  // equal tolerance it drifts more than the 5th-order explicit method.
  EXPECT_LT(drift_dopri5, drift_cvode);
}

// ---------------------------------------------------------------------------------------------
// Names and options
// ---------------------------------------------------------------------------------------------

TEST(IntegratorFactory, ParsesAndPrintsNames) {
  for (IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5,
                              IntegratorKind::kCvodeBdf, IntegratorKind::kRodas4,
                              IntegratorKind::kDop853, IntegratorKind::kRadau5}) {
    EXPECT_EQ(parse_integrator_kind(to_string(kind)), kind);
  }
  try {
    parse_integrator_kind("euler");
    FAIL() << "euler was accepted";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("euler"), std::string::npos) << message;
    EXPECT_NE(message.find("rk4, dopri5, cvode"), std::string::npos) << message;
  }
}

TEST(IntegratorFactory, RejectsBadOptionsNamingThem) {
  struct BadCase {
    const char* option;
    void (*spoil)(IntegratorOptions&);
  };
  const BadCase cases[] = {
      {"rtol", [](IntegratorOptions& o) { o.rtol = 0.0; }},
      {"rtol", [](IntegratorOptions& o) { o.rtol = 1.5; }},
      {"atol", [](IntegratorOptions& o) { o.atol = -1e-9; }},
      {"fixed_step", [](IntegratorOptions& o) { o.fixed_step = 0.0; }},
      {"initial_step", [](IntegratorOptions& o) { o.initial_step = -1.0; }},
      {"max_step",
       [](IntegratorOptions& o) { o.max_step = std::numeric_limits<double>::quiet_NaN(); }},
      {"min_step", [](IntegratorOptions& o) { o.min_step = 0.0; }},
      {"max_steps", [](IntegratorOptions& o) { o.max_steps = 0; }},
      {"cvode_max_order", [](IntegratorOptions& o) { o.cvode_max_order = 6; }},
      {"cvode_max_order", [](IntegratorOptions& o) { o.cvode_max_order = 0; }},
  };
  for (const BadCase& c : cases) {
    IntegratorOptions options;
    c.spoil(options);
    for (IntegratorKind kind : {IntegratorKind::kRk4, IntegratorKind::kDopri5,
                                IntegratorKind::kCvodeBdf, IntegratorKind::kRodas4,
                                IntegratorKind::kDop853, IntegratorKind::kRadau5}) {
      try {
        make_integrator(kind, options);
        ADD_FAILURE() << c.option << " accepted by " << to_string(kind);
      } catch (const std::invalid_argument& e) {
        const std::string message = e.what();
        EXPECT_NE(message.find(c.option), std::string::npos) << message;
        EXPECT_NE(message.find("range"), std::string::npos) << message;
      }
    }
  }
  EXPECT_NO_THROW(make_integrator(IntegratorKind::kCvodeBdf, IntegratorOptions{}));
}

TEST(IntegratorFactory, RejectsStateOfWrongDimension) {
  HarmonicOscillator system(1.0);
  auto integrator = make_integrator(IntegratorKind::kDopri5, IntegratorOptions{});
  EXPECT_THROW(integrator->initialize(system, 0.0, VectorXd::Zero(3)), std::invalid_argument);
}

}  // namespace
}  // namespace cranelab

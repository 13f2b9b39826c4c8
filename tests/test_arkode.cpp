// The "arkode_dirk" integrator (src/integrators/arkode_integrator.cpp): SUNDIALS ARKStep with an
// L-stable, stiffly accurate ESDIRK table. Measured orders of convergence of the solution and of
// the dense output, L-stability on stiff real and stiff oscillatory test problems, agreement with
// DOPRI5 and the energy balance on the N = 2 crane, failure statuses, restarts at a breakpoint and
// the allocation policy.
//
// Every tolerance is a named constant with the reason for its value.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "cranelab/crane_model.h"
#include "cranelab/integrator.h"
#include "cranelab/scenario.h"
#include "cranelab/simulator.h"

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

// x' = A x, A = V diag(slow, fast) V^-1 with V = [[1, 1], [1, -1]] (V^-1 = V / 2): coupled
// components, stiffness ratio fast / slow.
class StiffLinear final : public OdeSystem {
 public:
  StiffLinear(double slow, double fast) : slow_(slow), fast_(fast) {}
  int dimension() const override { return 2; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    const double sum = 0.5 * (slow_ + fast_), difference = 0.5 * (slow_ - fast_);
    xdot[0] = sum * x[0] + difference * x[1];
    xdot[1] = difference * x[0] + sum * x[1];
  }
  // Modal coordinates: slow = (x0 + x1) / 2, fast = (x0 - x1) / 2.
  static double slow_part(const VectorXd& x) { return 0.5 * (x[0] + x[1]); }
  static double fast_part(const VectorXd& x) { return 0.5 * (x[0] - x[1]); }
  double slow_exact(double t, const VectorXd& x0) const {
    return slow_part(x0) * std::exp(slow_ * t);
  }

 private:
  double slow_, fast_;
};

// A slow decay x0' = -x0 and a lightly damped fast oscillator q'' + 2 zeta w q' + w^2 q = 0 as
// (x1, x2) = (q, q' / w): the cable's axial modes in miniature. Fast-mode energy x1^2 + x2^2.
class StiffOscillator final : public OdeSystem {
 public:
  StiffOscillator(double omega, double zeta) : omega_(omega), zeta_(zeta) {}
  int dimension() const override { return 3; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = -x[0];
    xdot[1] = omega_ * x[2];
    xdot[2] = -omega_ * x[1] - 2.0 * zeta_ * omega_ * x[2];
  }

 private:
  double omega_, zeta_;
};

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

constexpr ArkodeDirkTable kTables[] = {ArkodeDirkTable::kArk436L2SA, ArkodeDirkTable::kArk437L2SA,
                                       ArkodeDirkTable::kArk548L2SA, ArkodeDirkTable::kArk548L2SAb};

const char* table_name(ArkodeDirkTable table) {
  switch (table) {
    case ArkodeDirkTable::kArk436L2SA:
      return "ARK436L2SA";
    case ArkodeDirkTable::kArk437L2SA:
      return "ARK437L2SA";
    case ArkodeDirkTable::kArk548L2SA:
      return "ARK548L2SA";
    case ArkodeDirkTable::kArk548L2SAb:
      return "ARK548L2SAb";
  }
  return "?";
}

// Orders as published by Kennedy & Carpenter (2003, 2019) for these tables.
int published_order(ArkodeDirkTable table) {
  return table == ArkodeDirkTable::kArk548L2SA || table == ArkodeDirkTable::kArk548L2SAb ? 5 : 4;
}

IntegratorOptions adaptive(double rtol, double atol) {
  IntegratorOptions o;
  o.rtol = rtol;
  o.atol = atol;
  return o;
}

// Fixed steps of h; the tolerances only stop the Newton iteration, so they are tight enough that
// the iteration error (~ tolerance) stays far below the truncation error being measured.
constexpr double kNewtonRtol = 1e-13;
constexpr double kNewtonAtol = 1e-15;
IntegratorOptions fixed(double h, ArkodeDirkTable table,
                        ArkodeInterpolant interpolant = ArkodeInterpolant::kHermite) {
  IntegratorOptions o = adaptive(kNewtonRtol, kNewtonAtol);
  o.arkode_fixed_step = true;
  o.fixed_step = h;
  o.arkode_table = table;
  o.arkode_interpolant = interpolant;
  return o;
}

RunResult solve(const IntegratorOptions& options, OdeSystem& system, const VectorXd& x0,
                double t_end, IntegratorKind kind = IntegratorKind::kArkodeDirk) {
  auto integrator = make_integrator(kind, options);
  integrator->initialize(system, 0.0, x0);
  return integrate(*integrator, t_end);
}

// The log-log slope over three halvings is within 0.3 of the theoretical order: the remaining
// higher-order terms move a four-point fit by less than that in the step range chosen.
constexpr double kSlopeTolerance = 0.3;
// Steps of the convergence studies on the unit oscillator over kOrderEnd: h w from 0.2 down to
// 0.025, in the asymptotic range, errors from ~1e-5 to ~1e-11, far above the Newton floor.
constexpr double kOrderSteps[] = {0.2, 0.1, 0.05, 0.025};
constexpr double kOrderEnd = 10.0;

// ---------------------------------------------------------------------------------------------
// Names, properties, options
// ---------------------------------------------------------------------------------------------

TEST(ArkodeDirkFactory, ParsesPrintsAndListsTheName) {
  EXPECT_EQ(parse_integrator_kind("arkode_dirk"), IntegratorKind::kArkodeDirk);
  EXPECT_EQ(to_string(IntegratorKind::kArkodeDirk), "arkode_dirk");
  try {
    parse_integrator_kind("arkode");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("\"arkode\""), std::string::npos) << message;
    EXPECT_NE(message.find("rk4, dopri5, cvode, arkode_dirk"), std::string::npos) << message;
  }
}

TEST(ArkodeDirkFactory, ScenarioFilesSelectIt) {
  const Scenario sc = parse_scenario(
      "[plant]\nmodes = 0\n[simulation]\nduration = 1.0\nintegrator = \"arkode_dirk\"\n",
      "<test>");
  EXPECT_EQ(sc.simulation.integrator, IntegratorKind::kArkodeDirk);
}

TEST(ArkodeDirkFactory, ReportsItsProperties) {
  for (ArkodeDirkTable table : kTables) {
    IntegratorOptions o;
    o.arkode_table = table;
    auto integrator = make_integrator(IntegratorKind::kArkodeDirk, o);
    EXPECT_EQ(integrator->name(), "arkode_dirk");
    EXPECT_EQ(integrator->order(), published_order(table)) << table_name(table);
    EXPECT_TRUE(integrator->controls_error());
    o.arkode_fixed_step = true;
    EXPECT_FALSE(make_integrator(IntegratorKind::kArkodeDirk, o)->controls_error());
  }
}

TEST(ArkodeDirkFactory, RejectsBadOptionsNamingThem) {
  IntegratorOptions o;
  o.arkode_table = static_cast<ArkodeDirkTable>(17);
  try {
    make_integrator(IntegratorKind::kArkodeDirk, o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("arkode_table = 17"), std::string::npos) << e.what();
  }
  o = IntegratorOptions{};
  o.arkode_interpolant = static_cast<ArkodeInterpolant>(5);
  try {
    make_integrator(IntegratorKind::kArkodeDirk, o);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("arkode_interpolant = 5"), std::string::npos)
        << e.what();
  }
  o = IntegratorOptions{};
  o.rtol = 0.0;  // the common checks apply
  EXPECT_THROW(make_integrator(IntegratorKind::kArkodeDirk, o), std::invalid_argument);
}

TEST(ArkodeDirkFactory, RejectsStateOfWrongDimension) {
  HarmonicOscillator system(1.0);
  auto integrator = make_integrator(IntegratorKind::kArkodeDirk, IntegratorOptions{});
  EXPECT_THROW(integrator->initialize(system, 0.0, VectorXd::Zero(3)), std::invalid_argument);
  EXPECT_THROW(integrator->step(1.0), std::logic_error);  // not initialized
}

// ---------------------------------------------------------------------------------------------
// Orders of convergence
// ---------------------------------------------------------------------------------------------

TEST(ArkodeDirkConvergence, EachTableHasItsPublishedOrderAtFixedSteps) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  for (ArkodeDirkTable table : kTables) {
    std::vector<double> steps, errors;
    for (double h : kOrderSteps) {
      const RunResult run = solve(fixed(h, table), system, x0, kOrderEnd);
      ASSERT_EQ(run.status, StepStatus::kOk);
      EXPECT_EQ(run.t, kOrderEnd);
      EXPECT_EQ(run.stats.steps, std::lround(kOrderEnd / h));  // really fixed steps
      steps.push_back(h);
      errors.push_back(max_abs_error(run.x, system.exact(kOrderEnd, x0)));
    }
    const double slope = log_log_slope(steps, errors);
    std::printf("[ order    ] %s: errors %.2e .. %.2e, slope %.2f\n", table_name(table),
                errors.front(), errors.back(), slope);
    EXPECT_NEAR(slope, published_order(table), kSlopeTolerance) << table_name(table);
  }
}

// Dense output inside the steps, at fixed steps: Hermite of degree q - 1 has local error O(h^q),
// so the dense output converges at the method's global order q.
TEST(ArkodeDirkConvergence, DenseOutputConvergesAtTheMethodsOrder) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr int kPointsPerStep = 7;
  for (ArkodeInterpolant interpolant : {ArkodeInterpolant::kHermite, ArkodeInterpolant::kLagrange}) {
    for (ArkodeDirkTable table : {ArkodeDirkTable::kArk436L2SA, ArkodeDirkTable::kArk548L2SA}) {
      std::vector<double> steps, errors;
      for (double h : kOrderSteps) {
        auto integrator = make_integrator(IntegratorKind::kArkodeDirk, fixed(h, table, interpolant));
        integrator->initialize(system, 0.0, x0);
        VectorXd x(2);
        double worst = 0.0;
        while (integrator->time() < kOrderEnd) {
          ASSERT_EQ(integrator->step(kOrderEnd), StepStatus::kOk);
          const double t0 = integrator->previous_time(), t1 = integrator->time();
          for (int i = 1; i <= kPointsPerStep; ++i) {
            const double t = t0 + (t1 - t0) * i / (kPointsPerStep + 1);
            integrator->interpolate(t, x);
            worst = std::max(worst, max_abs_error(x, system.exact(t, x0)));
          }
        }
        steps.push_back(h);
        errors.push_back(worst);
      }
      const double slope = log_log_slope(steps, errors);
      std::printf("[ dense    ] %s, %s: max errors inside steps %.2e .. %.2e, slope %.2f\n",
                  table_name(table),
                  interpolant == ArkodeInterpolant::kHermite ? "hermite" : "lagrange",
                  errors.front(), errors.back(), slope);
      // Lagrange: measured slope 2 with SUNDIALS 6.4.1 (printed), so only Hermite is held to the
      // method's order; integrator.h documents this.
      if (interpolant == ArkodeInterpolant::kHermite) {
        EXPECT_GT(slope, published_order(table) - kSlopeTolerance) << table_name(table);
      }
    }
  }
}

// Adaptive: the global error falls in proportion to the tolerance (the controller's target).
TEST(ArkodeDirkConvergence, ErrorFallsWithTolerance) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  std::vector<double> tolerances, errors;
  for (double rtol : {1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10}) {
    const RunResult run = solve(adaptive(rtol, rtol * 1e-2), system, x0, kOrderEnd);
    ASSERT_EQ(run.status, StepStatus::kOk);
    const double error = max_abs_error(run.x, system.exact(kOrderEnd, x0));
    std::printf("[ tol      ] rtol %.0e: error %.2e in %ld steps (%ld rejected, %ld f)\n", rtol,
                error, run.stats.steps, run.stats.rejected_steps, run.stats.rhs_evaluations);
    // Error per step control bounds local errors; the global error stays within a factor of the
    // tolerance. Observed <= 9.2 (printed); 50 leaves a margin of ~5.
    constexpr double kGlobalErrorFactor = 50.0;
    EXPECT_LT(error, kGlobalErrorFactor * rtol);
    tolerances.push_back(rtol);
    errors.push_back(error);
  }
  // The step is set by the embedded estimate of order q - 1, whose local error ~ h^q is held at
  // ~tol; the propagated solution's global error is also ~ h^q, so error ~ tol^1 (observed 1.01).
  const double slope = log_log_slope(tolerances, errors);
  std::printf("[ tol      ] slope of error against rtol: %.2f\n", slope);
  EXPECT_NEAR(slope, 1.0, kSlopeTolerance);
}

// Adaptive dense output: inside the steps the interpolant adds no more than ~the local error.
TEST(ArkodeDirkDenseOutput, MatchesClosedFormBetweenSteps) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(1.0, 0.0);
  constexpr double kRtol = 1e-8;
  auto integrator = make_integrator(IntegratorKind::kArkodeDirk, adaptive(kRtol, 1e-10));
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
    // The interpolant passes through the step end: only the roundoff of its evaluation.
    constexpr double kEndpointRoundoff = 1e-14;
    EXPECT_LT(max_abs_error(x, integrator->state()), kEndpointRoundoff);
  }
  std::printf("[ dense    ] adaptive: max error at step ends %.2e, inside steps %.2e\n",
              max_grid_error, max_dense_error);
  // The cubic Hermite's local error is of the order the controller allows per step (~rtol |x|);
  // 10 covers its larger error constant, as for DOPRI5 and CVODE in test_integrators.
  constexpr double kDenseLocalFactor = 10.0;
  EXPECT_LT(max_dense_error, max_grid_error + kDenseLocalFactor * kRtol);
  integrator->interpolate(integrator->previous_time() - 1.0, x);
  EXPECT_TRUE(x.array().isNaN().all());  // outside the last step
}

// ---------------------------------------------------------------------------------------------
// L-stability
// ---------------------------------------------------------------------------------------------

// Newton tolerances of the fixed-step stiff tests: the stage residual carries the roundoff of
// h a_ii f ~ eps h |lambda| |x| ~ 1e-16 x 2.5e6 ~ 2.5e-10 at h |lambda| = 1e7, so the iteration
// cannot meet kNewtonAtol = 1e-15 there (it reports a convergence failure); 1e-9 is above that
// floor and still far below the quantities tested.
constexpr double kStiffNewtonRtol = 1e-8;
constexpr double kStiffNewtonAtol = 1e-9;
IntegratorOptions stiff_fixed(double h, ArkodeDirkTable table) {
  IntegratorOptions o = fixed(h, table);
  o.rtol = kStiffNewtonRtol;
  o.atol = kStiffNewtonAtol;
  return o;
}

// Fixed steps with h |lambda_fast| up to 1e7: the slow mode keeps its accuracy and the fast one is
// annihilated at once (R(z) -> 0 as z -> -inf for an L-stable method; an A-stable but not L-stable
// method such as the trapezoidal rule would leave |R| -> 1, an explicit method would blow up).
TEST(ArkodeDirkStability, LargeStepsOnAStiffLinearSystemStayStableAndDamp) {
  constexpr double kStep = 0.1;
  const VectorXd x0 = Vector2d(2.0, 0.0);  // slow and fast parts 1 each
  for (double fast : {-1e4, -1e6, -1e8}) {
    StiffLinear system(-1.0, fast);
    for (ArkodeDirkTable table : kTables) {
      auto integrator = make_integrator(IntegratorKind::kArkodeDirk, stiff_fixed(kStep, table));
      integrator->initialize(system, 0.0, x0);
      ASSERT_EQ(integrator->step(1.0), StepStatus::kOk) << table_name(table) << " lambda " << fast;
      // After one step: |R(h lambda)| ~ c / (h |lambda|) for a stiffly accurate L-stable method
      // (R(-inf) = 0), times the unit initial value. Observed c = 26 for ARK437L2SA (0.026 at
      // h |lambda| = 1e3), less for the others; c = 100 leaves a factor 4 and still demands the
      // 1 / z decay over h |lambda| = 1e3 .. 1e7.
      constexpr double kStiffDecayConstant = 100.0;
      EXPECT_LT(std::abs(StiffLinear::fast_part(integrator->state())),
                kStiffDecayConstant / (kStep * std::abs(fast)))
          << table_name(table) << " lambda " << fast;
      const RunResult run = integrate(*integrator, 1.0);
      ASSERT_EQ(run.status, StepStatus::kOk) << table_name(table) << " lambda " << fast;
      // Slow mode at h = 0.1: local error ~ h^5 / 5! per step ~1e-7; the stiff mode's residue
      // perturbs it by O(1 / (h lambda)); 1e-5 bounds both with margin.
      constexpr double kSlowError = 1e-5;
      EXPECT_NEAR(StiffLinear::slow_part(run.x), system.slow_exact(1.0, x0), kSlowError)
          << table_name(table);
      // Ten steps of |R| <= 0.1 leave nothing of the fast mode but the Newton iteration's
      // residue, which stops at ~kStiffNewtonAtol; 10 times that.
      EXPECT_LT(std::abs(StiffLinear::fast_part(run.x)), 10.0 * kStiffNewtonAtol)
          << table_name(table);
    }
  }
}

// Adaptive: the number of steps is set by the slow mode, not by the stiffness, which an explicit
// method's stability bound would impose (h <= ~3.3 / |lambda| for DOPRI5).
TEST(ArkodeDirkStability, StepCountDoesNotGrowWithStiffness) {
  const VectorXd x0 = Vector2d(2.0, 0.0);
  std::vector<long> steps;
  for (double fast : {-1e2, -1e4, -1e6, -1e8}) {
    StiffLinear system(-1.0, fast);
    const RunResult run = solve(adaptive(1e-6, 1e-8), system, x0, 10.0);
    ASSERT_EQ(run.status, StepStatus::kOk);
    std::printf("[ stiff    ] lambda %.0e: %ld steps (%ld rejected, %ld f, %ld J)\n", fast,
                run.stats.steps, run.stats.rejected_steps, run.stats.rhs_evaluations,
                run.stats.jacobian_evaluations);
    // Slow mode accuracy: global error within 50 rtol of the unit solution (see
    // ErrorFallsWithTolerance).
    EXPECT_NEAR(StiffLinear::slow_part(run.x), system.slow_exact(10.0, x0), 50.0 * 1e-6);
    steps.push_back(run.stats.steps);
  }
  // The initial transient of the fast mode costs a few more steps the stiffer it is (the first
  // step must resolve e^{lambda t} to rtol: ~log10(|lambda|) halvings); a factor 2 between
  // lambda = -1e2 and -1e8 allows that, while an explicit method would need 1e6 times more.
  EXPECT_LT(static_cast<double>(steps.back()), 2.0 * static_cast<double>(steps.front()));
}

// A lightly damped fast oscillator (w = 1e4 1/s, 2 % damping, like the cable's axial modes) under
// steps with h w = 100: unresolved, it must decay in every step (|R(i y)| < 1 on the imaginary
// axis for an L-stable method, R(i y) -> 0 as y -> inf), while the slow mode stays accurate.
TEST(ArkodeDirkStability, UnresolvedStiffOscillationIsDampedNotAmplified) {
  constexpr double kOmega = 1e4, kZeta = 0.02, kStep = 1e-2;
  StiffOscillator system(kOmega, kZeta);
  const VectorXd x0 = Eigen::Vector3d(1.0, 1.0, 0.0);
  for (ArkodeDirkTable table : kTables) {
    auto integrator = make_integrator(IntegratorKind::kArkodeDirk, fixed(kStep, table));
    integrator->initialize(system, 0.0, x0);
    // Below this the fast mode is roundoff and Newton residue (amplitude ~1e-12, energy 1e-24),
    // which need not decrease monotonically.
    constexpr double kNoiseEnergy = 1e-24;
    double energy = 1.0;  // fast-mode energy x1^2 + x2^2
    for (int k = 0; k < 10; ++k) {
      ASSERT_EQ(integrator->step(1.0), StepStatus::kOk);
      const VectorXd& x = integrator->state();
      const double e = x[1] * x[1] + x[2] * x[2];
      if (energy > kNoiseEnergy) EXPECT_LT(e, energy) << table_name(table) << " step " << k;
      energy = e;
    }
    std::printf("[ stiff osc] %s: fast-mode energy after 10 steps of h w = 100: %.2e\n",
                table_name(table), energy);
    // |R(100 i)| = O(1 / 100) per step (c / 100 with c ~ 1-10 for these tables): after 10 steps
    // the energy is |R|^20 ~ 1e-20 .. 1e-40 (observed 4e-12 for ARK437L2SA, which has the largest
    // c). 1e-8 (|R| < 0.4 per step) leaves margin and still excludes any |R| near 1.
    EXPECT_LT(energy, 1e-8) << table_name(table);
    // Slow mode after 10 steps of h = 0.01 (t = 0.1): truncation error ~1e-12.
    constexpr double kSlowError = 1e-9;
    EXPECT_NEAR(integrator->state()[0], std::exp(-0.1), kSlowError) << table_name(table);
  }
}

// ---------------------------------------------------------------------------------------------
// Failure statuses, restarts, allocation
// ---------------------------------------------------------------------------------------------

TEST(ArkodeDirkStatus, NonFiniteDerivativeIsReported) {
  constexpr double kNanTime = 0.5;
  NanAfter system(kNanTime);
  const RunResult run = solve(adaptive(1e-8, 1e-10), system, VectorXd::Constant(1, 1.0), 1.0);
  std::printf("[ nan      ] status %d at t = %.15f\n", static_cast<int>(run.status), run.t);
  EXPECT_EQ(run.status, StepStatus::kNonFinite);
  EXPECT_LE(run.t, kNanTime);
  // The shrinking retries approach the wall before the step collapses: within 1e-2 s of it.
  constexpr double kApproach = 1e-2;
  EXPECT_GT(run.t, kNanTime - kApproach);
  EXPECT_TRUE(run.x.allFinite());  // time() and state() stay at the last good step
}

TEST(ArkodeDirkStatus, NonFiniteInitialStateIsReported) {
  HarmonicOscillator system(1.0);
  const VectorXd x0 = Vector2d(std::numeric_limits<double>::quiet_NaN(), 0.0);
  const RunResult run = solve(adaptive(1e-8, 1e-10), system, x0, 1.0);
  EXPECT_EQ(run.status, StepStatus::kNonFinite);
  EXPECT_EQ(run.t, 0.0);
}

TEST(ArkodeDirkStatus, MaxStepsIsReported) {
  HarmonicOscillator system(1.0);
  IntegratorOptions o = adaptive(1e-8, 1e-10);
  o.max_steps = 5;
  const RunResult run = solve(o, system, Vector2d(1.0, 0.0), 100.0);
  EXPECT_EQ(run.status, StepStatus::kTooManySteps);
  EXPECT_EQ(run.stats.steps, 5);
}

TEST(ArkodeDirkStatus, BlowUpInFiniteTimeIsReportedNotCrashed) {
  QuadraticBlowUp system;
  const RunResult run = solve(adaptive(1e-8, 1e-10), system, VectorXd::Constant(1, 1.0), 2.0);
  std::printf("[ blow-up  ] status %d at t = %.15f, %ld steps\n", static_cast<int>(run.status),
              run.t, run.stats.steps);
  EXPECT_NE(run.status, StepStatus::kOk);
  // The numerical solution's singularity is displaced from t = 1 by ~rtol / (h / (1 - t)), as
  // for the other adaptive methods (test_integrators): 1e-5 is 10 times that.
  EXPECT_NEAR(run.t, 1.0, 1e-5);
  EXPECT_TRUE(run.x.allFinite());
}

TEST(ArkodeDirkStatus, ExceptionFromSystemPropagates) {
  ThrowingSystem system;
  auto integrator = make_integrator(IntegratorKind::kArkodeDirk, IntegratorOptions{});
  integrator->initialize(system, 0.0, VectorXd::Zero(1));
  EXPECT_THROW(integrate(*integrator, 1.0), std::runtime_error);
}

TEST(ArkodeDirkStatus, NonFiniteWithCoarseMinStepIsStillNonFinite) {
  // Non-finite derivatives beyond t = 0.5 with a coarse floor: the retries stop at min_step and
  // the step ends as kNonFinite (the cause), at the last good time.
  NanAfter system(0.5);
  IntegratorOptions o = adaptive(1e-8, 1e-10);
  o.min_step = 1e-3;
  const RunResult run = solve(o, system, VectorXd::Constant(1, 1.0), 1.0);
  EXPECT_EQ(run.status, StepStatus::kNonFinite);
  EXPECT_LE(run.t, 0.5);
}

// x' = -x + u, u = 0 then 1 from t_b: x = e^{-t} before, 1 + (x(t_b) - 1) e^{-(t - t_b)} after.
TEST(ArkodeDirkRestart, ReinitializeAtBreakpointContinuesCorrectly) {
  constexpr double kBreak = 1.0, kEnd = 3.0, kRtol = 1e-9;
  SwitchedInput system;
  auto integrator = make_integrator(IntegratorKind::kArkodeDirk, adaptive(kRtol, 1e-11));
  integrator->initialize(system, 0.0, VectorXd::Constant(1, 1.0));
  const RunResult before = integrate(*integrator, kBreak);
  ASSERT_EQ(before.status, StepStatus::kOk);
  EXPECT_EQ(integrator->time(), kBreak);  // landed exactly on the breakpoint
  system.u = 1.0;
  integrator->reinitialize(kBreak, integrator->state());
  EXPECT_EQ(integrator->time(), kBreak);
  EXPECT_EQ(integrator->previous_time(), kBreak);
  EXPECT_EQ(integrator->stats().steps, before.stats.steps);  // statistics are kept
  VectorXd x(1);
  integrator->interpolate(kBreak, x);
  EXPECT_EQ(x[0], before.x[0]);  // no step yet: the dense output is the restart state
  const RunResult after = integrate(*integrator, kEnd);
  ASSERT_EQ(after.status, StepStatus::kOk);
  const double exact_break = std::exp(-kBreak);
  const double exact_end = 1.0 + (exact_break - 1.0) * std::exp(-(kEnd - kBreak));
  std::printf("[ restart  ] errors %.2e at the break, %.2e at the end; %ld + %ld steps\n",
              std::abs(before.x[0] - exact_break), std::abs(after.x[0] - exact_end),
              before.stats.steps, after.stats.steps - before.stats.steps);
  // Global error within 50 rtol (see ErrorFallsWithTolerance) on unit-sized solutions.
  EXPECT_NEAR(before.x[0], exact_break, 50.0 * kRtol);
  EXPECT_NEAR(after.x[0], exact_end, 50.0 * kRtol);
  EXPECT_GT(after.stats.steps, before.stats.steps);  // cumulative
  // The dense output of the last step ends on the state.
  integrator->interpolate(integrator->time(), x);
  EXPECT_EQ(x[0], integrator->state()[0]);
}

TEST(ArkodeDirkRestart, InitializeAgainStartsAfresh) {
  HarmonicOscillator system(1.0);
  auto integrator = make_integrator(IntegratorKind::kArkodeDirk, adaptive(1e-8, 1e-10));
  integrator->initialize(system, 0.0, Vector2d(1.0, 0.0));
  ASSERT_EQ(integrate(*integrator, 2.0).status, StepStatus::kOk);
  integrator->initialize(system, 5.0, Vector2d(0.0, 1.0));
  EXPECT_EQ(integrator->stats().steps, 0);
  const RunResult run = integrate(*integrator, 6.0);
  ASSERT_EQ(run.status, StepStatus::kOk);
  EXPECT_LT(max_abs_error(run.x, system.exact(1.0, Vector2d(0.0, 1.0))), 50.0 * 1e-8);
}

TEST(ArkodeDirkAllocation, OnlyTheDifferenceQuotientJacobianAllocates) {
  HarmonicOscillator system(1.0);
  auto integrator = make_integrator(IntegratorKind::kArkodeDirk, adaptive(1e-8, 1e-10));
  integrator->initialize(system, 0.0, Vector2d(1.0, 0.0));
  VectorXd x(2);
  constexpr double kEnd = 20.0;
  constexpr double kStops[] = {0.5, 3.0, 7.25, kEnd};
  AllocationCount first_step_count;
  ASSERT_EQ(integrator->step(kStops[0]), StepStatus::kOk);
  const long first_step = first_step_count.stop();
  // As CVODE's, ARKODE's dense DQ Jacobian clones an empty N_Vector on each evaluation (3 mallocs:
  // header, ops table, content); counted per step to attribute them.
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
  const long jacobians = integrator->stats().jacobian_evaluations - jacobians_at_start;
  std::printf("[ alloc    ] first step %ld mallocs; then %ld mallocs in %ld steps with %ld "
              "Jacobian evaluations\n",
              first_step, total, integrator->stats().steps - 1, jacobians);
  EXPECT_EQ(in_steps_without_jacobian, 0);
  EXPECT_LE(total, kMallocsPerDqJacobian * jacobians);
}

// ---------------------------------------------------------------------------------------------
// The crane
// ---------------------------------------------------------------------------------------------

// scenarios/held_n2.toml shortened to kCraneDuration: N = 2, 2 % modal damping of the axial
// modes (the second near 2810 rad/s), released with 0.1 rad of sway, winch at the holding torque.
constexpr double kCraneDuration = 4.0;
Scenario held_n2_short() {
  return parse_scenario(R"(
[plant]
modes = 2
nominal_length = 30.0
cable_damping_ratio = 0.02
cable_damping_length = 5.0

[initial]
type = "hanging_equilibrium"
phi = 250.0
q_offset = [0.0, 0.0, 0.1, 0.0, 0.0]

[input]
tau = { type = "holding" }

[simulation]
duration = 4.0
integrator = "arkode_dirk"
rtol = 1e-8
atol = 1e-10

[output]
interval = 0.01
)",
                        "held_n2_short");
}

SimulationResult run_crane(const Scenario& sc, const CraneModel& model, IntegratorKind kind,
                           double rtol, double atol,
                           ArkodeDirkTable table = ArkodeDirkTable::kArk436L2SA) {
  SimulationOptions opt = sc.simulation;
  opt.integrator = kind;
  opt.integrator_options.rtol = rtol;
  opt.integrator_options.atol = atol;
  opt.integrator_options.arkode_table = table;
  VectorXd q0, qd0;
  initial_state(sc, model, q0, qd0);
  return Simulator(model, sc.input, opt).run(q0, qd0);
}

double max_payload_distance(const TimeSeries& a, const TimeSeries& b) {
  const int ax = a.column("payload_x"), ay = a.column("payload_y");
  const int bx = b.column("payload_x"), by = b.column("payload_y");
  EXPECT_EQ(a.rows(), b.rows());
  double worst = 0.0;
  for (int i = 0; i < std::min(a.rows(), b.rows()); ++i) {
    EXPECT_EQ(a.at(i, 0), b.at(i, 0));
    worst = std::max(worst, std::hypot(a.at(i, ax) - b.at(i, bx), a.at(i, ay) - b.at(i, by)));
  }
  return worst;
}

TEST(ArkodeDirkCrane, AgreesWithDopri5AtTightTolerance) {
  const Scenario sc = held_n2_short();
  ASSERT_EQ(sc.simulation.integrator, IntegratorKind::kArkodeDirk);
  const CraneModel model(sc.plant);
  const SimulationResult reference = run_crane(sc, model, IntegratorKind::kDopri5, 1e-12, 1e-14);
  ASSERT_EQ(reference.status, SimulationStatus::kFinished) << reference.reason;
  for (ArkodeDirkTable table : {ArkodeDirkTable::kArk436L2SA, ArkodeDirkTable::kArk548L2SA}) {
    const SimulationResult run =
        run_crane(sc, model, IntegratorKind::kArkodeDirk, 1e-10, 1e-12, table);
    ASSERT_EQ(run.status, SimulationStatus::kFinished) << run.reason;
    const double distance = max_payload_distance(run.series, reference.series);
    std::printf("[ crane    ] %s rtol 1e-10: max payload distance to dopri5(1e-12) %.2e m, %ld "
                "steps (%ld rejected), %ld f, %ld J\n",
                table_name(table), distance, run.stats.steps, run.stats.rejected_steps,
                run.stats.rhs_evaluations, run.stats.jacobian_evaluations);
    // Payload coordinates are ~5-30 m; rtol 1e-10 on them allows ~3e-9 m per step and a global
    // error a factor ~50 above (ErrorFallsWithTolerance): 1e-7 m. The reference is 100x tighter.
    constexpr double kPayloadAgreement = 1e-7;
    EXPECT_LT(distance, kPayloadAgreement) << table_name(table);
  }
}

// Energy balance E(t) - E(0) = W_in - W_diss on the damped (2 % axial damping) run: the
// simulator integrates W_in and W_diss with the state, so the balance holds to integration
// accuracy.
TEST(ArkodeDirkCrane, EnergyBalanceOnDampedRun) {
  const Scenario sc = held_n2_short();
  const CraneModel model(sc.plant);
  constexpr double kRtol = 1e-9;
  const SimulationResult run = run_crane(sc, model, IntegratorKind::kArkodeDirk, kRtol, 1e-11);
  ASSERT_EQ(run.status, SimulationStatus::kFinished) << run.reason;
  const TimeSeries& ts = run.series;
  const int ce = ts.column("energy"), cw = ts.column("work_in"), cd = ts.column("dissipated");
  ASSERT_GE(ce, 0);
  ASSERT_GE(cw, 0);
  ASSERT_GE(cd, 0);
  double worst = 0.0, scale = 0.0;
  for (int i = 0; i < ts.rows(); ++i) {
    worst = std::max(worst, std::abs(ts.at(i, ce) - ts.at(0, ce) - (ts.at(i, cw) - ts.at(i, cd))));
    scale = std::max({scale, std::abs(ts.at(i, cw)), std::abs(ts.at(i, cd)),
                      std::abs(ts.at(i, ce) - ts.at(0, ce))});
  }
  const double dissipated = ts.at(ts.rows() - 1, cd);
  std::printf("[ energy   ] balance error %.2e J, energy moved %.2e J, dissipated %.2e J\n", worst,
              scale, dissipated);
  EXPECT_GT(dissipated, 0.0);  // the damped modes really dissipate
  // The energy functions of the absolute state (payload 5 m below, gravity and the 3.9 m static
  // stretch hold ~1e4 J) carry the state's error times their gradients: rtol x ~1e4 J per step,
  // up to a factor ~50 globally; 1e-3 J is ~10 times that bound.
  constexpr double kBalanceTolerance = 1e-3;
  EXPECT_LT(worst, kBalanceTolerance);
}

// The stiff axial mode forces DOPRI5 to stability-limited steps; the L-stable method is not
// bound by it and takes fewer steps at the same tolerance.
TEST(ArkodeDirkCrane, FewerStepsThanDopri5OnTheStiffCable) {
  const Scenario sc = held_n2_short();
  const CraneModel model(sc.plant);
  const SimulationResult dopri5 = run_crane(sc, model, IntegratorKind::kDopri5, 1e-6, 1e-8);
  const SimulationResult dirk = run_crane(sc, model, IntegratorKind::kArkodeDirk, 1e-6, 1e-8);
  ASSERT_EQ(dopri5.status, SimulationStatus::kFinished);
  ASSERT_EQ(dirk.status, SimulationStatus::kFinished);
  std::printf("[ crane    ] rtol 1e-6: dopri5 %ld steps %ld f; arkode_dirk %ld steps %ld f\n",
              dopri5.stats.steps, dopri5.stats.rhs_evaluations, dirk.stats.steps,
              dirk.stats.rhs_evaluations);
  EXPECT_LT(dirk.stats.steps, dopri5.stats.steps);
}

}  // namespace
}  // namespace cranelab

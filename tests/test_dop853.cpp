// The "dop853" integrator (src/integrators/dop853.cpp): its coefficients against the Runge-Kutta
// order conditions (every rooted tree up to order 8, Butcher's theory: Hairer, Norsett & Wanner I,
// §II.2), those of its two error estimators and of its continuous extension; its measured order;
// the lazily built dense output. The behaviour it shares with the other integrators (closed forms,
// landing on stop times, failure statuses, no allocation) is in test_integrators.cpp.
//
// For a tree t with children t_1..t_m, the stage vector of elementary weights is
// Phi(t) = prod_k (A Phi(t_k)) (elementwise; a leaf has Phi = 1), gamma(t) = |t| prod_k gamma(t_k),
// and weights w give order p when w' Phi(t) = 1 / gamma(t) for every tree with |t| <= p. A
// continuous extension w(theta) has order p when w(theta)' Phi(t) = theta^|t| / gamma(t) there.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <vector>

#include "cranelab/integrator.h"
#include "cranelab/ode_system.h"
#include "dop853_tableau.h"
#include "integrator_test_systems.h"

namespace cranelab {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using test_systems::HarmonicOscillator;
using test_systems::integrate;
using test_systems::log_log_slope;
using test_systems::max_abs_error;
using test_systems::NanAfter;
using test_systems::RunResult;
namespace tab = dop853_tableau;

constexpr int kS = tab::kStagesDense;

struct Tree {
  int order;
  double gamma;
  VectorXd phi;  // elementary weights at the 16 stages
};

MatrixXd stage_matrix() {
  MatrixXd a = MatrixXd::Zero(kS, kS);
  for (int i = 1; i < kS; ++i) {
    for (int j = 0; j < i; ++j) a(i, j) = tab::kA[i][j];
  }
  return a;
}

// Every rooted tree up to max_order, each once: a tree of order n is a root over a multiset of
// smaller trees, generated with non-increasing child indices so no multiset appears twice.
std::vector<Tree> trees_up_to(int max_order, const MatrixXd& a) {
  std::vector<Tree> trees{{1, 1.0, VectorXd::Ones(kS)}};
  for (int n = 2; n <= max_order; ++n) {
    std::vector<Tree> grown;
    std::vector<int> children;
    std::function<void(int, int)> build = [&](int remaining, int max_index) {
      if (remaining == 0) {
        Tree t{n, static_cast<double>(n), VectorXd::Ones(kS)};
        for (int c : children) {
          t.gamma *= trees[c].gamma;
          t.phi = t.phi.cwiseProduct(a * trees[c].phi);
        }
        grown.push_back(t);
        return;
      }
      for (int i = max_index; i >= 0; --i) {
        if (trees[i].order > remaining) continue;
        children.push_back(i);
        build(remaining - trees[i].order, i);
        children.pop_back();
      }
    };
    build(n - 1, static_cast<int>(trees.size()) - 1);
    trees.insert(trees.end(), grown.begin(), grown.end());
  }
  return trees;
}

// Largest |w' Phi(t) - theta^|t| / gamma(t)| over the trees of each order 1..max_order.
std::vector<double> residuals_by_order(const std::vector<Tree>& trees, const VectorXd& w,
                                       int max_order, double theta = 1.0) {
  std::vector<double> worst(max_order + 1, 0.0);
  for (const Tree& t : trees) {
    if (t.order > max_order) continue;
    const double r = w.dot(t.phi) - std::pow(theta, t.order) / t.gamma;
    worst[t.order] = std::max(worst[t.order], std::abs(r));
  }
  return worst;
}

VectorXd weights_b() {
  VectorXd b = VectorXd::Zero(kS);
  for (int j = 0; j < tab::kStages; ++j) b(j) = tab::kA[tab::kStages][j];
  return b;
}

// The continuous extension's weights: x(theta) = x0 + h w(theta)' K, from the Horner form of
// dop853.cpp (x0 + theta (F0 + (1 - theta)(F1 + theta (F2 + ...)))) with F0 = b, F1 = e_0 - b,
// F2 = 2 b - e_0 - e_12 and F3..F6 the rows of kD, all per unit h K.
VectorXd dense_weights(double theta) {
  const VectorXd b = weights_b();
  VectorXd e0 = VectorXd::Zero(kS), e12 = VectorXd::Zero(kS);
  e0(0) = 1.0;
  e12(tab::kStages) = 1.0;
  std::vector<VectorXd> f{b, e0 - b, 2.0 * b - e0 - e12};
  for (int r = 0; r < 4; ++r) f.push_back(Eigen::Map<const VectorXd>(tab::kD[r], kS));
  VectorXd w = VectorXd::Zero(kS);
  for (int i = static_cast<int>(f.size()) - 1; i >= 0; --i) {
    w = (w + f[i]) * (i % 2 == 0 ? theta : 1.0 - theta);
  }
  return w;
}

// The coefficients carry 30 printed digits, rounded to double; sums over up to 16 stages of
// products of up to eight O(1..50) numbers keep ~1e-14 of that (observed <= 2.5e-15).
constexpr double kCoefficientTol = 1e-13;
// A condition counts as violated above this (observed >= 2.7e-5 where the theory says it fails).
constexpr double kViolated = 1e-6;

TEST(Dop853Tableau, TreeCountsAreTheNumbersOfRootedTrees) {
  const std::vector<Tree> trees = trees_up_to(9, stage_matrix());
  const int expected[] = {0, 1, 1, 2, 4, 9, 20, 48, 115, 286};  // OEIS A000081
  for (int n = 1; n <= 9; ++n) {
    const auto count =
        std::count_if(trees.begin(), trees.end(), [n](const Tree& t) { return t.order == n; });
    EXPECT_EQ(count, expected[n]) << "order " << n;
  }
}

TEST(Dop853Tableau, RowSumsAreTheNodes) {
  const MatrixXd a = stage_matrix();
  for (int i = 0; i < kS; ++i) EXPECT_NEAR(a.row(i).sum(), tab::kC[i], kCoefficientTol) << i;
}

TEST(Dop853Tableau, PropagatedSolutionIsOfOrderEightExactly) {
  const std::vector<Tree> trees = trees_up_to(9, stage_matrix());
  const std::vector<double> r = residuals_by_order(trees, weights_b(), 9);
  for (int n = 1; n <= 8; ++n) EXPECT_LT(r[n], kCoefficientTol) << "order " << n;
  EXPECT_GT(r[9], kViolated);  // an order-9 condition fails: the check can fail
}

TEST(Dop853Tableau, ErrorEstimatorsAreOfOrdersFiveAndThree) {
  const std::vector<Tree> trees = trees_up_to(6, stage_matrix());
  VectorXd er = VectorXd::Zero(kS), bhh = VectorXd::Zero(kS);
  for (int j = 0; j < tab::kStages; ++j) {
    er(j) = tab::kEr[j];
    bhh(j) = tab::kBhh[j];
  }
  // err5 = h er' K is x1 minus a 5th-order solution with weights b - er.
  const std::vector<double> r5 = residuals_by_order(trees, weights_b() - er, 6);
  for (int n = 1; n <= 5; ++n) EXPECT_LT(r5[n], kCoefficientTol) << "order " << n;
  EXPECT_GT(r5[6], kViolated);
  // err3 = h (b - bhh)' K is x1 minus a 3rd-order solution with weights bhh.
  const std::vector<double> r3 = residuals_by_order(trees, bhh, 4);
  for (int n = 1; n <= 3; ++n) EXPECT_LT(r3[n], kCoefficientTol) << "order " << n;
  EXPECT_GT(r3[4], kViolated);
}

TEST(Dop853Tableau, ContinuousExtensionIsOfOrderSeven) {
  const std::vector<Tree> trees = trees_up_to(8, stage_matrix());
  for (double theta : {0.1, 0.37, 0.5, 0.83}) {
    const std::vector<double> r = residuals_by_order(trees, dense_weights(theta), 8, theta);
    for (int n = 1; n <= 7; ++n)
      EXPECT_LT(r[n], kCoefficientTol) << "theta " << theta << ", order " << n;
    EXPECT_GT(r[8], kViolated) << "theta " << theta;
  }
  // At theta = 1 it is the step's end, x1, of order 8.
  EXPECT_LT((dense_weights(1.0) - weights_b()).cwiseAbs().maxCoeff(), kCoefficientTol);
}

TEST(Dop853Tableau, OrderConditionsSeeAPerturbedCoefficient) {
  MatrixXd a = stage_matrix();
  a(8, 5) *= 1.0 + 1e-9;  // a_{9,6} of dop853.f, 27.59...: moves stage 8 by ~3e-8 per unit h
  const std::vector<Tree> trees = trees_up_to(8, a);
  const std::vector<double> r = residuals_by_order(trees, weights_b(), 8);
  double worst = 0.0;
  for (int n = 1; n <= 8; ++n) worst = std::max(worst, r[n]);
  EXPECT_GT(worst, 100.0 * kCoefficientTol);
}

// x' = -2 t x^2, x(0) = 1: x = 1 / (1 + t^2). Nonlinear and non-autonomous, so the elementary
// differentials of every tree are nonzero (a linear test problem sees only the tall trees).
class RationalDecay final : public OdeSystem {
 public:
  int dimension() const override { return 1; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = -2.0 * t * x[0] * x[0];
  }
  static double exact(double t) { return 1.0 / (1.0 + t * t); }
};

IntegratorOptions fixed_step_options(double h) {
  IntegratorOptions options;
  options.rtol = 0.5;
  options.atol = 1e6;  // the error norm is ~|err| / 1e6 << 1: every step passes
  options.initial_step = h;
  options.max_step = h;
  return options;
}

// The propagated solution at fixed steps, and the dense output at the quarter points: global
// slope 8 for both (the continuous extension's local error O(h^8) adds to the O(h^8) global error).
TEST(Dop853, EighthOrderAtFixedStepsWithSeventhOrderDenseOutput) {
  RationalDecay system;
  constexpr double kEnd = 3.0;
  std::vector<double> hs, errors, dense_errors;
  VectorXd x(1);
  for (double h : {0.3, 0.2, 0.15, 0.1}) {
    auto integrator = make_integrator(IntegratorKind::kDop853, fixed_step_options(h));
    integrator->initialize(system, 0.0, VectorXd::Ones(1));
    double dense_error = 0.0;
    while (integrator->time() < kEnd * (1.0 - 1e-12)) {
      ASSERT_EQ(integrator->step(kEnd), StepStatus::kOk);
      for (double s : {0.25, 0.5, 0.75}) {
        const double t =
            integrator->previous_time() + s * (integrator->time() - integrator->previous_time());
        integrator->interpolate(t, x);
        dense_error = std::max(dense_error, std::abs(x[0] - RationalDecay::exact(t)));
      }
    }
    EXPECT_EQ(integrator->stats().steps, std::lround(kEnd / h));
    EXPECT_EQ(integrator->stats().rejected_steps, 0);
    hs.push_back(h);
    errors.push_back(std::abs(integrator->state()[0] - RationalDecay::exact(kEnd)));
    dense_errors.push_back(dense_error);
  }
  const double slope = log_log_slope(hs, errors);
  const double dense_slope = log_log_slope(hs, dense_errors);
  std::printf("[ dop853   ] errors at t = 3: %.2e %.2e %.2e %.2e, slope %.2f; dense %.2f\n",
              errors[0], errors[1], errors[2], errors[3], slope, dense_slope);
  // Four points over a factor 3 in h: higher-order terms move the fit by a few tenths.
  EXPECT_NEAR(slope, 8.0, 0.5);
  EXPECT_NEAR(dense_slope, 8.0, 0.5);
}

// The dense output's three extra stages are paid only on steps that are interpolated, and more
// than once per step never.
TEST(Dop853, DenseOutputStagesAreEvaluatedOncePerInterpolatedStep) {
  HarmonicOscillator system(1.0);
  IntegratorOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  auto integrator = make_integrator(IntegratorKind::kDop853, options);
  integrator->initialize(system, 0.0, Eigen::Vector2d(1.0, 0.0));
  constexpr double kFar = 1e3;                         // no step lands on it
  ASSERT_EQ(integrator->step(kFar), StepStatus::kOk);  // the first step also pays hinit
  VectorXd x(2);
  for (int k = 0; k < 20; ++k) {
    const IntegratorStats before = integrator->stats();
    ASSERT_EQ(integrator->step(kFar), StepStatus::kOk);
    const bool interpolated = k % 2 == 0;
    if (interpolated) {
      for (double s : {0.2, 0.5, 0.9}) {
        const double t0 = integrator->previous_time(), t1 = integrator->time();
        const double t = t0 + s * (t1 - t0);
        integrator->interpolate(t, x);
        EXPECT_LT(max_abs_error(x, system.exact(t, Eigen::Vector2d(1.0, 0.0))), 1e-7);
      }
    }
    const IntegratorStats after = integrator->stats();
    const long rejected = after.rejected_steps - before.rejected_steps;
    EXPECT_EQ(after.rhs_evaluations - before.rhs_evaluations,
              12 + 11 * rejected + (interpolated ? 3 : 0))
        << "step " << k;
  }
}

// A failed step leaves the last accepted step's dense output intact, even when it was not built
// before the failure (the trial stages are kept apart from the accepted ones).
TEST(Dop853, FailedStepKeepsTheLastAcceptedDenseOutput) {
  NanAfter system(1.0);  // x' = -x, NaN for t > 1
  IntegratorOptions options;
  options.rtol = 1e-10;
  options.atol = 1e-12;
  auto integrator = make_integrator(IntegratorKind::kDop853, options);
  integrator->initialize(system, 0.0, VectorXd::Ones(1));
  StepStatus status = StepStatus::kOk;
  while (status == StepStatus::kOk && integrator->time() < 5.0) status = integrator->step(5.0);
  ASSERT_EQ(status, StepStatus::kNonFinite);
  const double t0 = integrator->previous_time(), t1 = integrator->time();
  ASSERT_LT(t0, t1);
  ASSERT_LE(t1, 1.0);
  VectorXd x(1);
  for (double s : {0.0, 0.3, 0.7, 1.0}) {
    const double t = t0 + s * (t1 - t0);
    integrator->interpolate(t, x);
    EXPECT_NEAR(x[0], std::exp(-t), 1e-9) << "s = " << s;
  }
}

// What the method is for: at tight tolerances it needs far fewer evaluations than DOPRI5 for the
// same accuracy (nonlinear pendulum, 10 periods, rtol 1e-10).
TEST(Dop853, TightToleranceTakesFewerEvaluationsThanDopri5) {
  test_systems::Pendulum system;
  const VectorXd x0 = Eigen::Vector2d(1.0, 0.0);
  constexpr double kEnd = 20.0;
  IntegratorOptions reference_options;
  reference_options.rtol = 1e-13;
  reference_options.atol = 1e-15;
  auto reference = make_integrator(IntegratorKind::kDop853, reference_options);
  reference->initialize(system, 0.0, x0);
  const RunResult exact = integrate(*reference, kEnd);
  IntegratorOptions options;
  options.rtol = 1e-10;
  options.atol = 1e-12;
  auto dop853 = make_integrator(IntegratorKind::kDop853, options);
  auto dopri5 = make_integrator(IntegratorKind::kDopri5, options);
  dop853->initialize(system, 0.0, x0);
  dopri5->initialize(system, 0.0, x0);
  const RunResult a = integrate(*dop853, kEnd);
  const RunResult b = integrate(*dopri5, kEnd);
  ASSERT_EQ(a.status, StepStatus::kOk);
  ASSERT_EQ(b.status, StepStatus::kOk);
  const double error_a = max_abs_error(a.x, exact.x), error_b = max_abs_error(b.x, exact.x);
  std::printf(
      "[ dop853   ] pendulum rtol 1e-10: dop853 %ld evaluations, error %.1e; dopri5 %ld, "
      "error %.1e\n",
      a.stats.rhs_evaluations, error_a, b.stats.rhs_evaluations, error_b);
  EXPECT_LT(2 * a.stats.rhs_evaluations, b.stats.rhs_evaluations);
  EXPECT_LT(error_a, 10.0 * error_b);  // and not by being less accurate
}

}  // namespace
}  // namespace cranelab

// The "rodas4" integrator (src/integrators/rodas4.cpp): its coefficients against the order
// conditions of Rosenbrock methods, its measured order, the stiff behaviour it exists for, and the
// quadrature columns it skips. The behaviour it shares with the other integrators (closed forms,
// landing on stop times, failure statuses, no allocation) is in test_integrators.cpp.
//
// The classical form of a Rosenbrock method (Hairer & Wanner II, §IV.7, (7.4)) is
//   k_i = h f(x0 + sum_{j<i} alpha_ij k_j) + h J sum_{j<=i} gamma_ij k_j,   x1 = x0 + sum b_i k_i,
// and the transformed one the code uses has a = alpha Gamma^-1, C = diag(1/gamma) - Gamma^-1,
// m = b' Gamma^-1 (Hairer & Wanner (7.17)-(7.18)). The tests invert that map.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "cranelab/integrator.h"
#include "cranelab/ode_system.h"
#include "integrator_test_systems.h"
#include "rodas4_tableau.h"

namespace cranelab {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using test_systems::integrate;
using test_systems::log_log_slope;
using test_systems::RunResult;
using test_systems::fixed_steps;
using test_systems::ProtheroRobinson;
namespace tab = rodas4_tableau;

constexpr int kS = tab::kStages;

// The classical coefficients recovered from the transformed ones.
struct Classical {
  MatrixXd alpha;   // strictly lower
  MatrixXd gamma;   // lower, gamma on the diagonal
  VectorXd b;       // propagated solution
  VectorXd b_hat;   // embedded solution
};

Classical classical() {
  MatrixXd a = MatrixXd::Zero(kS, kS), c = MatrixXd::Zero(kS, kS);
  for (int i = 1; i < kS; ++i) {
    for (int j = 0; j < i; ++j) {
      a(i, j) = tab::kA[i][j];
      c(i, j) = tab::kC[i][j];
    }
  }
  const MatrixXd gamma_inverse = MatrixXd::Identity(kS, kS) / tab::kGamma - c;
  Classical m;
  m.gamma = gamma_inverse.inverse();
  m.alpha = a * m.gamma;
  // x1 = X_6 + K_6: m = (a_61..a_65, 1); the embedded X_6: (a_61..a_65, 0).
  VectorXd weights(kS), weights_hat(kS);
  for (int j = 0; j < kS - 1; ++j) weights(j) = weights_hat(j) = tab::kA[kS - 1][j];
  weights(kS - 1) = 1.0;
  weights_hat(kS - 1) = 0.0;
  m.b = m.gamma.transpose() * weights;
  m.b_hat = m.gamma.transpose() * weights_hat;
  return m;
}

// The printed coefficients carry 16 digits (the alpha_i and gamma_i 3-4, but exactly); sums of
// products of a few O(10) numbers keep ~1e-13 of that.
constexpr double kCoefficientTol = 1e-12;

TEST(Rodas4Tableau, RowSumsAreThePrintedAlphaAndGamma) {
  const Classical m = classical();
  for (int i = 0; i < kS; ++i) {
    EXPECT_NEAR(m.gamma(i, i), tab::kGamma, kCoefficientTol) << i;
    EXPECT_NEAR(m.alpha.row(i).sum(), tab::kAlpha[i], kCoefficientTol) << i;
    EXPECT_NEAR(m.gamma.row(i).sum(), tab::kGammaSum[i], kCoefficientTol) << i;
    for (int j = i + 1; j < kS; ++j) EXPECT_NEAR(m.gamma(i, j), 0.0, kCoefficientTol);
  }
}

// Hairer & Wanner II, Table 7.1: the conditions for order 1..4 in beta_ij = alpha_ij + gamma_ij,
// beta'_i = sum_{j<i} beta_ij, alpha_i = sum_j alpha_ij. Returns the residual of each condition up
// to `order` for weights w.
std::vector<double> order_residuals(const Classical& m, const VectorXd& w, int order) {
  const double g = tab::kGamma;
  MatrixXd beta = m.alpha + m.gamma;
  beta.diagonal().setZero();  // the sums below run over j < i
  const VectorXd alpha_i = m.alpha.rowwise().sum();
  const VectorXd beta_i = beta.rowwise().sum();
  const VectorXd a2 = alpha_i.array().square();
  std::vector<double> r;
  r.push_back(w.sum() - 1.0);
  if (order >= 2) r.push_back(w.dot(beta_i) - (0.5 - g));
  if (order >= 3) {
    r.push_back(w.dot(a2) - 1.0 / 3.0);
    r.push_back(w.dot(beta * beta_i) - (1.0 / 6.0 - g + g * g));
  }
  if (order >= 4) {
    r.push_back(w.dot(alpha_i.array().cube().matrix()) - 0.25);
    r.push_back(w.dot((alpha_i.array() * (m.alpha * beta_i).array()).matrix()) -
                (1.0 / 8.0 - g / 3.0));
    r.push_back(w.dot(beta * a2) - (1.0 / 12.0 - g / 3.0));
    r.push_back(w.dot(beta * (beta * beta_i)) -
                (1.0 / 24.0 - g / 2.0 + 1.5 * g * g - g * g * g));
  }
  return r;
}

TEST(Rodas4Tableau, SatisfiesTheOrderConditions) {
  const Classical m = classical();
  const std::vector<double> main = order_residuals(m, m.b, 4);
  const std::vector<double> embedded = order_residuals(m, m.b_hat, 3);
  for (std::size_t k = 0; k < main.size(); ++k) {
    EXPECT_LT(std::abs(main[k]), kCoefficientTol) << "order condition " << k + 1;
  }
  for (std::size_t k = 0; k < embedded.size(); ++k) {
    EXPECT_LT(std::abs(embedded[k]), kCoefficientTol) << "embedded condition " << k + 1;
  }
  // The check can fail: the embedded method (weights of X_6) is of order 3 only, and a 1e-6
  // change in one printed coefficient shows in the order-4 residuals.
  const std::vector<double> embedded4 = order_residuals(m, m.b_hat, 4);
  double worst = 0.0;
  for (std::size_t k = 4; k < embedded4.size(); ++k) worst = std::max(worst, std::abs(embedded4[k]));
  EXPECT_GT(worst, 1e-4);
}

TEST(Rodas4Tableau, OrderConditionsSeeAPerturbedCoefficient) {
  // Recompute with one transformed coefficient off by 1e-6 (relative): the residuals of order 4
  // move by ~1e-7, far above kCoefficientTol.
  const Classical m = classical();
  Classical p = m;
  MatrixXd a = p.alpha * p.gamma.inverse();
  a(3, 1) *= 1.0 + 1e-6;
  p.alpha = a * p.gamma;
  const std::vector<double> r = order_residuals(p, p.b, 4);
  double worst = 0.0;
  for (double v : r) worst = std::max(worst, std::abs(v));
  EXPECT_GT(worst, 100.0 * kCoefficientTol);
}

// R(z) = 1 + z b' (I - z B)^-1 1, B = alpha + Gamma (Hairer & Wanner II, (7.14)).
std::complex<double> stability(const Classical& m, const VectorXd& w, std::complex<double> z) {
  using Cm = Eigen::Matrix<std::complex<double>, Eigen::Dynamic, Eigen::Dynamic>;
  using Cv = Eigen::Matrix<std::complex<double>, Eigen::Dynamic, 1>;
  const Cm b = (m.alpha + m.gamma).cast<std::complex<double>>();
  const Cm lhs = Cm::Identity(kS, kS) - z * b;
  const Cv x = lhs.partialPivLu().solve(Cv::Ones(kS));
  return 1.0 + z * w.cast<std::complex<double>>().dot(x);
}

TEST(Rodas4Tableau, IsAStableAndLStable) {
  const Classical m = classical();
  // Stiffly accurate: b is the last row of alpha + Gamma, so R(inf) = 0 (Hairer & Wanner, (7.22)).
  const VectorXd last = (m.alpha + m.gamma).row(kS - 1).transpose();
  EXPECT_LT((last - m.b).cwiseAbs().maxCoeff(), kCoefficientTol);
  EXPECT_LT(std::abs(stability(m, m.b, {-1e12, 0.0})), 1e-9);
  // A-stable: |R| <= 1 on the imaginary axis (the maximum principle covers the half plane).
  double worst = 0.0;
  for (double y = 1e-3; y < 1e8; y *= 1.05) {
    worst = std::max(worst, std::abs(stability(m, m.b, {0.0, y})));
  }
  std::printf("[ rodas4   ] max |R(iy)| = %.15f, |R(-1e12)| = %.2e\n", worst,
              std::abs(stability(m, m.b, {-1e12, 0.0})));
  EXPECT_LE(worst, 1.0 + 1e-12);
  // Lightly damped stiff oscillations (a 2810 rad/s cable mode stepped at h = 10 ms) are damped,
  // not amplified.
  EXPECT_LT(std::abs(stability(m, m.b, {-0.56, 28.1})), 1.0);
}

// ---------------------------------------------------------------------------------------------
// Measured behaviour
// ---------------------------------------------------------------------------------------------

// x' = -2 t x^2 (x = 1 / (1 + t^2)) and y' = x (y = atan t): non-autonomous, nonlinear, with a
// quadrature component that can be declared as such.
class Rational final : public OdeSystem {
 public:
  explicit Rational(bool declare_quadrature) : declare_(declare_quadrature) {}
  int dimension() const override { return 2; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    ++evaluations;
    xdot[0] = -2.0 * t * x[0] * x[0];
    xdot[1] = x[0];
  }
  bool is_quadrature(int i) const override { return declare_ && i == 1; }
  static Eigen::Vector2d exact(double t) { return {1.0 / (1.0 + t * t), std::atan(t)}; }
  long evaluations = 0;

 private:
  bool declare_;
};

TEST(Rodas4, FourthOrderAtFixedStepsOnANonAutonomousProblem) {
  constexpr double kEnd = 2.0;
  std::vector<double> hs, errors, dense_errors;
  for (double h : {0.1, 0.05, 0.025, 0.0125}) {
    Rational system(false);
    auto integrator = make_integrator(IntegratorKind::kRodas4, fixed_steps(h));
    integrator->initialize(system, 0.0, Eigen::Vector2d(1.0, 0.0));
    double dense = 0.0;
    VectorXd mid(2);
    while (integrator->time() < kEnd) {
      ASSERT_EQ(integrator->step(kEnd), StepStatus::kOk);
      const double tm = 0.5 * (integrator->previous_time() + integrator->time());
      integrator->interpolate(tm, mid);
      dense = std::max(dense, (mid - Rational::exact(tm)).cwiseAbs().maxCoeff());
    }
    const IntegratorStats st = integrator->stats();
    EXPECT_EQ(st.rejected_steps, 0);
    EXPECT_NEAR(static_cast<double>(st.steps), kEnd / h, 1.0);
    hs.push_back(h);
    errors.push_back((integrator->state() - Rational::exact(kEnd)).cwiseAbs().maxCoeff());
    dense_errors.push_back(dense);
  }
  const double slope = log_log_slope(hs, errors);
  const double dense_slope = log_log_slope(hs, dense_errors);
  std::printf("[ rodas4   ] errors at t = 2: %.2e %.2e %.2e %.2e, slope %.2f; dense %.2f\n",
              errors[0], errors[1], errors[2], errors[3], slope, dense_slope);
  // Order 4; a wrong f_t term (the problem is non-autonomous) or coefficient shows as <= 3.
  EXPECT_GT(slope, 3.7);
  EXPECT_LT(slope, 4.5);
  // The cubic Hermite interpolant: O(h^4) locally.
  EXPECT_GT(dense_slope, 3.5);
}

TEST(Rodas4, QuadratureColumnsAreSkippedWithoutChangingTheSolution) {
  IntegratorOptions o;
  o.rtol = 1e-8;
  o.atol = 1e-10;
  o.quadrature_error_control = true;  // the same error test for both: only the columns differ
  Rational plain(false), declared(true);
  auto a = make_integrator(IntegratorKind::kRodas4, o);
  auto b = make_integrator(IntegratorKind::kRodas4, o);
  a->initialize(plain, 0.0, Eigen::Vector2d(1.0, 0.0));
  b->initialize(declared, 0.0, Eigen::Vector2d(1.0, 0.0));
  const RunResult ra = integrate(*a, 3.0), rb = integrate(*b, 3.0);
  ASSERT_EQ(ra.status, StepStatus::kOk);
  ASSERT_EQ(rb.status, StepStatus::kOk);
  // The skipped column is exactly zero (f does not read y), so only the rounding of the solves
  // differs (a 2x2 LU against a 1x1 one and a substitution), and the step sequence is the same.
  // Per step that is a few ulps; over the run's ~50 steps it stays below 1e4 ulps of |x| ~ 1.
  EXPECT_EQ(ra.stats.steps, rb.stats.steps);
  EXPECT_EQ(ra.stats.jacobian_evaluations, rb.stats.jacobian_evaluations);
  EXPECT_LT((ra.x - rb.x).cwiseAbs().maxCoeff(), 1e-12);
  // One evaluation fewer per Jacobian.
  EXPECT_EQ(ra.stats.rhs_evaluations - rb.stats.rhs_evaluations, ra.stats.jacobian_evaluations);
  EXPECT_EQ(plain.evaluations, ra.stats.rhs_evaluations);
  EXPECT_LT((rb.x - Rational::exact(3.0)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(Rodas4, StepsOverAStiffModeAndStaysOnTheSlowSolution) {
  ProtheroRobinson system(-1e6);
  IntegratorOptions o;
  o.rtol = 1e-6;
  o.atol = 1e-8;
  auto integrator = make_integrator(IntegratorKind::kRodas4, o);
  integrator->initialize(system, 0.0, VectorXd::Zero(1));
  const RunResult r = integrate(*integrator, 10.0);
  ASSERT_EQ(r.status, StepStatus::kOk);
  std::printf("[ rodas4   ] Prothero-Robinson lambda = -1e6: %ld steps (%ld rejected), error %.2e\n",
              r.stats.steps, r.stats.rejected_steps, std::abs(r.x[0] - std::sin(10.0)));
  // The slow solution sin t over 10 s at rtol 1e-6 takes O(100) steps of a 4th-order method;
  // 3 million would be needed for stability alone by an explicit one.
  EXPECT_LT(r.stats.steps, 1000);
  EXPECT_LT(std::abs(r.x[0] - std::sin(10.0)), 1e-5);
}

// A stiff linear oscillator with light damping (zeta = 0.02 at 2810 rad/s, the Section 3.4 cable's
// second mode) coupled to a slow one: the stiff mode, started at rest, stays quiet and the
// integrator steps far past its period.
TEST(Rodas4, LightlyDampedStiffModeAtRestDoesNotPinTheStep) {
  test_systems::StiffModeUnderSlowOne system;
  IntegratorOptions o;
  o.rtol = 1e-6;
  o.atol = 1e-8;
  auto integrator = make_integrator(IntegratorKind::kRodas4, o);
  // Fast mode on its quasi-static path: x2 = x0, x3 = x1 (to O(1 / w^2)).
  const Eigen::Vector4d x0(1.0, 0.0, 1.0, 0.0);
  integrator->initialize(system, 0.0, x0);
  const RunResult r = integrate(*integrator, 20.0);
  ASSERT_EQ(r.status, StepStatus::kOk);
  std::printf("[ rodas4   ] slow + 2810 rad/s mode, 20 s: %ld steps; x = %.8f (cos 20 = %.8f)\n",
              r.stats.steps, r.x[0], std::cos(20.0));
  // Explicit RK4 at its stability limit would take 20 s * 2810 / 2.83 = 20,000 steps.
  EXPECT_LT(r.stats.steps, 2000);
  EXPECT_NEAR(r.x[0], std::cos(20.0), 1e-4);
  EXPECT_NEAR(r.x[2], std::cos(20.0), 1e-4);
}

}  // namespace
}  // namespace cranelab

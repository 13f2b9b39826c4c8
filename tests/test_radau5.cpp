// The "radau5" integrator (src/integrators/radau5.cpp): its coefficients against the Radau IIA
// method they come from, its measured order, the stiff behaviour it exists for, the reuse of its
// Jacobian, and the quadratures it solves by substitution. The behaviour it shares with the other
// integrators (closed forms, landing on stop times, failure statuses, no allocation, quadratures
// out of the error test) is in test_integrators.cpp.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "cranelab/integrator.h"
#include "cranelab/ode_system.h"
#include "cranelab/scenario.h"
#include "integrator_test_systems.h"
#include "radau5_tableau.h"

namespace cranelab {
namespace {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using test_systems::integrate;
using test_systems::log_log_slope;
using test_systems::RunResult;
using test_systems::fixed_steps;
using test_systems::ProtheroRobinson;
namespace tab = radau5_tableau;

constexpr double kRoundOff = 1e-14;

// A of the 3-stage collocation method on the Radau points (c1, c2, 1): sum_j a_ij c_j^(k-1) =
// c_i^k / k for k = 1..3 (the simplifying condition C(3)), solved as a Vandermonde system.
Matrix3d collocation_matrix() {
  const Vector3d c(tab::kC1, tab::kC2, 1.0);
  Matrix3d v, rhs;
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 3; ++j) v(k, j) = std::pow(c(j), k);
    for (int i = 0; i < 3; ++i) rhs(k, i) = std::pow(c(i), k + 1) / (k + 1);
  }
  return v.lu().solve(rhs).transpose();  // row i: a_i1, a_i2, a_i3
}

Matrix3d table(const double (&m)[3][3]) {
  Matrix3d out;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out(i, j) = m[i][j];
  return out;
}

TEST(Radau5Tableau, NodesAreTheRadauPoints) {
  // The zeros of the Radau polynomial d^2/dx^2 (x^3 (x - 1)^2) other than 1: 10 x^2 - 8 x + 1.
  for (double c : {tab::kC1, tab::kC2}) EXPECT_NEAR(10.0 * c * c - 8.0 * c + 1.0, 0.0, kRoundOff);
  // Radau IIA is B(5): its weights (the last row of A) integrate t^4 exactly.
  const Matrix3d a = collocation_matrix();
  const Vector3d c(tab::kC1, tab::kC2, 1.0);
  for (int k = 1; k <= 5; ++k) {
    double sum = 0.0;
    for (int j = 0; j < 3; ++j) sum += a(2, j) * std::pow(c(j), k - 1);
    EXPECT_NEAR(sum, 1.0 / k, kRoundOff) << "B(" << k << ")";
  }
}

TEST(Radau5Tableau, TransformBlockDiagonalisesTheInverseOfA) {
  const Matrix3d a = collocation_matrix();
  const Matrix3d t = table(tab::kT), ti = table(tab::kTi);
  EXPECT_LT((t * ti - Matrix3d::Identity()).cwiseAbs().maxCoeff(), 1e-15 * 100);
  const Matrix3d block = ti * a.inverse() * t;
  Matrix3d expected = Matrix3d::Zero();
  expected(0, 0) = tab::kGamma;
  expected(1, 1) = expected(2, 2) = tab::kAlpha;
  expected(1, 2) = -tab::kBeta;
  expected(2, 1) = tab::kBeta;
  std::printf(
      "[ radau5   ] T^-1 A^-1 T off the block form by %.1e; gamma %.15f, %.15f +- %.15f i\n",
      (block - expected).cwiseAbs().maxCoeff(), tab::kGamma, tab::kAlpha, tab::kBeta);
  EXPECT_LT((block - expected).cwiseAbs().maxCoeff(), 1e-13);
  // gamma and alpha +- i beta are A^-1's eigenvalues, computed independently.
  const Eigen::Vector3cd eig = a.inverse().eigenvalues();
  int real = 0;
  for (int k = 0; k < 3; ++k) {
    const std::complex<double> e = eig(k);
    if (std::abs(e.imag()) < 1e-12) {
      ++real;
      EXPECT_NEAR(e.real(), tab::kGamma, 1e-12);
    } else {
      EXPECT_NEAR(e.real(), tab::kAlpha, 1e-12);
      EXPECT_NEAR(std::abs(e.imag()), tab::kBeta, 1e-12);
    }
  }
  EXPECT_EQ(real, 1);
}

// The estimate f(x0) + (d1 Z1 + d2 Z2 + d3 Z3) / h vanishes when x is a polynomial of degree <= 3
// (Z_i = x(c_i h) - x(0)): the embedded method is of order 3. Not for degree 4.
TEST(Radau5Tableau, ErrorEstimateIsOfOrderThree) {
  const double d[3] = {tab::kD1, tab::kD2, tab::kD3};
  const double c[3] = {tab::kC1, tab::kC2, 1.0};
  for (int k = 1; k <= 4; ++k) {  // x = t^k, h = 1: x'(0) = (k == 1)
    double e = k == 1 ? 1.0 : 0.0;
    for (int i = 0; i < 3; ++i) e += d[i] * std::pow(c[i], k);
    if (k <= 3) {
      EXPECT_NEAR(e, 0.0, 1e-13) << "t^" << k;
    } else {
      EXPECT_GT(std::abs(e), 1e-3) << "t^4";
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Measured behaviour
// ---------------------------------------------------------------------------------------------

// x' = A x + g(t), non-autonomous, with A a damped rotation and its Jacobian given exactly (the
// system's exact columns), so that one simplified Newton iteration solves the collocation system
// to round-off and steps of any size can be compared: x = (cos 2t, sin t) e^(-t / 2) is the exact
// solution for the g below.
class ForcedLinear final : public OdeSystem {
 public:
  int dimension() const override { return 2; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    const Eigen::Vector2d e = exact(t), de = exact_rate(t);
    xdot = a() * x + (de - a() * e);
  }
  ColumnRange exact_jacobian_columns() const override { return {0, 2}; }
  bool jacobian_columns(double, const Eigen::Ref<const VectorXd>&,
                        const Eigen::Ref<const VectorXd>&, Eigen::Ref<MatrixXd> columns) override {
    columns = a();
    return true;
  }
  static Eigen::Matrix2d a() { return (Eigen::Matrix2d() << -0.3, 2.0, -1.5, -0.4).finished(); }
  static Eigen::Vector2d exact(double t) {
    return std::exp(-0.5 * t) * Eigen::Vector2d(std::cos(2.0 * t), std::sin(t));
  }
  static Eigen::Vector2d exact_rate(double t) {
    const double s = std::exp(-0.5 * t);
    return s * Eigen::Vector2d(-2.0 * std::sin(2.0 * t) - 0.5 * std::cos(2.0 * t),
                               std::cos(t) - 0.5 * std::sin(t));
  }
};

TEST(Radau5, FifthOrderAtFixedStepsAndThirdOrderDenseOutput) {
  constexpr double kEnd = 4.0;
  std::vector<double> hs, errors, dense_errors;
  for (double h : {0.4, 0.2, 0.1, 0.05}) {
    ForcedLinear system;
    auto integrator = make_integrator(IntegratorKind::kRadau5, fixed_steps(h));
    integrator->initialize(system, 0.0, ForcedLinear::exact(0.0));
    double dense = 0.0;
    VectorXd x(2);
    while (integrator->time() < kEnd) {
      ASSERT_EQ(integrator->step(kEnd), StepStatus::kOk);
      for (double s : {0.25, 0.5, 0.75}) {
        const double t =
            integrator->previous_time() + s * (integrator->time() - integrator->previous_time());
        integrator->interpolate(t, x);
        dense = std::max(dense, (x - ForcedLinear::exact(t)).cwiseAbs().maxCoeff());
      }
    }
    const IntegratorStats st = integrator->stats();
    EXPECT_EQ(st.rejected_steps, 0);
    EXPECT_NEAR(static_cast<double>(st.steps), kEnd / h, 1.0);
    hs.push_back(h);
    errors.push_back((integrator->state() - ForcedLinear::exact(kEnd)).cwiseAbs().maxCoeff());
    dense_errors.push_back(dense);
  }
  const double slope = log_log_slope(hs, errors);
  const double dense_slope = log_log_slope(hs, dense_errors);
  std::printf(
      "[ radau5   ] errors at t = 4: %.2e %.2e %.2e %.2e, slope %.2f; dense %.2e .. %.2e, "
      "slope %.2f\n",
      errors[0], errors[1], errors[2], errors[3], slope, dense_errors[0], dense_errors[3],
      dense_slope);
  // Order 5 at the step ends (2s - 1); a wrong node, T entry or eigenvalue shows as <= 3.
  EXPECT_GT(slope, 4.6);
  EXPECT_LT(slope, 5.6);
  // The collocation polynomial inside the steps: stage order 3, O(h^4) locally.
  EXPECT_GT(dense_slope, 3.6);
}

TEST(Radau5, StepsOverAStiffModeAndStaysOnTheSlowSolution) {
  ProtheroRobinson system(-1e6);
  IntegratorOptions o;
  o.rtol = 1e-6;
  o.atol = 1e-8;
  auto integrator = make_integrator(IntegratorKind::kRadau5, o);
  integrator->initialize(system, 0.0, VectorXd::Zero(1));
  const RunResult r = integrate(*integrator, 10.0);
  ASSERT_EQ(r.status, StepStatus::kOk);
  std::printf(
      "[ radau5   ] Prothero-Robinson lambda = -1e6: %ld steps (%ld rejected), %ld "
      "Jacobians, error %.2e\n",
      r.stats.steps, r.stats.rejected_steps, r.stats.jacobian_evaluations,
      std::abs(r.x[0] - std::sin(10.0)));
  // 3 million steps for stability alone by an explicit method.
  EXPECT_LT(r.stats.steps, 500);
  EXPECT_LT(std::abs(r.x[0] - std::sin(10.0)), 1e-5);
  // A linear problem: the Newton iteration contracts at once and J is kept, not rebuilt per step.
  EXPECT_LT(r.stats.jacobian_evaluations, r.stats.steps);
}

// x' = -a(t) (x - cos t) - sin t, x = cos t for any a: a stiff decay whose rate a(t) = 1e4 (2 + sin
// 3t) changes by up to a third within a step. Its Jacobian -a(t) is given exactly, and every
// request for it is recorded.
class VaryingStiffDecay final : public OdeSystem {
 public:
  int dimension() const override { return 1; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    calls.push_back({t, x(0)});
    xdot(0) = f(t, x(0));
  }
  ColumnRange exact_jacobian_columns() const override { return {0, 1}; }
  bool jacobian_columns(double t, const Eigen::Ref<const VectorXd>& x,
                        const Eigen::Ref<const VectorXd>& f_given,
                        Eigen::Ref<MatrixXd> columns) override {
    requests.push_back({t, x(0), f_given(0) - f(t, x(0))});
    columns(0, 0) = -rate(t);
    return true;
  }
  static double rate(double t) { return 1e4 * (2.0 + std::sin(3.0 * t)); }
  static double f(double t, double x) { return -rate(t) * (x - std::cos(t)) - std::sin(t); }
  struct Request {
    double t, x, f_mismatch;  // f_mismatch: the f passed in minus f(t, x)
  };
  std::vector<Request> requests;
  std::vector<std::pair<double, double>> calls;  // (t, x) of every evaluation asked for
};

// J for a step from t_n of size h is taken at the middle node t_n + c2 h, on the last step's
// collocation polynomial extrapolated there (where the Newton iteration starts), with f at that
// point, which the iteration's first evaluation there reuses: f is asked for once at that point.
// The first step, which has no polynomial, takes J at (t0, x0).
TEST(Radau5, JacobianIsTakenAtTheMiddleNodeOfTheStep) {
  VaryingStiffDecay system;
  IntegratorOptions o;
  o.rtol = 1e-6;
  o.atol = 1e-8;
  auto integrator = make_integrator(IntegratorKind::kRadau5, o);
  integrator->initialize(system, 0.0, VectorXd::Ones(1));
  int checked = 0;
  long rejected = 0;
  // The last step's dense output (the cubic collocation polynomial) at four nodes, to extrapolate
  // it independently by Lagrange's formula.
  double nodes[4] = {}, values[4] = {};
  const auto extrapolate = [&](double t) {
    double sum = 0.0;
    for (int i = 0; i < 4; ++i) {
      double w = values[i];
      for (int j = 0; j < 4; ++j)
        if (j != i) w *= (t - nodes[j]) / (nodes[i] - nodes[j]);
      sum += w;
    }
    return sum;
  };
  while (integrator->time() < 5.0) {
    const std::size_t before = system.requests.size();
    ASSERT_EQ(integrator->step(5.0), StepStatus::kOk);
    const double t0 = integrator->previous_time(), h = integrator->time() - t0;
    const long rejected_now = integrator->stats().rejected_steps;
    for (std::size_t r = before; r < system.requests.size(); ++r) {
      const VaryingStiffDecay::Request& q = system.requests[r];
      EXPECT_EQ(q.f_mismatch, 0.0) << "J's f is not f at J's point, t = " << q.t;
      if (t0 > 0.0) {
        EXPECT_NEAR(q.x, extrapolate(q.t), 1e-9 * (1.0 + std::abs(q.x)))
            << "J's point is not on the last step's polynomial, t = " << q.t;
        EXPECT_EQ(std::count(system.calls.begin(), system.calls.end(), std::pair(q.t, q.x)), 1)
            << "f evaluated again at J's point, t = " << q.t;
      }
      if (t0 == 0.0) {
        EXPECT_EQ(q.t, 0.0);
        EXPECT_EQ(q.x, 1.0);
      } else if (rejected_now == rejected) {  // one attempt: its h is the step's
        EXPECT_NEAR(q.t, t0 + tab::kC2 * h, 1e-13) << "step from " << t0;
        ++checked;
      } else {  // retried: J of the first attempt, between the step's start and its first end
        EXPECT_GT(q.t, t0);
      }
    }
    rejected = rejected_now;
    for (int i = 0; i < 4; ++i) {
      nodes[i] = t0 + h * i / 3.0;
      VectorXd x(1);
      integrator->interpolate(nodes[i], x);
      values[i] = x(0);
    }
  }
  std::printf(
      "[ radau5   ] varying stiff decay: %ld steps, %ld Jacobians, %d checked at t + c2 h\n",
      integrator->stats().steps, integrator->stats().jacobian_evaluations, checked);
  EXPECT_GT(checked, 10);
  EXPECT_LT(std::abs(integrator->state()(0) - std::cos(5.0)), 1e-6);
}

// Van der Pol with eps = 1e-6 (Hairer & Wanner II, §IV.10, the standard radau5 test): relaxation
// oscillations with layers of width eps; the steps' Newton iterations fail and shrink the step in
// them. The reference at t = 2 is SciPy's Radau at rtol = atol = 1e-12 (1.7061674375,
// -0.8928100166; Hairer's published values agree to 3e-7).
TEST(Radau5, SolvesTheStiffVanDerPolOscillator) {
  class VanDerPol final : public OdeSystem {
   public:
    int dimension() const override { return 2; }
    void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                     Eigen::Ref<VectorXd> xdot) override {
      xdot[0] = x[1];
      xdot[1] = ((1.0 - x[0] * x[0]) * x[1] - x[0]) / 1e-6;
    }
  } system;
  for (const bool patient : {false, true}) {
    IntegratorOptions o;
    o.rtol = 1e-6;
    o.atol = 1e-6;
    o.radau5_patient_newton = patient;
    auto integrator = make_integrator(IntegratorKind::kRadau5, o);
    integrator->initialize(system, 0.0, Eigen::Vector2d(2.0, -0.66));
    const RunResult r = integrate(*integrator, 2.0);
    ASSERT_EQ(r.status, StepStatus::kOk);
    std::printf(
        "[ radau5   ] Van der Pol eps = 1e-6 to t = 2%s: %ld steps (%ld rejected), %ld "
        "evaluations, %ld Jacobians; x = (%.10f, %.10f)\n",
        patient ? ", patient Newton" : "", r.stats.steps, r.stats.rejected_steps,
        r.stats.rhs_evaluations, r.stats.jacobian_evaluations, r.x[0], r.x[1]);
    EXPECT_NEAR(r.x[0], 1.7061674375, 1e-5) << patient;
    EXPECT_NEAR(r.x[1], -0.8928100166, 1e-5) << patient;
    EXPECT_LT(r.stats.steps, 1000) << patient;
  }
}

// The cable's case: a lightly damped stiff mode (zeta = 0.02 at 2810 rad/s) driven
// quasi-statically by a slow one. radau5 steps far past the stiff period, and with order 5 in
// fewer steps than rodas4 at the same tolerance.
TEST(Radau5, LightlyDampedStiffModeAtRestDoesNotPinTheStep) {
  test_systems::StiffModeUnderSlowOne system;
  IntegratorOptions o;
  o.rtol = 1e-8;
  o.atol = 1e-10;
  const Eigen::Vector4d x0(1.0, 0.0, 1.0, 0.0);
  long steps[2] = {};
  Eigen::Vector4d end[2];
  for (int k = 0; k < 2; ++k) {
    auto integrator =
        make_integrator(k == 0 ? IntegratorKind::kRadau5 : IntegratorKind::kRodas4, o);
    integrator->initialize(system, 0.0, x0);
    const RunResult r = integrate(*integrator, 20.0);
    ASSERT_EQ(r.status, StepStatus::kOk);
    steps[k] = r.stats.steps;
    end[k] = r.x;
    EXPECT_NEAR(r.x[0], std::cos(20.0), 1e-6) << k;
    // The fast mode lags the slow one by 2 zeta x1 / w = 1.3e-5 here.
    EXPECT_NEAR(r.x[2], std::cos(20.0), 1e-4) << k;
  }
  EXPECT_LT((end[0] - end[1]).cwiseAbs().maxCoeff(), 1e-7);
  std::printf("[ radau5   ] slow + 2810 rad/s mode, 20 s at rtol 1e-8: %ld steps (rodas4 %ld)\n",
              steps[0], steps[1]);
  // Explicit RK4 at its stability limit: 20,000 steps.
  EXPECT_LT(steps[0], 2000);
  EXPECT_LT(steps[0], steps[1]);
}

// x' = -2 t x^2 (x = 1 / (1 + t^2)) and y' = x (y = atan t), y declared a quadrature or not, both
// under the error test: the quadrature's column is not differenced (one evaluation fewer per
// Jacobian) and its row is solved by substitution, and the solutions agree.
TEST(Radau5, QuadratureIsSolvedBySubstitutionToTheSameSolution) {
  class Rational final : public OdeSystem {
   public:
    explicit Rational(bool declare) : declare_(declare) {}
    int dimension() const override { return 2; }
    void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                     Eigen::Ref<VectorXd> xdot) override {
      xdot[0] = -2.0 * t * x[0] * x[0];
      xdot[1] = x[0];
    }
    bool is_quadrature(int i) const override { return declare_ && i == 1; }

   private:
    bool declare_;
  };
  IntegratorOptions o;
  o.rtol = 1e-9;
  o.atol = 1e-11;
  o.quadrature_error_control = true;
  Rational plain(false), declared(true);
  auto a = make_integrator(IntegratorKind::kRadau5, o);
  auto b = make_integrator(IntegratorKind::kRadau5, o);
  a->initialize(plain, 0.0, Eigen::Vector2d(1.0, 0.0));
  b->initialize(declared, 0.0, Eigen::Vector2d(1.0, 0.0));
  const RunResult ra = integrate(*a, 3.0), rb = integrate(*b, 3.0);
  ASSERT_EQ(ra.status, StepStatus::kOk);
  ASSERT_EQ(rb.status, StepStatus::kOk);
  const Eigen::Vector2d exact(0.1, std::atan(3.0));
  std::printf(
      "[ radau5   ] quadrature declared / not: %ld / %ld steps, %ld / %ld evaluations, "
      "errors %.1e / %.1e\n",
      rb.stats.steps, ra.stats.steps, rb.stats.rhs_evaluations, ra.stats.rhs_evaluations,
      (rb.x - exact).cwiseAbs().maxCoeff(), (ra.x - exact).cwiseAbs().maxCoeff());
  EXPECT_LT((ra.x - exact).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((rb.x - exact).cwiseAbs().maxCoeff(), 1e-8);
  EXPECT_LT((ra.x - rb.x).cwiseAbs().maxCoeff(), 1e-9);
  // The same iterations, and one evaluation fewer per Jacobian: the declared run differences one
  // column instead of two.
  EXPECT_EQ(rb.stats.steps, ra.stats.steps);
  EXPECT_EQ(rb.stats.jacobian_evaluations, ra.stats.jacobian_evaluations);
  EXPECT_EQ(ra.stats.rhs_evaluations - rb.stats.rhs_evaluations, ra.stats.jacobian_evaluations);
}

// A damped pendulum driven by a slow force with an adaptive-like state z (z' = -x1, read by no
// rate), with and without its kinematic row declared (OdeSystem::second_order_count). The
// eliminated system solves the same Newton equations (the undeclared run's differenced row is
// [0 1 0] to 1e-8 only), so the run converges the same way: steps within 2 %, and the same error
// against a tight dop853 run.
TEST(Radau5, EliminatingTheKinematicRowsKeepsStepsAndAccuracy) {
  class Pendulum final : public OdeSystem {
   public:
    explicit Pendulum(bool declare) : declare_(declare) {}
    int dimension() const override { return 4; }  // [q, v, z, quadrature]
    int second_order_count() const override { return declare_ ? 1 : 0; }
    bool is_quadrature(int i) const override { return i == 3; }
    void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                     Eigen::Ref<VectorXd> xdot) override {
      xdot[0] = x[1];
      xdot[1] = -400.0 * std::sin(x[0]) - 0.5 * x[1] + std::cos(t) + 0.1 * x[2];
      xdot[2] = -x[1];
      xdot[3] = x[1] * x[1];
    }

   private:
    bool declare_;
  };
  const Eigen::Vector4d x0(1.0, 0.0, 0.0, 0.0);
  IntegratorOptions tight;
  tight.rtol = 1e-13;
  tight.atol = 1e-15;
  Pendulum reference_system(false);
  auto reference = make_integrator(IntegratorKind::kDop853, tight);
  reference->initialize(reference_system, 0.0, x0);
  const RunResult exact = integrate(*reference, 5.0);
  ASSERT_EQ(exact.status, StepStatus::kOk);
  IntegratorOptions o;
  o.rtol = 1e-9;
  o.atol = 1e-11;
  RunResult runs[2];
  double errors[2];
  for (int k = 0; k < 2; ++k) {
    Pendulum system(k == 1);
    auto integrator = make_integrator(IntegratorKind::kRadau5, o);
    integrator->initialize(system, 0.0, x0);
    runs[k] = integrate(*integrator, 5.0);
    ASSERT_EQ(runs[k].status, StepStatus::kOk);
    errors[k] = (runs[k].x.head(3) - exact.x.head(3)).cwiseAbs().maxCoeff();
  }
  std::printf("[ radau5   ] kinematic row eliminated / not: %ld / %ld steps, errors %.1e / %.1e\n",
              runs[1].stats.steps, runs[0].stats.steps, errors[1], errors[0]);
  EXPECT_NEAR(static_cast<double>(runs[1].stats.steps), static_cast<double>(runs[0].stats.steps),
              0.02 * runs[0].stats.steps);
  EXPECT_LT(errors[1], 3.0 * errors[0]);
  EXPECT_LT(errors[0], 3.0 * errors[1]);
}

constexpr double kK = 100.0, kC = 0.7;  // the oscillator below: w = 10 rad/s

// The elimination itself, sharply: a damped, forced linear oscillator q'' = -k q - c v + g(t) with
// its Jacobian given exactly, at fixed steps. One Newton iteration then solves the collocation
// system to round-off whichever way the linear systems are solved, so the declared run (E1, E2
// reduced to the v row) and the undeclared one (full 2 x 2) agree to round-off at every step,
// for steps from h w = 0.02 to 200 (s = gamma / h from 3.6e3 to 0.36 k^(1/2)).
TEST(Radau5, EliminatedSystemsSolveTheCollocationEquationsExactly) {
  class Oscillator final : public OdeSystem {
   public:
    explicit Oscillator(bool declare) : declare_(declare) {}
    int dimension() const override { return 2; }
    int second_order_count() const override { return declare_ ? 1 : 0; }
    void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                     Eigen::Ref<VectorXd> xdot) override {
      xdot[0] = x[1];
      xdot[1] = -kK * x[0] - kC * x[1] + std::cos(3.0 * t);
    }
    ColumnRange exact_jacobian_columns() const override { return {0, 2}; }
    bool jacobian_columns(double, const Eigen::Ref<const VectorXd>&,
                          const Eigen::Ref<const VectorXd>&,
                          Eigen::Ref<MatrixXd> columns) override {
      columns << 0.0, 1.0, -kK, -kC;
      return true;
    }

   private:
    bool declare_;
  };
  for (double h : {2e-4, 1e-2, 0.5, 2.0}) {
    Eigen::Vector2d ends[2];
    for (int k = 0; k < 2; ++k) {
      Oscillator system(k == 1);
      auto integrator = make_integrator(IntegratorKind::kRadau5, fixed_steps(h));
      integrator->initialize(system, 0.0, Eigen::Vector2d(1.0, 0.0));
      const RunResult r = integrate(*integrator, 40.0 * h);
      ASSERT_EQ(r.status, StepStatus::kOk);
      EXPECT_EQ(r.stats.rejected_steps, 0);
      ends[k] = r.x;
    }
    const double scale = ends[0].cwiseAbs().maxCoeff();
    std::printf("[ radau5   ] h = %g: eliminated / full differ by %.1e (of %.2e)\n", h,
                (ends[1] - ends[0]).cwiseAbs().maxCoeff(), scale);
    EXPECT_LT((ends[1] - ends[0]).cwiseAbs().maxCoeff(), 1e-12 * (1.0 + scale)) << "h = " << h;
  }
}

// The rigid sliding-mode loop of the asmc_payload sweep's nominal crane (Section 4.5, K_d = 1e5,
// its 20 s manoeuvre) under the law of the [controller] lines given, and the simulation lines.
SimulationResult sweep_nominal_run(const std::string& controller, const std::string& simulation) {
  const std::string scenario = R"(
[plant]
nominal_length = 5.5
modes = 0
[initial]
type = "trajectory_start"
[trajectory]
table = [[0, 8, 0, 5, 4, 2], [8, 12, 4, 2, 4, 2], [12, 18, 4, 2, 0, 5], [18, 20, 0, 5, 0, 5]]
stretch = "none"
[controller]
)" + controller + R"(
lambda = [16.0, 4.0]
alpha = 4.0
kd = [1e5, 1e5]
gamma = 1.0
[output]
interval = 0.05
[simulation]
duration = 20.0
)" + simulation;
  return simulate_scenario(parse_scenario(scenario, "<asmc_payload nominal crane>"));
}

// The largest relative difference of the sweep's metrics (or of those named) from the
// reference's.
double sweep_metric_error(const SimulationResult& r, const SimulationResult& reference,
                          std::vector<std::string> names = {}) {
  if (names.empty()) {
    names = {"rms_position_error_x", "rms_position_error_y", "max_position_error_x",
             "max_position_error_y", "max_abs_theta",        "residual_sway",
             "peak_abs_f",           "peak_abs_tau",         "effort_f",
             "effort_tau"};
  }
  double worst = 0.0;
  for (const std::string& name : names) {
    const auto value = [&](const SimulationResult& of) {
      for (const auto& [key, v] : of.metrics)
        if (key == name) return v;
      ADD_FAILURE() << "no metric " << name;
      return 0.0;
    };
    const double ref = value(reference);
    worst = std::max(worst, std::abs(value(r) - ref) / std::abs(ref));
  }
  return worst;
}

long attempts(const SimulationResult& r) { return r.stats.steps + r.stats.rejected_steps; }

// The closed loop's fast poles (about -2e4 and -4e3 1/s, against -17 1/s and slower for the
// motion) leave the first Newton corrections of a long step no smaller than the next, so
// radau5.f's test, which judges from the second iteration, rejects steps the error test would
// accept. The patient test takes them, and stays as close to a tight CVODE run.
TEST(Radau5, PatientNewtonTakesTheSlidingModeLoopsLongSteps) {
  const std::string law = "law = \"asmc_qa\"";
  const SimulationResult reference =
      sweep_nominal_run(law, "integrator = \"cvode\"\nrtol = 1e-10\natol = 1e-12\n");
  const std::string radau5 = "integrator = \"radau5\"\nrtol = 1e-6\natol = 1e-8\n";
  const SimulationResult hairer = sweep_nominal_run(law, radau5);
  const SimulationResult patient = sweep_nominal_run(law, radau5 + "radau5_patient_newton = true\n");
  for (const SimulationResult* r : {&reference, &hairer, &patient})
    ASSERT_EQ(r->status, SimulationStatus::kFinished) << r->reason;

  const double hairer_error = sweep_metric_error(hairer, reference);
  const double patient_error = sweep_metric_error(patient, reference);
  std::printf(
      "[ radau5   ] sliding-mode sweep run, rtol 1e-6: radau5.f's Newton test %ld steps, %ld "
      "rejected, %ld evaluations, metrics within %.1e; patient %ld steps, %ld rejected, %ld "
      "evaluations, within %.1e (of CVODE at rtol 1e-10)\n",
      hairer.stats.steps, hairer.stats.rejected_steps, hairer.stats.rhs_evaluations, hairer_error,
      patient.stats.steps, patient.stats.rejected_steps, patient.stats.rhs_evaluations,
      patient_error);
  EXPECT_GT(hairer.stats.rejected_steps, attempts(hairer) / 4);
  EXPECT_LT(patient.stats.rejected_steps, attempts(patient) / 20);
  EXPECT_LT(patient.stats.steps, 0.7 * hairer.stats.steps);
  EXPECT_LT(patient.stats.rhs_evaluations, 0.7 * hairer.stats.rhs_evaluations);
  EXPECT_LT(patient_error, 1e-3);
  EXPECT_LT((patient.final_state - reference.final_state).cwiseAbs().maxCoeff(), 1e-4);
}

// IntegratorOptions::radau5_jacobian_reuse (radau5.f's THET): kept for the next step while Newton
// contracted with theta up to 0.05 instead of 0.01, J is rebuilt a quarter less often on the
// sliding-mode loop, for at most 2 % more evaluations (each Jacobian costs about 8), and the
// solution is as close to the tight run.
TEST(Radau5, AHigherJacobianReuseThresholdRebuildsJLessOften) {
  const std::string law = "law = \"asmc_qa\"";
  const SimulationResult reference =
      sweep_nominal_run(law, "integrator = \"cvode\"\nrtol = 1e-10\natol = 1e-12\n");
  const std::string radau5 =
      "integrator = \"radau5\"\nrtol = 1e-6\natol = 1e-8\nradau5_patient_newton = true\n";
  const SimulationResult usual = sweep_nominal_run(law, radau5);
  const SimulationResult lazy = sweep_nominal_run(law, radau5 + "radau5_jacobian_reuse = 0.05\n");
  for (const SimulationResult* r : {&reference, &usual, &lazy})
    ASSERT_EQ(r->status, SimulationStatus::kFinished) << r->reason;
  std::printf(
      "[ radau5   ] sliding-mode sweep run, Jacobian reuse 0.01: %ld steps, %ld Jacobians, %ld "
      "evaluations; 0.05: %ld steps, %ld Jacobians, %ld evaluations\n",
      usual.stats.steps, usual.stats.jacobian_evaluations, usual.stats.rhs_evaluations,
      lazy.stats.steps, lazy.stats.jacobian_evaluations, lazy.stats.rhs_evaluations);
  EXPECT_LT(lazy.stats.jacobian_evaluations, 0.8 * usual.stats.jacobian_evaluations);
  EXPECT_LT(lazy.stats.rhs_evaluations, 1.02 * usual.stats.rhs_evaluations);
  EXPECT_LT(sweep_metric_error(lazy, reference), 1e-3);
  EXPECT_LT((lazy.final_state - reference.final_state).cwiseAbs().maxCoeff(), 1e-4);
}

// The boundary layer (4.46) of the same sweep, at its setting (patient, rtol 1e-7): inside the
// layer the loop's gain is K_d / epsilon = 1e7, and the fast poles move with the sway within a
// step. With J at the step's start, 43 of 365 attempts were rejected (Newton failures); with J at
// its middle node, 9 of 301. Its peak |tau|, read at the samples through that gain, is the metric
// the sweep's accuracy check finds least accurate (docs/sweeps.md: within 1.2e-2 over the sweep).
TEST(Radau5, JacobianAtTheMiddleNodeKeepsTheBoundaryLayerLoopsSteps) {
  const std::string law = "law = \"asmc_boundary\"\nepsilon = 0.01";
  const SimulationResult reference =
      sweep_nominal_run(law, "integrator = \"cvode\"\nrtol = 1e-10\natol = 1e-12\n");
  const SimulationResult r = sweep_nominal_run(
      law, "integrator = \"radau5\"\nrtol = 1e-7\natol = 1e-9\nradau5_patient_newton = true\n");
  for (const SimulationResult* run : {&reference, &r})
    ASSERT_EQ(run->status, SimulationStatus::kFinished) << run->reason;
  const double tau_error = sweep_metric_error(r, reference, {"peak_abs_tau"});
  const double error = sweep_metric_error(
      r, reference,
      {"rms_position_error_x", "rms_position_error_y", "max_position_error_x",
       "max_position_error_y", "max_abs_theta", "residual_sway", "peak_abs_f", "effort_f",
       "effort_tau"});
  std::printf(
      "[ radau5   ] boundary-layer sweep run, rtol 1e-7, patient: %ld steps, %ld rejected, %ld "
      "evaluations, %ld Jacobians; peak |tau| within %.1e, the other metrics %.1e (of CVODE at "
      "rtol 1e-10)\n",
      r.stats.steps, r.stats.rejected_steps, r.stats.rhs_evaluations,
      r.stats.jacobian_evaluations, tau_error, error);
  EXPECT_LT(r.stats.rejected_steps, attempts(r) / 20);
  EXPECT_LT(r.stats.rhs_evaluations, 5300);
  EXPECT_LT(tau_error, 1.5e-2);
  EXPECT_LT(error, 1e-3);
}

}  // namespace
}  // namespace cranelab

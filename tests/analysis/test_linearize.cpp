// Linearisation of (2.6) (include/cranelab/analysis/linearize.h): the closed-form potential Hessian,
// A and B against finite differences of CraneModel::forward_dynamics, and the boundary conditions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include <Eigen/Eigenvalues>

#include "cranelab/analysis/linearize.h"
#include "cranelab/analysis/modal_analysis.h"

namespace cranelab {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
constexpr unsigned kSeed = 4242;

CraneParams plant(int modes) {
  CraneParams p;
  p.modes = modes;
  p.cable_damping_ratio = 0.02;
  return p;
}

// A random state near the operating range: theta in +-1, l in (0.3 L, L), q_e about the static
// stretch, rates of order 1 (q_e rates 1e-3).
void random_state(std::mt19937& rng, const CraneModel& m, VectorXd& q, VectorXd& qd) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const CraneParams& p = m.params();
  const double l = p.nominal_length * (0.65 + 0.35 * u(rng));
  q = m.hanging_equilibrium((p.nominal_length - l) / p.winch_radius).q;
  q(0) = u(rng);
  q(2) = u(rng);
  qd = VectorXd(m.dof());
  for (int i = 0; i < m.dof(); ++i) qd(i) = (i < 3 ? 1.0 : 1e-3) * u(rng);
  for (int i = 3; i < m.dof(); ++i) q(i) *= 1.0 + 0.3 * u(rng);
}

// -dV/dq from the model: f_non(q, 0) - K q.
VectorXd potential_gradient(const CraneModel& m, const VectorXd& q) {
  CraneModel::Workspace ws = m.make_workspace();
  VectorXd f(m.dof());
  m.nonlinear_forces(q, VectorXd::Zero(m.dof()), f, ws);
  MatrixXd k(m.dof(), m.dof());
  m.stiffness_matrix(q, k);
  return -(f - k * q);
}

TEST(Linearize, PotentialHessianMatchesFiniteDifferencesOfTheModel) {
  std::mt19937 rng(kSeed);
  std::printf("seed %u\n", kSeed);
  for (int n : {0, 1, 3}) {
    const CraneModel m(plant(n));
    for (int k = 0; k < 20; ++k) {
      VectorXd q, qd;
      random_state(rng, m, q, qd);
      const MatrixXd h = potential_hessian(m, q);
      for (int j = 0; j < m.dof(); ++j) {
        // Step relative to the coordinate's scale (q_e ~ 1e-3 m); central differences: error
        // h^2 V'''' relative ~1e-8, rounding eps |grad| / h.
        const double step = j >= 3 ? 1e-7 : 1e-5;
        VectorXd qp = q, qm = q;
        qp(j) += step;
        qm(j) -= step;
        const VectorXd fd = (potential_gradient(m, qp) - potential_gradient(m, qm)) / (2 * step);
        for (int i = 0; i < m.dof(); ++i)
          EXPECT_NEAR(h(i, j), fd(i), 1e-6 * (std::abs(fd(i)) + h.col(j).cwiseAbs().maxCoeff() * 1e-3) + 1e-6)
              << "N " << n << " (" << i << "," << j << ")";
      }
      EXPECT_LT((h - h.transpose()).norm(), 1e-12 * h.norm());
    }
  }
}

TEST(Linearize, JacobiansMatchFiniteDifferencesOfForwardDynamics) {
  std::mt19937 rng(kSeed + 1);
  // Not N >= 4: there the ill-conditioned mass matrix puts the rounding of forward_dynamics above
  // what central differences can resolve (1e-4 of a column at N = 5, at rest as well as moving).
  for (int n : {0, 1, 2}) {
    const CraneModel m(plant(n));
    CraneModel::Workspace ws = m.make_workspace();
    const int nd = m.dof();
    auto rhs = [&](const VectorXd& x, const Eigen::Vector2d& u) {
      VectorXd qdd(nd);
      m.forward_dynamics(x.head(nd), x.tail(nd), u, qdd, ws);
      VectorXd out(2 * nd);
      out << x.tail(nd), qdd;
      return out;
    };
    for (int k = 0; k < 10; ++k) {
      VectorXd q, qd;
      random_state(rng, m, q, qd);
      const Eigen::Vector2d u(200.0, 500.0);
      const LinearModel lin = linearize(m, q, qd, u);
      VectorXd x(2 * nd);
      x << q, qd;
      for (int j = 0; j < 2 * nd; ++j) {
        // F is quadratic in qd, so central differences in the rate columns are exact for any step
        // (0.01 keeps rounding at eps |F| / 0.01); position columns: step 1e-4 of the scale
        // (q_e ~ 1e-3 m, so 1e-7 there): truncation h^2 F''' ~ 1e-8, rounding of forward_dynamics
        // (~1e-12 absolute, measured) / h ~ 1e-8. A step of 1e-6 already shows 3e-6 rounding.
        const double step = j >= nd ? 1e-2 : (j % nd >= 3 ? 1e-7 : 1e-4);
        VectorXd xp = x, xm = x;
        xp(j) += step;
        xm(j) -= step;
        const VectorXd fd = (rhs(xp, u) - rhs(xm, u)) / (2 * step);
        const double scale = std::max(1.0, fd.cwiseAbs().maxCoeff());
        // FD error ~ (step^2 F''' + eps F / step) / |F'| ~ 1e-7 of the column's scale.
        for (int i = 0; i < 2 * nd; ++i)
          EXPECT_NEAR(lin.a(i, j), fd(i), 2e-6 * scale) << "N " << n << " A(" << i << "," << j << ")";
      }
      for (int j = 0; j < 2; ++j) {
        Eigen::Vector2d up = u, um = u;
        up(j) += 1.0;
        um(j) -= 1.0;
        const VectorXd fd = (rhs(x, up) - rhs(x, um)) / 2.0;  // exact: F is affine in u
        EXPECT_LT((lin.b.col(j) - fd).cwiseAbs().maxCoeff(), 1e-9 * fd.cwiseAbs().maxCoeff());
      }
    }
  }
}

TEST(Linearize, SecondDerivativeOfTheMassMatrixMatchesDifferencesOfItsRate) {
  std::mt19937 rng(kSeed + 2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n : {0, 1, 2, 5}) {
    const CraneModel m(plant(n));
    CraneModel::Workspace ws = m.make_workspace();
    const int nd = m.dof();
    for (int k = 0; k < 10; ++k) {
      VectorXd q, qd;
      random_state(rng, m, q, qd);
      VectorXd v(nd), w(nd);
      for (int i = 0; i < nd; ++i) {
        v(i) = (i < 3 ? 1.0 : 1e-3) * u(rng);
        w(i) = (i < 3 ? 1.0 : 1e-3) * u(rng);
      }
      MatrixXd m2(nd, nd), m2t(nd, nd), mp(nd, nd), mm(nd, nd);
      m.mass_matrix_second_rate(q, v, w, m2);
      m.mass_matrix_second_rate(q, w, v, m2t);
      EXPECT_LT((m2 - m2t).norm(), 1e-12 * (m2.norm() + 1.0)) << "N " << n << ": not symmetric in (v, w)";
      EXPECT_LT((m2 - m2.transpose()).norm(), 1e-12 * (m2.norm() + 1.0));
      // d/ds mass_matrix_rate(q + s w, v) at s = 0; M is smooth, central differences: h^2 error.
      const double h = 1e-5;
      m.mass_matrix_rate(q + h * w, v, mp, ws);
      m.mass_matrix_rate(q - h * w, v, mm, ws);
      const MatrixXd fd = (mp - mm) / (2 * h);
      EXPECT_LT((m2 - fd).cwiseAbs().maxCoeff(), 1e-7 * (fd.cwiseAbs().maxCoeff() + 1e-3))
          << "N " << n << "\n" << m2 << "\nFD\n" << fd;
    }
  }
}

TEST(Linearize, VelocityForceDerivativeMatchesHigherOrderDifferencesOfTheModel) {
  // dQ/dq, the term that is zero at rest, against fourth-order differences of f_non itself: the
  // closed form must agree to the differences' own accuracy (~1e-10 relative).
  std::mt19937 rng(kSeed + 3);
  for (int n : {0, 2, 5}) {
    const CraneModel m(plant(n));
    CraneModel::Workspace ws = m.make_workspace();
    const int nd = m.dof();
    auto qforces = [&](const VectorXd& q, const VectorXd& qd) {
      VectorXd f(nd), f0(nd);
      m.nonlinear_forces(q, qd, f, ws);
      m.nonlinear_forces(q, VectorXd::Zero(nd), f0, ws);
      return VectorXd(f - f0);
    };
    for (int k = 0; k < 10; ++k) {
      VectorXd q, qd;
      random_state(rng, m, q, qd);
      const SecondOrderLinearization at_rest = linearize_second_order(m, q, VectorXd::Zero(nd), Eigen::Vector2d(0, 0));
      const SecondOrderLinearization moving = linearize_second_order(m, q, qd, Eigen::Vector2d(0, 0));
      // K_lin(moving) - K_lin(rest) = [dM/dq_i (qdd_moving - qdd_rest)]_i - dQ/dq.
      MatrixXd dm(nd, nd), expected(nd, nd);
      for (int i = 0; i < nd; ++i) {
        // Q is a polynomial of degree <= 2 in q_e (over powers of l): a step of 1e-4 m (a tenth of
        // the stretch) has no truncation error worth the name, while 1e-6 m would leave a rounding
        // error of eps |Q| / h ~ 1e-7.
        const double hq = i >= 3 ? 1e-4 : 1e-3;
        auto qs = [&](double t) {
          VectorXd qq = q;
          qq(i) += t;
          return qforces(qq, qd);
        };
        const VectorXd dq_fd = (-qs(2 * hq) + 8 * qs(hq) - 8 * qs(-hq) + qs(-2 * hq)) / (12 * hq);
        m.mass_matrix_rate(q, VectorXd::Unit(nd, i), dm, ws);
        expected.col(i) = dm * (moving.qddot - at_rest.qddot) - dq_fd;
      }
      const MatrixXd got = moving.stiffness - at_rest.stiffness;
      EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-8 * (expected.cwiseAbs().maxCoeff() + 1.0))
          << "N " << n << "\n" << got << "\nFD\n" << expected;
    }
  }
}

// Held = the same dynamics with the actuated accelerations as inputs: fed the accelerations the
// free model produces, it reproduces the free model's derivative. Clamped = held without the
// actuated states: the same nonzero eigenvalues.
TEST(Linearize, BoundaryConditionsAreConsistent) {
  std::mt19937 rng(kSeed + 2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const CraneModel m(plant(2));
  const HangingEquilibrium eq = m.hanging_equilibrium(10.0);
  const VectorXd qd0 = VectorXd::Zero(m.dof());
  const Eigen::Vector2d u0(0.0, eq.holding_torque);
  const LinearModel free = linearize(m, eq.q, qd0, u0);
  const LinearModel held = linearize(m, eq.q, qd0, u0, BoundaryCondition::kHeld, BoundaryCondition::kHeld);
  const LinearModel clamped =
      linearize(m, eq.q, qd0, u0, BoundaryCondition::kClamped, BoundaryCondition::kClamped);
  const int nd = m.dof();
  ASSERT_EQ(held.a.rows(), 2 * nd);
  ASSERT_EQ(clamped.a.rows(), 2 * (nd - 2));
  ASSERT_EQ(held.inputs.size(), 2u);
  EXPECT_EQ(held.inputs[0], "xddot_a");
  EXPECT_EQ(clamped.b.cols(), 0);
  VectorXd x(2 * nd);
  for (int i = 0; i < 2 * nd; ++i) x(i) = u(rng) * (i % nd >= 3 ? 1e-4 : 1.0);
  const Eigen::Vector2d du(u(rng) * 100, u(rng) * 10);
  const VectorXd xd_free = free.a * x + free.b * du;
  const Eigen::Vector2d acc(xd_free(nd + 0), xd_free(nd + 1));
  const VectorXd xd_held = held.a * x + held.b * acc;
  EXPECT_LT((xd_free - xd_held).cwiseAbs().maxCoeff(), 1e-9 * xd_free.cwiseAbs().maxCoeff());

  const ModalResult mh = modal_analysis(held), mc = modal_analysis(clamped);
  ASSERT_EQ(mh.modes.size(), mc.modes.size());
  EXPECT_EQ(mh.zero_eigenvalues, mc.zero_eigenvalues + 4);
  for (std::size_t k = 0; k < mh.modes.size(); ++k)
    EXPECT_NEAR(mh.modes[k].frequency_rad_s, mc.modes[k].frequency_rad_s, 1e-9 * mc.modes[k].frequency_rad_s);
}

TEST(Linearize, RejectsWrongSizes) {
  const CraneModel m(plant(2));
  EXPECT_THROW(linearize(m, VectorXd::Zero(3), VectorXd::Zero(3), Eigen::Vector2d::Zero()),
               std::invalid_argument);
  EXPECT_THROW(boundary_condition_from_string("pinned"), std::invalid_argument);
}

}  // namespace
}  // namespace cranelab

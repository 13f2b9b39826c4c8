// The crane model in limits with independent known answers (no Appendix A):
//   5. N = 0 mass matrix against thesis Section 4.2.3;
//   6. locked winch: a pendulum on a cart (massless cable) / a uniform rod with a tip mass on a cart;
//   7. free winch, rigid cable: Newton-Euler for trolley, winch drum and payload; cable tension from
//      the payload's and the rigid span's momentum balances;
//   8. static hanging equilibrium, and the static stretch of a hanging bar with a tip mass;
//   9. one axial mode with a heavy payload: a mass on a spring;
//  10. many modes: the exact fixed-mass bar frequencies.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "cranelab/crane_model.h"
#include "reference_crane.h"
#include "test_params.h"

namespace cranelab {
namespace {

constexpr double kPi = std::numbers::pi;

// ---- Tolerances ---------------------------------------------------------------------------------
// Closed forms with a handful of terms against the model's sums: a few eps of the entry's
// Cauchy-Schwarz scale sqrt(M_ii M_jj); 1e-13 leaves a 100x margin.
constexpr double kClosedFormRelTol = 1e-13;
// Accelerations from two different 2x2 / 3x3 solves (condition numbers <= ~1e4 for these masses)
// and from the affine solve for the holding torque: ~1e4 eps = 2e-12 of the acceleration scale
// (g + |f| / m + l thetadot^2); 1e-10 leaves a 50x margin.
constexpr double kRigidAccelRelTol = 1e-10;
// Newton-Euler residuals and tensions: forces from accelerations with the error above, times the
// masses: same relative tolerance against the force scale of the balance.
constexpr double kRigidForceRelTol = 1e-10;
// Static equilibrium: the residual force M qdd of forward_dynamics at rest, relative to the size of
// the largest generalized force (weight, K q_e, holding torque). The model's q_e solve and force
// assembly are backward stable to ~N^2 eps (cond(Lambda_33) enters only the solution, not the
// residual); 1e-11 is a 100x margin for N <= 8.
constexpr double kEquilibriumRelTol = 1e-11;
// Gradient of the reference potential at the model's equilibrium, relative to the gradient's own
// term scale (Lagrange test tolerance: ~100 eps of ~80-term sums, with margin).
constexpr double kStationaryRelTol = 1e-11;
// Tip stretch at N = 8 (kMaxModes) against the continuum: the Ritz error falls geometrically
// (~1e-1 at N = 1, 1e-2 at N = 2, 2e-5 at N = 4, 3e-11..3e-8 at N = 8 over the parameter sets);
// 1e-7 at N = 8 demands that geometric convergence and is well above round-off.
constexpr double kStretchConvergedRelTol = 1e-7;
// Work of the loads: exact and Ritz values are sums of a few terms; 1e-12 relative is round-off.
constexpr double kWorkRelTol = 1e-12;
// Converged frequencies: at N = 8 the first three must be within 1e-6 of the bar (N = 1 is ~1e-1
// off): any systematic error in M_ee or K_ee at the 1e-6 level fails.
constexpr double kFrequencyConvergedRelTol = 1e-6;
// Frequencies: the lowest generalized eigenvalues of (K_ee, M_ee) are computed as the largest
// eigenvalues nu = 1/omega^2 of the pencil (M_ee, K_ee) (Cholesky of K_ee, whose condition number,
// cond(Lambda_33), is far smaller than that of M_ee, cond(Lambda_22) plus the payload's rank-one
// part). The backward-error bound of that solve is |d nu_k| <= N eps ||K^-1|| ||M||, computed per
// case (eigen_error_bound); frequencies are compared to the exact ones within that bound.
//
// One-term Rayleigh quotient against the model's N = 1 frequency: a 1x1 pencil, a few eps.
constexpr double kEigenRelTol = 1e-13;
// The Jacobian of the q_e forces by central differences is exact for forces linear in q_e (they
// are, at theta = 0 with the rigid coordinates held), so h can be large; round-off eps |F| / h with
// |F| <= 1e4 N, h = 1e-3 m: ~2e-9 N/m against K_ee entries >= 1e4 N/m -> 1e-12 of sqrt(K_ii K_jj).
constexpr double kLinearisationRelTol = 1e-12;

// Base seed of every randomized test (each test offsets it); printed so a failure can be replayed
// with CRANELAB_TEST_SEED=<value>.
unsigned test_seed() {
  const unsigned seed = test_params::base_seed(20240611u);
  std::printf("  [seed] base seed %u\n", seed);
  return seed;
}

using test_params::section_34;

CraneParams heavy_cable(int modes) {  // rho A L = 503 kg against a 20 kg payload
  CraneParams p = section_34(modes);
  p.cable_density = 8e6;
  p.payload_mass = 20.0;
  return p;
}

CraneParams massless_cable() {  // N = 0 only
  CraneParams p = section_34(0);
  p.cable_density = 0.0;
  return p;
}

struct MaxRatio {
  std::string what;
  double worst = 0.0;
  void add(double err, double scale) {
    if (scale > 0.0) worst = std::max(worst, err / scale);
  }
  ~MaxRatio() { std::printf("  [max] %-56s %.3e\n", what.c_str(), worst); }
};

double mu_of(const CraneParams& p) {
  return p.cable_density * kPi * p.cable_radius * p.cable_radius;
}
double ea_of(const CraneParams& p) {
  return p.cable_youngs_modulus * kPi * p.cable_radius * p.cable_radius;
}

// ---- 5. N = 0 mass matrix (thesis Section 4.2.3) ------------------------------------------------

TEST(RigidLimit, MassMatrixMatchesSection423) {
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  MaxRatio worst{"rigid M vs thesis 4.2.3 (and M-bar)"};
  for (int n : {0, 2, 4}) {  // N > 0: the rigid block at q_e = 0
    for (const CraneParams& p : {section_34(n), heavy_cable(n)}) {
      SCOPED_TRACE("N = " + std::to_string(n) + " rho_c = " + std::to_string(p.cable_density));
      const CraneModel model(p);
      auto ws = model.make_workspace();
      const double m1 = p.trolley_mass, m2 = p.payload_mass, mw = p.winch_mass, r = p.winch_radius;
      const double mu = mu_of(p), L = p.nominal_length;
      Eigen::MatrixXd m(model.dof(), model.dof());
      for (int s = 0; s < 30; ++s) {
        auto st = reference::random_state(rng, p);
        st.q.tail(n).setZero();
        const double l = L - r * st.q(1), th = st.q(2);
        Eigen::Matrix3d e;
        e(0, 0) = m1 + m2 + mw + mu * L;
        e(0, 1) = r * std::sin(th) * (m2 + mu * l);
        e(0, 2) = -std::cos(th) * (m2 * l + 0.5 * mu * l * l);
        e(1, 1) = r * r * (0.5 * mw + m2 + mu * L);
        e(1, 2) = 0.0;
        e(2, 2) = l * l * (m2 + mu * l / 3.0);
        e = e.selfadjointView<Eigen::Upper>();
        model.mass_matrix(st.q, m, ws);
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) {
            const double sc = std::sqrt(e(i, i) * e(j, j));
            EXPECT_LE(std::abs(m(i, j) - e(i, j)), kClosedFormRelTol * sc)
                << "M(" << i << "," << j << ") model " << m(i, j) << " thesis " << e(i, j);
            worst.add(std::abs(m(i, j) - e(i, j)), sc);
          }
        // M-bar, the Schur complement on theta, in the second closed form of Section 4.2.3.
        if (n == 0) {
          const Eigen::Matrix3d mm = m.topLeftCorner<3, 3>();
          const Eigen::Matrix2d schur =
              mm.topLeftCorner<2, 2>() - mm.block<2, 1>(0, 2) * mm.block<1, 2>(2, 0) / mm(2, 2);
          const double c = std::cos(th);
          const double b11 = m1 + mw + m2 + mu * L -
                             c * c * std::pow(m2 + 0.5 * mu * l, 2) / (m2 + mu * l / 3.0);
          const double sc = mm(0, 0);
          EXPECT_LE(std::abs(schur(0, 0) - b11), kClosedFormRelTol * sc);
          EXPECT_LE(std::abs(schur(0, 1) - e(0, 1)), kClosedFormRelTol * sc);
          EXPECT_LE(std::abs(schur(1, 1) - e(1, 1)), kClosedFormRelTol * sc);
          worst.add(std::abs(schur(0, 0) - b11), sc);
        }
      }
    }
  }
}

// ---- 6. Locked winch: pendulum on a cart ---------------------------------------------------------
//
// Bob m2 at (x_a - l sin th, l cos th) (a2 down), cart M_c. Lagrange:
//   (M_c + m) xdd - m l cos th thdd + m l sin th thd^2 = f,
//   m l^2 thdd - m l cos th xdd + m g l sin th = 0.
// With a uniform cable of mass rho A per length hinged at the cart (a rod) plus the cable wound on
// the drum riding with the cart, the same holds with
//   M_tot = m1 + mw + rho A L + m2,  S = m2 l + rho A l^2 / 2,  I = m2 l^2 + rho A l^3 / 3:
//   M_tot xdd - S cos th thdd + S sin th thd^2 = f,   I thdd - S cos th xdd + g S sin th = 0.
// The torque holding phidd = 0 (phidot = 0) is r T(0), T(0) the tension at the drum end from the
// axial momentum balance of the span: T(0) = (m2 + rho A l)(g cos th + sin th xdd) + S thd^2.

TEST(LockedWinch, IsAPendulumOrRodOnACart) {
  const unsigned seed = test_seed() + 10;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uf(-3000.0, 3000.0);
  MaxRatio w_acc{"locked winch: xdd, thdd vs cart-pendulum / cart-rod"};
  MaxRatio w_tau{"locked winch: holding torque vs r T(0)"};
  MaxRatio w_ten{"locked winch: tension() vs momentum balances"};
  std::vector<CraneParams> sets{massless_cable(), section_34(0), heavy_cable(0)};
  for (CraneParams p : sets) {
    p.sway_damping = 0.0;
    SCOPED_TRACE("rho_c = " + std::to_string(p.cable_density));
    const CraneModel model(p);
    auto ws = model.make_workspace();
    const double m2 = p.payload_mass, r = p.winch_radius, g = p.gravity, mu = mu_of(p);
    const double m_tot = p.trolley_mass + p.winch_mass + mu * p.nominal_length + m2;
    Eigen::VectorXd qdd(3), qdd1(3);
    for (int s = 0; s < 40; ++s) {
      auto st = reference::random_state(rng, p);
      st.qdot(1) = 0.0;  // locked
      const double f = uf(rng);
      model.forward_dynamics(st.q, st.qdot, Eigen::Vector2d(f, 0.0), qdd, ws);
      model.forward_dynamics(st.q, st.qdot, Eigen::Vector2d(f, 1.0), qdd1, ws);
      const double tau = -qdd(1) / (qdd1(1) - qdd(1));  // phidd is affine in tau
      model.forward_dynamics(st.q, st.qdot, Eigen::Vector2d(f, tau), qdd, ws);

      const double l = model.hoist_length(st.q), th = st.q(2), thd = st.qdot(2);
      const double c = std::cos(th), sn = std::sin(th);
      const double S = m2 * l + 0.5 * mu * l * l, I = m2 * l * l + mu * l * l * l / 3.0;
      Eigen::Matrix2d a;
      a << m_tot, -S * c, -S * c, I;
      const Eigen::Vector2d rhs(f - S * sn * thd * thd, -g * S * sn);
      const Eigen::Vector2d acc = a.lu().solve(rhs);
      const double acc_scale = g + std::abs(f) / m_tot + l * thd * thd;
      EXPECT_LE(std::abs(qdd(1)) * r, kRigidAccelRelTol * acc_scale);
      EXPECT_LE(std::abs(qdd(0) - acc(0)), kRigidAccelRelTol * acc_scale)
          << "xdd model " << qdd(0) << " cart " << acc(0);
      EXPECT_LE(std::abs(qdd(2) - acc(1)) * l, kRigidAccelRelTol * acc_scale)
          << "thdd model " << qdd(2) << " cart " << acc(1);
      w_acc.add(std::abs(qdd(0) - acc(0)), acc_scale);
      w_acc.add(std::abs(qdd(2) - acc(1)) * l, acc_scale);

      const double t_pay = m2 * (g * c + sn * acc(0) + l * thd * thd);
      const double t_win = (m2 + mu * l) * (g * c + sn * acc(0)) + S * thd * thd;
      const double force_scale = (m2 + mu * l) * acc_scale;
      EXPECT_LE(std::abs(tau - r * t_win), kRigidForceRelTol * r * force_scale)
          << "holding torque " << tau << " r T(0) " << r * t_win;
      w_tau.add(std::abs(tau - r * t_win), r * force_scale);
      const CableTension ten = model.tension(st.q, st.qdot, qdd);
      EXPECT_LE(std::abs(ten.payload - t_pay), kRigidForceRelTol * force_scale)
          << "payload tension model " << ten.payload << " expected " << t_pay;
      EXPECT_LE(std::abs(ten.winch - t_win), kRigidForceRelTol * force_scale)
          << "winch tension model " << ten.winch << " expected " << t_win;
      w_ten.add(std::abs(ten.payload - t_pay), force_scale);
      w_ten.add(std::abs(ten.winch - t_win), force_scale);
    }
  }
}

// ---- 7. Free winch, rigid cable -------------------------------------------------------------------
//
// Massless cable: uniform tension T; e = (-sin th, cos th) points from trolley to payload,
// n = de/dth = (-cos th, -sin th), payload p = (x_a, 0) + l e,
//   a = (xdd, 0) + ldd e + (2 ld thd + l thdd) n - l thd^2 e.
// Payload along e:   T = m2 (g cos th - a.e) = m2 (g cos th + sin th xdd - ldd + l thd^2);
// payload along n:   m2 a.n = -m2 g sin th;
// trolley + drum:    (m1 + mw) xdd = f - T sin th;
// drum:              (mw r^2 / 2) phidd = tau - r T      (ldd = -r phidd).
// With cable mass (N = 0), the tension at the payload is the same expression and the one at the drum
// end follows from the axial momentum balance of the span's material elements (P = x - r phi, so
// Pdd = -r phidd): T(0) = T(l) + rho A [l (g cos th + sin th xdd + r phidd) + l^2 thd^2 / 2].
// For N > 0 the payload tension is m2 (g cos th + sin th xdd - Pdd + P thd^2), P = l + Psi_l q_e.

TEST(FreeWinch, RigidCableSatisfiesNewtonEulerAndTensionBalances) {
  const unsigned seed = test_seed() + 20;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uf(-3000.0, 3000.0), ut(-1000.0, 1000.0);
  MaxRatio w_ne{"free winch massless: Newton-Euler residuals"};
  MaxRatio w_t{"free winch: tension() vs momentum balances"};
  {
    CraneParams p = massless_cable();
    p.sway_damping = 0.0;
    const CraneModel model(p);
    auto ws = model.make_workspace();
    const double m1 = p.trolley_mass, m2 = p.payload_mass, mw = p.winch_mass, r = p.winch_radius;
    const double g = p.gravity;
    Eigen::VectorXd qdd(3);
    for (int s = 0; s < 40; ++s) {
      const auto st = reference::random_state(rng, p);
      const Eigen::Vector2d u(uf(rng), ut(rng));
      model.forward_dynamics(st.q, st.qdot, u, qdd, ws);
      const double l = model.hoist_length(st.q), ld = -r * st.qdot(1), ldd = -r * qdd(1);
      const double th = st.q(2), thd = st.qdot(2), c = std::cos(th), sn = std::sin(th);
      const Eigen::Vector2d e(-sn, c), nn(-c, -sn);
      const Eigen::Vector2d a = Eigen::Vector2d(qdd(0), 0.0) + ldd * e +
                                (2.0 * ld * thd + l * qdd(2)) * nn - l * thd * thd * e;
      const double tension = m2 * (g * c - a.dot(e));
      const double fs = m2 * (g + a.norm()) + std::abs(u(0)) + std::abs(u(1)) / r;  // force scale
      const double res_n = m2 * a.dot(nn) + m2 * g * sn;
      const double res_trolley = (m1 + mw) * qdd(0) - u(0) + tension * sn;
      const double res_drum = 0.5 * mw * r * r * qdd(1) - u(1) + r * tension;
      EXPECT_LE(std::abs(res_n), kRigidForceRelTol * fs) << "payload transverse";
      EXPECT_LE(std::abs(res_trolley), kRigidForceRelTol * fs) << "trolley";
      EXPECT_LE(std::abs(res_drum), kRigidForceRelTol * r * fs) << "drum";
      w_ne.add(std::abs(res_n), fs);
      w_ne.add(std::abs(res_trolley), fs);
      w_ne.add(std::abs(res_drum), r * fs);
      const double t_formula = m2 * (g * c + sn * qdd(0) - ldd + l * thd * thd);
      const CableTension ten = model.tension(st.q, st.qdot, qdd);
      EXPECT_LE(std::abs(ten.payload - t_formula), kRigidForceRelTol * fs)
          << "payload tension model " << ten.payload << " expected " << t_formula;
      EXPECT_LE(std::abs(ten.winch - t_formula), kRigidForceRelTol * fs)
          << "massless cable: uniform tension; model winch " << ten.winch;
      w_t.add(std::abs(ten.payload - t_formula), fs);
      w_t.add(std::abs(ten.winch - t_formula), fs);
    }
  }
  for (int n = 0; n <= 4; ++n) {
    for (CraneParams p : {section_34(n), heavy_cable(n)}) {
      SCOPED_TRACE("N = " + std::to_string(n) + " rho_c = " + std::to_string(p.cable_density));
      const CraneModel model(p);
      auto ws = model.make_workspace();
      const double m2 = p.payload_mass, r = p.winch_radius, g = p.gravity, mu = mu_of(p);
      Eigen::VectorXd qdd(model.dof());
      for (int s = 0; s < 30; ++s) {
        const auto st = reference::random_state(rng, p);
        const Eigen::Vector2d u(uf(rng), ut(rng));
        model.forward_dynamics(st.q, st.qdot, u, qdd, ws);
        const double l = model.hoist_length(st.q), th = st.q(2), thd = st.qdot(2);
        const double c = std::cos(th), sn = std::sin(th);
        double tip = 0.0, tip_dd = 0.0;  // Psi_l q_e, Psi_l q_e''
        for (int k = 1; k <= n; ++k) {
          const double psi_l = (k % 2 == 0) ? 0.0 : ((k % 4 == 1) ? 1.0 : -1.0);
          tip += psi_l * st.q(2 + k);
          tip_dd += psi_l * qdd(2 + k);
        }
        const double P = l + tip, Pdd = -r * qdd(1) + tip_dd;
        const double t_pay = m2 * (g * c + sn * qdd(0) - Pdd + P * thd * thd);
        const double acc_scale =
            g + std::abs(qdd(0)) + std::abs(Pdd) + P * thd * thd + l * std::abs(qdd(2));
        const double fs = (m2 + mu * l) * acc_scale;
        const CableTension ten = model.tension(st.q, st.qdot, qdd);
        EXPECT_LE(std::abs(ten.payload - t_pay), kRigidForceRelTol * fs)
            << "payload tension model " << ten.payload << " expected " << t_pay;
        w_t.add(std::abs(ten.payload - t_pay), fs);
        if (n == 0) {
          const double t_win =
              t_pay + mu * (l * (g * c + sn * qdd(0) + r * qdd(1)) + 0.5 * l * l * thd * thd);
          EXPECT_LE(std::abs(ten.winch - t_win), kRigidForceRelTol * fs)
              << "drum-end tension model " << ten.winch << " expected " << t_win;
          w_t.add(std::abs(ten.winch - t_win), fs);
        }
      }
    }
  }
}

// ---- 8. Static hanging equilibrium --------------------------------------------------------------
//
// A bar fixed at x_hat = 0, hanging under its own weight with a tip mass: N(s) = g (m2 + rho A (l -
// s)), u(l) = int_0^l N / (E A) ds = g l (m2 + rho A l / 2) / (E A).

TEST(HangingEquilibrium, IsAtRestAndStationaryForTheReferencePotential) {
  MaxRatio w_rest{"equilibrium: M qdd at rest / force scale"};
  MaxRatio w_grad{"equilibrium: reference dV/dq (q_e, theta) / scale"};
  MaxRatio w_tau{"equilibrium: holding torque vs reference dV/dphi"};
  for (int n : {0, 1, 2, 4, 8}) {
    for (const CraneParams& p : {section_34(n), heavy_cable(n)}) {
      SCOPED_TRACE("N = " + std::to_string(n) + " rho_c = " + std::to_string(p.cable_density));
      const CraneModel model(p);
      const reference::ReferenceCrane ref(p);
      auto ws = model.make_workspace();
      const int dof = model.dof();
      Eigen::MatrixXd m(dof, dof);
      Eigen::VectorXd qdd(dof);
      for (double phi : {0.0, 10.0, 38.0}) {
        SCOPED_TRACE("phi = " + std::to_string(phi));
        const HangingEquilibrium eq = model.hanging_equilibrium(phi);
        ASSERT_EQ(eq.q.size(), dof);
        EXPECT_EQ(eq.q(0), 0.0);
        EXPECT_EQ(eq.q(1), phi);
        EXPECT_EQ(eq.q(2), 0.0);
        EXPECT_NEAR(eq.payload_tension, p.payload_mass * p.gravity,
                    kClosedFormRelTol * p.payload_mass * p.gravity);

        const Eigen::VectorXd zero = Eigen::VectorXd::Zero(dof);
        model.forward_dynamics(eq.q, zero, Eigen::Vector2d(0.0, eq.holding_torque), qdd, ws);
        model.mass_matrix(eq.q, m, ws);
        const Eigen::VectorXd force = m * qdd;  // the unbalanced generalized force
        const auto ve = ref.elastic_energy(eq.q);
        const auto vg = ref.gravity_energy(eq.q);
        const Eigen::VectorXd scale = ve.grad_abs + vg.grad_abs;
        for (int i = 0; i < dof; ++i) {
          const double sc = std::max(scale(i), i == 1 ? std::abs(eq.holding_torque) : 0.0);
          EXPECT_LE(std::abs(force(i)), kEquilibriumRelTol * sc)
              << "row " << i << ": M qdd = " << force(i) << " (qdd = " << qdd(i) << ")";
          w_rest.add(std::abs(force(i)), sc);
        }
        // Independent: stationarity of the reference potential in theta and q_e, and the holding
        // torque balancing dV/dphi.
        const Eigen::VectorXd grad = ve.grad + vg.grad;
        for (int i = 2; i < dof; ++i) {
          EXPECT_LE(std::abs(grad(i)), kStationaryRelTol * scale(i)) << "dV/dq_" << i;
          w_grad.add(std::abs(grad(i)), scale(i));
        }
        EXPECT_LE(std::abs(eq.holding_torque - grad(1)), kStationaryRelTol * scale(1))
            << "holding torque " << eq.holding_torque << " dV/dphi " << grad(1);
        w_tau.add(std::abs(eq.holding_torque - grad(1)), scale(1));
      }
    }
  }
}

TEST(HangingEquilibrium, TipStretchConvergesToTheHangingBar) {
  for (const CraneParams& base : {section_34(1), heavy_cable(1)}) {
    const double mu = mu_of(base), ea = ea_of(base), g = base.gravity, m2 = base.payload_mass;
    const bool heavy_payload = mu * base.nominal_length < 1e-2 * m2;
    for (double phi : {10.0, 30.0}) {
      const double l = base.nominal_length - base.winch_radius * phi;
      const double exact = g * l * (m2 + 0.5 * mu * l) / ea;
      SCOPED_TRACE("rho_c = " + std::to_string(base.cable_density) + " l = " + std::to_string(l));
      const double w_exact =
          g * (m2 * exact + mu * g / ea * (0.5 * m2 * l * l + mu * l * l * l / 3.0));
      double previous = std::numeric_limits<double>::infinity();
      double w_previous = 0.0;
      for (int n : {1, 2, 4, 8}) {
        CraneParams p = base;
        p.modes = n;
        const CraneModel model(p);
        const HangingEquilibrium eq = model.hanging_equilibrium(phi);
        double tip = 0.0;
        for (int k = 1; k <= n; ++k) tip += model.basis().psi_tip()(k - 1) * eq.q(2 + k);
        const double err = std::abs(tip - exact) / exact;
        std::printf("  [stretch] rho_c %-8g l %.1f N %2d  relative error %.3e\n", p.cable_density, l,
                    n, err);
        // The tip stretch is W / (m2 g) up to the cable's share of the load, so with a heavy
        // payload its error decreases with N like that of W; with a heavy cable it need not (the
        // cable's weight is a distributed load), and only W is monotone.
        if (heavy_payload && previous > kStretchConvergedRelTol) {
          EXPECT_LT(err, previous) << "N = " << n << " error did not decrease";
        }
        previous = err;
        if (n == 8) {
          EXPECT_LE(err, kStretchConvergedRelTol);
        }
        // Ritz minimises the potential energy Pi = 1/2 a(u,u) - W(u), and at the minimum
        // Pi = -W / 2, W = g (m2 u(l) + rho A int u): over nested spaces (N = 1, 2, 4, ... share
        // their first sines) W_N increases monotonically to the exact W = g (m2 u(l) + rho A g/(EA)
        // (m2 l^2/2 + rho A l^3/3)) from below.
        const double w_ritz = g * (m2 * tip + mu * l * model.basis().lambda2().dot(eq.q.tail(n)));
        EXPECT_LE(w_ritz, w_exact * (1.0 + kWorkRelTol)) << "N = " << n;
        EXPECT_GE(w_ritz, w_previous * (1.0 - kWorkRelTol)) << "N = " << n;
        w_previous = w_ritz;
      }
    }
  }
}

// ---- 9, 10. Axial vibration, trolley and winch held, theta = 0 ------------------------------------

// Linearised q_e equation about the hanging equilibrium, from the model's full force assembly:
// K_lin = d/dq_e [K q - f_non](q_e) by central differences (exact: linear in q_e here), and M_ee.
struct AxialPencil {
  Eigen::MatrixXd m_ee, k_ee, k_lin;
  double l;
};

AxialPencil axial_pencil(const CraneModel& model, double phi) {
  auto ws = model.make_workspace();
  const int dof = model.dof(), n = model.modes();
  const HangingEquilibrium eq = model.hanging_equilibrium(phi);
  Eigen::MatrixXd m(dof, dof), k(dof, dof);
  model.mass_matrix(eq.q, m, ws);
  model.stiffness_matrix(eq.q, k);
  AxialPencil out;
  out.l = model.hoist_length(eq.q);
  out.m_ee = m.bottomRightCorner(n, n);
  out.k_ee = k.bottomRightCorner(n, n);
  out.k_lin.resize(n, n);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(dof);
  Eigen::VectorXd fp(dof), fm(dof);
  constexpr double kH = 1e-3;  // [m]; forces are linear in q_e, so only round-off matters
  for (int j = 0; j < n; ++j) {
    Eigen::VectorXd qp = eq.q, qm = eq.q;
    qp(3 + j) += kH;
    qm(3 + j) -= kH;
    model.nonlinear_forces(qp, zero, fp, ws);
    model.nonlinear_forces(qm, zero, fm, ws);
    model.stiffness_matrix(qp, k);
    const Eigen::VectorXd rp = k * qp - fp;
    model.stiffness_matrix(qm, k);
    const Eigen::VectorXd rm = k * qm - fm;
    out.k_lin.col(j) = (rp - rm).tail(n) / (2.0 * kH);
  }
  return out;
}

void expect_linearisation_is_k(const AxialPencil& ap) {
  const int n = static_cast<int>(ap.k_ee.rows());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double sc = std::sqrt(ap.k_ee(i, i) * ap.k_ee(j, j));
      EXPECT_LE(std::abs(ap.k_lin(i, j) - ap.k_ee(i, j)), kLinearisationRelTol * sc)
          << "d(Kq - f_non)/dq_e (" << i << "," << j << ") = " << ap.k_lin(i, j) << " vs K_ee "
          << ap.k_ee(i, j);
    }
}

// Relative error bound on omega_k from the backward error of the (M, K) solve:
// |d nu| <= N eps ||K^-1|| ||M||, and d omega / omega = d nu / (2 nu).
double eigen_error_bound(const Eigen::MatrixXd& m, const Eigen::MatrixXd& k, double omega) {
  const int n = static_cast<int>(m.rows());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> em(m, Eigen::EigenvaluesOnly);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ek(0.5 * (k + k.transpose()),
                                                           Eigen::EigenvaluesOnly);
  const double nu = 1.0 / (omega * omega);
  const double d_nu = n * std::numeric_limits<double>::epsilon() *
                      em.eigenvalues().maxCoeff() / ek.eigenvalues().minCoeff();
  return 0.5 * d_nu / nu;
}

// Angular frequencies, ascending, from nu = 1/omega^2 of the pencil (M, K).
Eigen::VectorXd frequencies(const Eigen::MatrixXd& m, const Eigen::MatrixXd& k) {
  const Eigen::MatrixXd ks = 0.5 * (k + k.transpose());
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(m, ks, Eigen::EigenvaluesOnly);
  const Eigen::VectorXd nu = es.eigenvalues();  // ascending
  Eigen::VectorXd w(nu.size());
  for (int i = 0; i < nu.size(); ++i) w(i) = 1.0 / std::sqrt(nu(nu.size() - 1 - i));
  return w;
}

TEST(AxialVibration, OneModeWithHeavyPayloadIsAMassOnASpring) {
  // rho_c = 1e-3 of the default: cable / payload mass ratio mu = rho A l / m2 ~ 1e-7.
  CraneParams base = section_34(1);
  base.cable_density = 1.0;
  const double phi = 10.0;
  const double m2 = base.payload_mass, ea = ea_of(base), g = base.gravity;
  MaxRatio w{"mass on a spring"};
  for (int n : {1, 2, 4, 8}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    CraneParams p = base;
    p.modes = n;
    const CraneModel model(p);
    const AxialPencil ap = axial_pencil(model, phi);
    const double l = ap.l, mu = mu_of(p) * l / m2;
    const double w_spring = std::sqrt(ea / (l * m2));
    expect_linearisation_is_k(ap);
    const Eigen::VectorXd wk = frequencies(ap.m_ee, ap.k_lin);

    // omega^2 = g / delta_static: the mass-on-a-spring law, linking the model's dynamics (M, K)
    // to its statics; the cable mass perturbs both sides by at most its fraction mu.
    const HangingEquilibrium eq = model.hanging_equilibrium(phi);
    double delta = 0.0;
    for (int k = 1; k <= n; ++k) delta += model.basis().psi_tip()(k - 1) * eq.q(2 + k);
    const double law = wk(0) * wk(0) * delta / g;
    EXPECT_LE(std::abs(law - 1.0), mu) << "omega^2 delta / g = " << law;
    w.add(std::abs(law - 1.0), 1.0);

    if (n == 1) {
      // One sine: the Rayleigh quotient of sin(pi xi / 2) with the tip mass, K = (pi^2/8) E A / l,
      // M = m2 + rho A l / 2. It is pi / (2 sqrt 2) = 1.11 times the spring frequency: one sine
      // is not the spring's linear static shape, so N = 1 does NOT match sqrt(EA/(l m2)) to O(mu).
      const double w1 = std::sqrt((kPi * kPi / 8.0) * ea / l / (m2 + 0.5 * mu_of(p) * l));
      EXPECT_LE(std::abs(wk(0) - w1), kEigenRelTol * w1) << wk(0) << " vs " << w1;
      EXPECT_NEAR(wk(0) / w_spring, kPi / (2.0 * std::sqrt(2.0)), mu);
      std::printf("  [spring] N = 1: omega / sqrt(EA/(l m2)) = %.10f (pi/(2 sqrt 2) = %.10f)\n",
                  wk(0) / w_spring, kPi / (2.0 * std::sqrt(2.0)));
    }
    if (n == 8) {
      // Converged basis: the spring frequency to the order of the mass ratio.
      EXPECT_LE(std::abs(wk(0) / w_spring - 1.0), mu) << wk(0) / w_spring - 1.0;
      std::printf("  [spring] N = 8: omega / sqrt(EA/(l m2)) - 1 = %.3e (mu = %.3e)\n",
                  wk(0) / w_spring - 1.0, mu);
    }
  }
}

// Bar fixed at x_hat = 0 with a tip mass m2 at x_hat = l: rho A u_tt = E A u_ss, u(0) = 0,
// m2 u_tt(l) = -E A u_s(l). Modes sin(kappa s): m2 omega^2 sin(kappa l) = E A kappa cos(kappa l),
// omega = kappa c, c = sqrt(E / rho_c)  =>  beta tan(beta) = rho A l / m2, beta = kappa l,
// omega = beta / l sqrt(E / rho_c). The n-th root lies in ((n-1) pi, (n-1) pi + pi/2).
double bar_root(double mass_ratio, int n) {
  auto g = [&](double b) { return b * std::sin(b) - mass_ratio * std::cos(b); };
  double a = (n - 1) * kPi, b = (n - 1) * kPi + 0.5 * kPi;
  double ga = g(a);
  EXPECT_LT(ga * g(b), 0.0) << "root " << n << " not bracketed";
  double x = 0.5 * (a + b);
  for (int it = 0; it < 200; ++it) {  // safeguarded Newton
    const double gx = g(x);
    if ((gx < 0.0) == (ga < 0.0)) {
      a = x;
      ga = gx;
    } else {
      b = x;
    }
    const double dg = std::sin(x) + x * std::cos(x) + mass_ratio * std::sin(x);
    double xn = x - gx / dg;
    if (!(xn > a && xn < b)) xn = 0.5 * (a + b);
    if (std::abs(xn - x) < 1e-16 * std::max(1.0, x)) {
      x = xn;
      break;
    }
    x = xn;
  }
  return x;
}

// Both bases: the sines up to their N = 8 limit, the orthonormal basis (the same subspaces, so the
// same Ritz values) up to N = 16, where its frequencies must agree with the sines' for N <= 8.
TEST(AxialVibration, ManyModesConvergeToTheFixedMassBarFromAbove) {
  for (RitzBasisKind kind : {RitzBasisKind::kSine, RitzBasisKind::kOrthonormal})
  for (double mass_ratio : {0.1, 0.5, 1.0}) {
    const double l = 4.0, m2 = 50.0;
    CraneParams base = section_34(1);
    base.payload_mass = m2;
    base.cable_density = mass_ratio * m2 / (l * kPi * base.cable_radius * base.cable_radius);
    const double phi = (base.nominal_length - l) / base.winch_radius;
    const double c = std::sqrt(base.cable_youngs_modulus / base.cable_density);
    std::vector<double> exact;
    for (int k = 1; k <= 3; ++k) exact.push_back(bar_root(mass_ratio, k) / l * c);
    const bool sine = kind == RitzBasisKind::kSine;
    SCOPED_TRACE("rho A l / m2 = " + std::to_string(mass_ratio) + ", basis " +
                 std::string(to_string(kind)));
    std::vector<double> previous(3, std::numeric_limits<double>::infinity());
    const std::vector<int> mode_counts =
        sine ? std::vector<int>{1, 2, 3, 4, 6, 8} : std::vector<int>{1, 2, 3, 4, 6, 8, 12, 16};
    for (int n : mode_counts) {
      CraneParams p = base;
      p.modes = n;
      p.basis = kind;
      const CraneModel model(p);
      const AxialPencil ap = axial_pencil(model, phi);
      ASSERT_NEAR(ap.l, l, 1e-12);
      expect_linearisation_is_k(ap);
      const Eigen::VectorXd w = frequencies(ap.m_ee, ap.k_ee);
      if (!sine && n <= kMaxSineModes) {
        CraneParams ps = p;
        ps.basis = RitzBasisKind::kSine;
        const CraneModel sines(ps);
        const AxialPencil as = axial_pencil(sines, phi);
        const Eigen::VectorXd ws = frequencies(as.m_ee, as.k_ee);
        for (int k = 0; k < std::min(n, 3); ++k) {
          EXPECT_NEAR(w(k), ws(k), 2.0 * eigen_error_bound(as.m_ee, as.k_ee, ws(k)) * ws(k))
              << "mode " << k + 1 << " N = " << n << ": the bases span the same subspace";
        }
      }
      std::printf("  [bar] %-11s mu %.1f N %2d:", std::string(to_string(kind)).c_str(), mass_ratio,
                  n);
      for (int k = 0; k < std::min(n, 3); ++k) {
        const double err = (w(k) - exact[k]) / exact[k];
        const double bound = eigen_error_bound(ap.m_ee, ap.k_ee, w(k));
        std::printf("  w%d %+.3e (bound %.1e)", k + 1, err, bound);
        // Rayleigh-Ritz: every Ritz frequency is an upper bound of the exact one.
        EXPECT_GE(err, -bound) << "Ritz value below the exact frequency, mode " << k + 1
                               << ", N = " << n;
        if (previous[k] > bound) {
          EXPECT_LT(std::abs(err), previous[k]) << "mode " << k + 1 << " N = " << n;
        }
        previous[k] = std::abs(err);
      }
      std::printf("\n");
      if (n >= 8) {
        for (int k = 0; k < 3; ++k)
          EXPECT_LE(previous[k], kFrequencyConvergedRelTol) << "mode " << k + 1;
      }
    }
  }
}

// ---- The solve where M is singular -------------------------------------------------------------
// With the cable reeled in to nothing (l = 0) the payload's sway inertia M33 = m2 l^2 + mu l^3 / 3
// vanishes: M is singular, and forward_dynamics must say so with NaN in every entry (which the
// simulator turns into a status), not return an infinite or arbitrary acceleration. N = 0 (its
// own elimination solve, with and without cable mass) and N = 1, 2 (the fixed-size Cholesky).
TEST(ForwardDynamics, IsNaNWhereTheMassMatrixIsSingular) {
  for (const CraneParams& p : {section_34(0), massless_cable(), section_34(1), section_34(2)}) {
    SCOPED_TRACE("N = " + std::to_string(p.modes) + ", rho_c = " + std::to_string(p.cable_density));
    const CraneModel model(p);
    auto ws = model.make_workspace();
    const int d = model.dof();
    Eigen::VectorXd q = Eigen::VectorXd::Zero(d), qd = Eigen::VectorXd::Zero(d), qdd(d);
    q(coord::kPhi) = p.nominal_length / p.winch_radius;  // l = L - r phi = 0
    q(coord::kTheta) = 0.1;
    qd(coord::kXa) = 0.2;
    ASSERT_EQ(model.hoist_length(q), 0.0);
    model.forward_dynamics(q, qd, Eigen::Vector2d(10.0, 5.0), qdd, ws);
    for (int i = 0; i < d; ++i) EXPECT_TRUE(std::isnan(qdd(i))) << "qddot(" << i << ") = " << qdd(i);
    // Just off it, M is positive definite again and the accelerations are finite.
    q(coord::kPhi) = (p.nominal_length - 1e-3) / p.winch_radius;
    model.forward_dynamics(q, qd, Eigen::Vector2d(10.0, 5.0), qdd, ws);
    EXPECT_TRUE(qdd.allFinite()) << qdd.transpose();
  }
}

}  // namespace
}  // namespace cranelab

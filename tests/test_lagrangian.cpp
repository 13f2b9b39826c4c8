// The model's M, Mdot, f_non, energies and forward dynamics against an independent reference built
// from the Lagrangian of thesis Section 2.4 (tests/reference_crane.h): velocities of material
// elements by automatic differentiation of their positions, energies by Gauss-Legendre quadrature
// of the continuum integrals, dT/dq, Mdot, dV/dq by a second AD layer. Nothing here uses Appendix A
// or the model's closed forms.
//
// Every comparison is entry by entry, relative to the size of the largest term that makes up that
// entry (the reference's "abs" scales), so a small physical term in a row is not hidden behind a
// large one in another row. Random states are drawn from a seeded std::mt19937 whose seed is printed
// (override with CRANELAB_TEST_SEED).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>
#include <unsupported/Eigen/AutoDiff>

#include "cranelab/crane_model.h"
#include "reference_crane.h"
#include "test_params.h"

namespace cranelab {
namespace {

using reference::ReferenceCrane;

// ---- Tolerances ---------------------------------------------------------------------------------
// Both sides are sums of at most ~100 floating-point terms (80 Gauss points plus lumped parts; the
// model's closed forms have fewer), each rounded to a few eps: the accumulated error is at most
// ~100 eps = 2e-14 of the largest term. 1e-12 leaves a 50x margin and is still 4 orders below the
// smallest physical term the states resolve (q_e^2 / l^2 >= (1e-3 / 5)^2 = 4e-8).
constexpr double kQuadratureRelTol = 1e-12;
// Lagrange rows combine ~6 such quantities and a Cholesky solve (backward error ~ n eps times
// sqrt(M_ii M_jj) |qdd_j|): 1e-11 relative to the largest term of the row keeps the same margins.
constexpr double kLagrangeRelTol = 1e-11;
// Symmetry: the model may build M from different expressions for M_ij and M_ji; they must agree to
// round-off of the entry's largest term.
constexpr double kSymmetryRelTol = 1e-14;
// Reference self-check: 4th-order Richardson central differences with h = 1e-3 (scaled): truncation
// ~ h^4 * |f^(5)| ~ 1e-12, round-off ~ eps |f| / h ~ 2e-13 relative; 1e-8 is a safe upper bound
// that still catches any wrong AD plumbing (which errs at O(1)).
constexpr double kFiniteDifferenceRelTol = 1e-8;
// ... plus the round-off of the differenced values: the Richardson combination amplifies an error
// delta of f by 3 delta / h, and delta <= ~80 eps |f| (a sum of ~80 terms): 240 eps ~ 5e-14 -> 1e-13.
constexpr double kFiniteDifferenceNoise = 1e-13;
// Basis constants: integrals over [0, 1] of products of sin/cos with |integrand| <= (N pi / 2)^2;
// 80-point Gauss sums: round-off <= 80 eps of the integrand's magnitude. 1e-13 of that scale.
constexpr double kBasisRelTol = 1e-13;
constexpr double kLambda1EqualsLambda2Tol = 1e-14;  // the brief's bound; entries are O(1)

constexpr int kStatesPerCase = 25;
constexpr int kMaxModesTested = 6;  // N = 0..4 run on fixed-size kernels, N >= 5 on dynamic ones

// Base seed of every randomized test (each test offsets it); printed so a failure can be replayed
// with CRANELAB_TEST_SEED=<value>.
unsigned test_seed() {
  const unsigned seed = test_params::base_seed(20240611u);
  std::printf("  [seed] base seed %u\n", seed);
  return seed;
}

using test_params::section_34;  // Section 3.4 example

// Heavy cable: rho A L = 8e6 * pi * 4e-6 * 5 = 503 kg against a 20 kg payload, so every cable term
// is of the size of the payload terms.
CraneParams heavy_cable(int modes) {
  CraneParams p = section_34(modes);
  p.cable_density = 8e6;
  p.payload_mass = 20.0;
  p.winch_inertia = 0.7;  // a geared motor on the drum: exercised against the reference's T
  return p;
}

// Non-zero sway and cable damping (D_ee symmetric positive definite), to check D.
CraneParams with_damping(CraneParams p, std::mt19937& rng) {
  p.sway_damping = 3.0;
  if (p.modes > 0) {
    std::normal_distribution<double> nd;
    Eigen::MatrixXd a(p.modes, p.modes);
    for (int i = 0; i < a.size(); ++i) a.data()[i] = nd(rng);
    p.cable_damping = 5.0 * (a * a.transpose() + 0.1 * Eigen::MatrixXd::Identity(p.modes, p.modes));
  }
  return p;
}

struct Case {
  std::string name;
  CraneParams params;
};

std::vector<Case> cases(std::mt19937& rng) {
  std::vector<Case> out;
  for (int n = 0; n <= kMaxModesTested; ++n) {
    out.push_back({"section_3.4 N=" + std::to_string(n), section_34(n)});
    out.push_back({"heavy_cable N=" + std::to_string(n), heavy_cable(n)});
    out.push_back({"heavy_cable+damping N=" + std::to_string(n), with_damping(heavy_cable(n), rng)});
  }
  return out;
}

// Largest observed |error| / scale, reported at the end of each test.
struct MaxRatio {
  std::string what;
  double worst = 0.0;
  void add(double err, double scale) {
    if (scale > 0.0) worst = std::max(worst, err / scale);
  }
  ~MaxRatio() { std::printf("  [max] %-52s %.3e\n", what.c_str(), worst); }
};

Eigen::MatrixXd damping_reference(const CraneParams& p) {
  const int n = 3 + p.modes;
  Eigen::MatrixXd d = Eigen::MatrixXd::Zero(n, n);
  d(2, 2) = p.sway_damping;
  if (p.cable_damping.size() != 0) d.bottomRightCorner(p.modes, p.modes) = p.cable_damping;
  return d;
}

// ---- Reference self-checks ---------------------------------------------------------------------

TEST(ReferenceSelfCheck, GaussLegendreIsExactForPolynomialsAndResolvesOscillations) {
  constexpr double kTol = 1e-14;  // a single sum of 80 positive terms: ~80 eps relative
  Eigen::VectorXd x, w;
  reference::gauss_legendre_01(80, x, w);
  for (int k = 0; k < 160; k += 7) {
    double s = 0.0;
    for (int i = 0; i < x.size(); ++i) s += w(i) * std::pow(x(i), k);
    EXPECT_NEAR(s * (k + 1), 1.0, kTol) << "int xi^" << k;
  }
  // Highest frequency of the N = 16 integrands: 16 pi.
  const double a = 16.0 * std::numbers::pi, b = 0.3;
  double s = 0.0;
  for (int i = 0; i < x.size(); ++i) s += w(i) * std::sin(a * x(i) + b);
  EXPECT_NEAR(s, (std::cos(b) - std::cos(a + b)) / a, kTol);
}

// The reference's AD derivatives against Richardson-extrapolated central differences of its own
// double-precision energies, so that the reference itself is shown right (moving quadrature nodes
// included) before it judges the model.
TEST(ReferenceSelfCheck, AutoDiffDerivativesMatchFiniteDifferences) {
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  MaxRatio worst{"reference AD vs Richardson FD"};
  for (int n : {0, 2, 3}) {
    for (const CraneParams& p : {section_34(n), heavy_cable(n)}) {
      const ReferenceCrane ref(p);
      for (int s = 0; s < 4; ++s) {
        const auto st = reference::random_state(rng, p);
        const auto lag = ref.lagrange(st.q, st.qdot);
        const int dof = ref.dof();
        // Richardson: D(h) = (f(x+h) - f(x-h)) / 2h, (4 D(h/2) - D(h)) / 3.
        auto rich = [](auto f, double h) {
          auto d = [&](double hh) { return (f(hh) - f(-hh)) / (2.0 * hh); };
          return (4.0 * d(0.5 * h) - d(h)) / 3.0;
        };
        for (int k = 0; k < dof; ++k) {
          const double h = 1e-3 * (k < 3 ? 1.0 : 1e-2);  // q_e are ~1e-2 m
          auto T = [&](double e) {
            Eigen::VectorXd q = st.q;
            q(k) += e;
            return ref.kinetic_energy(q, st.qdot);
          };
          auto V = [&](double e) {
            Eigen::VectorXd q = st.q;
            q(k) += e;
            return ref.gravity_energy(q).value + ref.elastic_energy(q).value;
          };
          const double dt = rich(T, h), dv = rich(V, h);
          const double t0 = T(0.0);
          const double v0 = ref.gravity_energy(st.q).abs + ref.elastic_energy(st.q).abs;
          const double st_ = lag.dtdq_abs(k) + kFiniteDifferenceNoise / kFiniteDifferenceRelTol * t0 / h;
          const double sv = lag.dvdq_abs(k) + kFiniteDifferenceNoise / kFiniteDifferenceRelTol * v0 / h;
          EXPECT_LE(std::abs(dt - lag.dtdq(k)), kFiniteDifferenceRelTol * st_) << "dT/dq_" << k;
          EXPECT_LE(std::abs(dv - lag.dvdq(k)), kFiniteDifferenceRelTol * sv) << "dV/dq_" << k;
          worst.add(std::abs(dt - lag.dtdq(k)), st_);
          worst.add(std::abs(dv - lag.dvdq(k)), sv);
        }
        // Mdot = d/dt M(q + t qdot).
        const double h = 1e-3 / std::max(1.0, st.qdot.cwiseAbs().maxCoeff());
        Eigen::MatrixXd fd = (4.0 * (ref.mass_matrix(st.q + 0.5 * h * st.qdot) -
                                     ref.mass_matrix(st.q - 0.5 * h * st.qdot)) / h -
                              (ref.mass_matrix(st.q + h * st.qdot) -
                               ref.mass_matrix(st.q - h * st.qdot)) / (2.0 * h)) / 3.0;
        for (int i = 0; i < dof; ++i)
          for (int j = 0; j < dof; ++j) {
            const double sc = lag.mdot_abs(i, j) +
                              kFiniteDifferenceNoise / kFiniteDifferenceRelTol * lag.m_abs(i, j) / h;
            EXPECT_LE(std::abs(fd(i, j) - lag.mdot(i, j)), kFiniteDifferenceRelTol * sc)
                << "Mdot(" << i << "," << j << ")";
            worst.add(std::abs(fd(i, j) - lag.mdot(i, j)), sc);
          }
        // T from |v|^2 directly equals 1/2 qdot' M qdot of the reference's own M.
        const double t_direct = ref.kinetic_energy(st.q, st.qdot);
        EXPECT_NEAR(0.5 * st.qdot.dot(lag.m * st.qdot), t_direct, kQuadratureRelTol * t_direct);
      }
    }
  }
}

// ---- 1. Mass matrix ------------------------------------------------------------------------------

TEST(MassMatrix, SymmetricPositiveDefiniteEqualsHessianOfTAndGivesT) {
  const unsigned seed = test_seed();
  SCOPED_TRACE("seed " + std::to_string(seed));
  RecordProperty("seed", std::to_string(seed));
  std::mt19937 rng(seed);
  MaxRatio w_m{"M vs reference Hessian of T (entrywise)"};
  MaxRatio w_sym{"M - M' (entrywise)"};
  MaxRatio w_t{"T: 1/2 qd'M qd and kinetic_energy vs |v|^2"};
  MaxRatio w_pol{"M vs polarization T(ei+ej)-T(ei)-T(ej)"};
  for (const Case& c : cases(rng)) {
    SCOPED_TRACE(c.name);
    const CraneModel model(c.params);
    const ReferenceCrane ref(c.params);
    auto ws = model.make_workspace();
    const int n = model.dof();
    ASSERT_EQ(ref.dof(), n);
    Eigen::MatrixXd m(n, n);
    for (int s = 0; s < kStatesPerCase; ++s) {
      const auto st = reference::random_state(rng, c.params);
      SCOPED_TRACE("state " + std::to_string(s));
      model.mass_matrix(st.q, m, ws);
      const auto md = ref.mass_matrix_directional(st.q, Eigen::VectorXd::Zero(n));
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const double sc = md.m_abs(i, j);
          EXPECT_LE(std::abs(m(i, j) - m(j, i)), kSymmetryRelTol * sc) << "(" << i << "," << j << ")";
          EXPECT_LE(std::abs(m(i, j) - md.m(i, j)), kQuadratureRelTol * sc)
              << "M(" << i << "," << j << ") model " << m(i, j) << " reference " << md.m(i, j);
          w_sym.add(std::abs(m(i, j) - m(j, i)), sc);
          w_m.add(std::abs(m(i, j) - md.m(i, j)), sc);
        }
      Eigen::LLT<Eigen::MatrixXd> llt(m);
      EXPECT_EQ(llt.info(), Eigen::Success);
      const double min_eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(
                                 0.5 * (m + m.transpose()), Eigen::EigenvaluesOnly)
                                 .eigenvalues()
                                 .minCoeff();
      EXPECT_GT(min_eig, 0.0);

      // Polarization of the directly integrated T (T quadratic in qdot, so exact up to the
      // cancellation of T(e_i + e_j) against T(e_i) + T(e_j)).
      for (int i = 0; i < n; ++i)
        for (int j = i; j < n; ++j) {
          const Eigen::VectorXd ei = Eigen::VectorXd::Unit(n, i), ej = Eigen::VectorXd::Unit(n, j);
          const double tij = ref.kinetic_energy(st.q, ei + ej), ti = ref.kinetic_energy(st.q, ei),
                       tj = ref.kinetic_energy(st.q, ej);
          const double pol = (i == j) ? 2.0 * ti : tij - ti - tj;
          const double sc = tij + ti + tj;
          EXPECT_LE(std::abs(pol - m(i, j)), kQuadratureRelTol * sc) << "(" << i << "," << j << ")";
          w_pol.add(std::abs(pol - m(i, j)), sc);
        }

      const double t_ref = ref.kinetic_energy(st.q, st.qdot);
      const double t_quad = 0.5 * st.qdot.dot(m * st.qdot);
      const double t_model = model.kinetic_energy(st.q, st.qdot, ws);
      EXPECT_LE(std::abs(t_quad - t_ref), kQuadratureRelTol * t_ref);
      EXPECT_LE(std::abs(t_model - t_ref), kQuadratureRelTol * t_ref);
      w_t.add(std::abs(t_quad - t_ref), t_ref);
      w_t.add(std::abs(t_model - t_ref), t_ref);
    }
  }
}

// The header promises an SPD M for every allowed N (validate() accepts up to kMaxSineModes sines
// and kMaxModes orthonormal functions).
// The sines sin(k pi xi / 2), k = 1..N, restricted to [0, 1] are nearly linearly dependent (their
// Gram matrix Lambda_22 has ~N/2 eigenvalues near 1 and the rest decaying geometrically, like a
// time-frequency concentration operator), so M_ee = rho A l Lambda_22 + m2 Psi_l' Psi_l loses
// definiteness in floating point once N is large. This test asks for a successful Cholesky
// factorisation and a positive smallest eigenvalue at the hanging equilibrium and at random states.
TEST(MassMatrix, NumericallyPositiveDefiniteForEveryAllowedModeCount) {
  const unsigned seed = test_seed() + 3;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  int first_failure = -1;
  for (const RitzBasisKind basis : {RitzBasisKind::kSine, RitzBasisKind::kOrthonormal})
  for (int n = 1; n <= (basis == RitzBasisKind::kSine ? kMaxSineModes : kMaxModes); ++n) {
    SCOPED_TRACE("N = " + std::to_string(n) + ", basis " + std::string(to_string(basis)));
    CraneParams p = section_34(n);
    p.basis = basis;
    const CraneModel model(p);
    auto ws = model.make_workspace();
    Eigen::MatrixXd m(model.dof(), model.dof());
    std::vector<Eigen::VectorXd> states{model.hanging_equilibrium(10.0).q};
    for (int s = 0; s < 3; ++s) states.push_back(reference::random_state(rng, p).q);
    bool ok = true;
    for (const Eigen::VectorXd& q : states) {
      model.mass_matrix(q, m, ws);
      const Eigen::LLT<Eigen::MatrixXd> llt(m);
      const double min_eig =
          Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(m, Eigen::EigenvaluesOnly)
              .eigenvalues()
              .minCoeff();
      ok = ok && llt.info() == Eigen::Success && min_eig > 0.0;
    }
    EXPECT_TRUE(ok) << "M is not numerically positive definite";
    if (!ok && first_failure < 0) first_failure = n;
  }
  std::printf("  first N with a numerically indefinite M: %d (kMaxSineModes = %d, kMaxModes = %d)\n",
              first_failure, kMaxSineModes, kMaxModes);
}

// ---- 2. Potential energies ---------------------------------------------------------------------

TEST(Energies, PotentialGravityAndElasticMatchReferenceQuadrature) {
  const unsigned seed = test_seed() + 1;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  MaxRatio w_g{"V_g vs reference"}, w_e{"V_e vs reference"}, w_v{"V vs reference"};
  MaxRatio w_k{"K_ee vs Hessian of reference V_e"};
  for (const Case& c : cases(rng)) {
    SCOPED_TRACE(c.name);
    const CraneModel model(c.params);
    const ReferenceCrane ref(c.params);
    const int n = model.dof(), N = model.modes();
    Eigen::MatrixXd k(n, n);
    for (int s = 0; s < kStatesPerCase; ++s) {
      const auto st = reference::random_state(rng, c.params);
      const auto vg = ref.gravity_energy(st.q);
      const auto ve = ref.elastic_energy(st.q);
      const double vg_m = model.gravity_energy(st.q), ve_m = model.elastic_energy(st.q);
      EXPECT_LE(std::abs(vg_m - vg.value), kQuadratureRelTol * vg.abs)
          << "model " << vg_m << " reference " << vg.value;
      w_g.add(std::abs(vg_m - vg.value), vg.abs);
      if (N > 0) {
        EXPECT_LE(std::abs(ve_m - ve.value), kQuadratureRelTol * ve.value)
            << "model " << ve_m << " reference " << ve.value;
        w_e.add(std::abs(ve_m - ve.value), ve.value);
      } else {
        EXPECT_EQ(ve_m, 0.0);
      }
      const double v_m = model.potential_energy(st.q);
      EXPECT_LE(std::abs(v_m - vg.value - ve.value), kQuadratureRelTol * (vg.abs + ve.abs));
      w_v.add(std::abs(v_m - vg.value - ve.value), vg.abs + ve.abs);

      model.stiffness_matrix(st.q, k);
      EXPECT_TRUE(k.topRows(3).isZero(0.0) && k.leftCols(3).isZero(0.0));
      if (N > 0) {
        const Eigen::MatrixXd h = ref.elastic_hessian(st.q);
        const Eigen::MatrixXd kee = k.bottomRightCorner(N, N);
        for (int i = 0; i < N; ++i)
          for (int j = 0; j < N; ++j) {
            const double sc = std::sqrt(h(i, i) * h(j, j));  // Cauchy-Schwarz bound of the entry
            EXPECT_LE(std::abs(kee(i, j) - h(i, j)), kQuadratureRelTol * sc)
                << "K_ee(" << i << "," << j << ") model " << kee(i, j) << " reference " << h(i, j);
            w_k.add(std::abs(kee(i, j) - h(i, j)), sc);
          }
      }
    }
  }
}

// ---- 3. Lagrangian consistency -----------------------------------------------------------------

TEST(Lagrange, NonlinearForcesMassRateAndForwardDynamicsFollowFromTheLagrangian) {
  const unsigned seed = test_seed() + 2;
  SCOPED_TRACE("seed " + std::to_string(seed));
  RecordProperty("seed", std::to_string(seed));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uf(-2000.0, 2000.0), ut(-500.0, 500.0);
  MaxRatio w_md{"Mdot vs d/dt of reference M (entrywise)"};
  MaxRatio w_f{"f_non vs reference (rowwise)"};
  MaxRatio w_l{"Lagrange residual of forward_dynamics (rowwise)"};
  for (const Case& c : cases(rng)) {
    SCOPED_TRACE(c.name);
    const CraneModel model(c.params);
    const ReferenceCrane ref(c.params);
    auto ws = model.make_workspace();
    const int n = model.dof();
    const Eigen::MatrixXd d = damping_reference(c.params);
    ASSERT_EQ(model.damping_matrix().rows(), n);
    ASSERT_EQ((model.damping_matrix() - d).cwiseAbs().maxCoeff(), 0.0)
        << "damping_matrix\n" << model.damping_matrix() << "\nexpected\n" << d;
    Eigen::MatrixXd mdot(n, n), m(n, n);
    Eigen::VectorXd f(n), qdd(n);
    for (int s = 0; s < kStatesPerCase; ++s) {
      const auto st = reference::random_state(rng, c.params);
      SCOPED_TRACE("state " + std::to_string(s));
      const auto lag = ref.lagrange(st.q, st.qdot);

      model.mass_matrix_rate(st.q, st.qdot, mdot, ws);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const double sc = lag.mdot_abs(i, j);
          EXPECT_LE(std::abs(mdot(i, j) - lag.mdot(i, j)), kQuadratureRelTol * sc)
              << "Mdot(" << i << "," << j << ") model " << mdot(i, j) << " reference "
              << lag.mdot(i, j);
          w_md.add(std::abs(mdot(i, j) - lag.mdot(i, j)), sc);
        }

      model.nonlinear_forces(st.q, st.qdot, f, ws);
      for (int i = 0; i < n; ++i) {
        const double sc = lag.f_non_abs(i);
        EXPECT_LE(std::abs(f(i) - lag.f_non(i)), kLagrangeRelTol * sc)
            << "f_non(" << i << ") model " << f(i) << " reference " << lag.f_non(i)
            << "  [-Mdot qd " << -lag.mdot_qdot(i) << ", dT/dq " << lag.dtdq(i) << ", -dV/dq "
            << -lag.dvdq(i) << ", Kq " << lag.kq(i) << "]";
        w_f.add(std::abs(f(i) - lag.f_non(i)), sc);
      }

      const Eigen::Vector2d u(uf(rng), ut(rng));
      model.forward_dynamics(st.q, st.qdot, u, qdd, ws);
      Eigen::VectorXd bu = Eigen::VectorXd::Zero(n);
      bu.head<2>() = u;
      const Eigen::VectorXd dqd = d * st.qdot;
      const Eigen::VectorXd res =
          lag.m * qdd + lag.mdot_qdot - lag.dtdq + lag.dvdq - bu + dqd;
      for (int i = 0; i < n; ++i) {
        double sc = std::max({lag.mdot_qdot_abs(i), lag.dtdq_abs(i), lag.dvdq_abs(i),
                              std::abs(bu(i)), (d.row(i).cwiseAbs() * st.qdot.cwiseAbs()).value()});
        double mq = 0.0, mq_abs = 0.0;
        for (int j = 0; j < n; ++j) {
          mq += std::sqrt(lag.m(i, i) * lag.m(j, j)) * std::abs(qdd(j));
          mq_abs += lag.m_abs(i, j) * std::abs(qdd(j));
        }
        sc = std::max({sc, mq, mq_abs});
        EXPECT_LE(std::abs(res(i)), kLagrangeRelTol * sc)
            << "row " << i << " residual " << res(i) << " scale " << sc;
        w_l.add(std::abs(res(i)), sc);
      }
    }
  }
}

// ---- 4. Basis ------------------------------------------------------------------------------------

// Lambda matrices computed by the reference in their dimensional definitions (thesis 2.4.1) at a
// given l, with dPsi/dl taken along a material element (x fixed) by AD: Psi_k(x, l) =
// sin(k pi (x - L + l) / (2 l)), so d x_hat / d l = 1 at fixed x.
struct LambdaSet {
  Eigen::RowVectorXd l1, l2, l21;
  Eigen::MatrixXd l11, l12, l22, l33;
  // term-magnitude scales
  Eigen::RowVectorXd a1, a2, a21;
  Eigen::MatrixXd a11, a12, a22, a33;
};

LambdaSet reference_lambdas(int n, double l) {
  using D1 = Eigen::AutoDiffScalar<Eigen::Matrix<double, 1, 1>>;
  Eigen::VectorXd xi, w;
  reference::gauss_legendre_01(80, xi, w);
  LambdaSet s;
  s.l1 = s.l2 = s.l21 = s.a1 = s.a2 = s.a21 = Eigen::RowVectorXd::Zero(n);
  s.l11 = s.l12 = s.l22 = s.l33 = s.a11 = s.a12 = s.a22 = s.a33 = Eigen::MatrixXd::Zero(n, n);
  Eigen::RowVectorXd psi(n), phi(n), dpsi(n);
  for (int j = 0; j < xi.size(); ++j) {
    const double xh = l * xi(j), wl = w(j) * l;
    for (int k = 1; k <= n; ++k) {
      const double c = k * std::numbers::pi / 2.0;
      // along a material element: x_hat and l move together
      const D1 xh_m(xh, Eigen::Matrix<double, 1, 1>(1.0)), l_m(l, Eigen::Matrix<double, 1, 1>(1.0));
      const D1 p_m = sin(c * xh_m / l_m);
      // at fixed l: derivative in x_hat
      const D1 xh_x(xh, Eigen::Matrix<double, 1, 1>(1.0));
      const D1 p_x = sin(c * xh_x / l);
      psi(k - 1) = p_m.value();
      phi(k - 1) = p_m.derivatives()(0);
      dpsi(k - 1) = p_x.derivatives()(0);
    }
    s.l1 += wl * phi;
    s.a1 += wl * phi.cwiseAbs();
    s.l2 += wl * psi / l;
    s.a2 += wl * psi.cwiseAbs() / l;
    s.l21 += wl * xh * psi / (l * l);
    s.a21 += wl * xh * psi.cwiseAbs() / (l * l);
    s.l11 += l * wl * phi.transpose() * phi;
    s.a11 += l * wl * phi.cwiseAbs().transpose() * phi.cwiseAbs();
    s.l12 += wl * phi.transpose() * psi;
    s.a12 += wl * phi.cwiseAbs().transpose() * psi.cwiseAbs();
    s.l22 += wl * psi.transpose() * psi / l;
    s.a22 += wl * psi.cwiseAbs().transpose() * psi.cwiseAbs() / l;
    s.l33 += l * wl * dpsi.transpose() * dpsi;
    s.a33 += l * wl * dpsi.cwiseAbs().transpose() * dpsi.cwiseAbs();
  }
  return s;
}

void expect_close(const Eigen::MatrixXd& model, const Eigen::MatrixXd& ref,
                  const Eigen::MatrixXd& scale, double tol, const char* name, MaxRatio& worst) {
  ASSERT_EQ(model.rows(), ref.rows());
  ASSERT_EQ(model.cols(), ref.cols());
  for (int i = 0; i < ref.rows(); ++i)
    for (int j = 0; j < ref.cols(); ++j) {
      EXPECT_LE(std::abs(model(i, j) - ref(i, j)), tol * scale(i, j))
          << name << "(" << i << "," << j << ") model " << model(i, j) << " reference " << ref(i, j);
      worst.add(std::abs(model(i, j) - ref(i, j)), scale(i, j));
    }
}

TEST(RitzBasis, LambdaMatricesMatchReferenceQuadratureAndAreLengthIndependent) {
  MaxRatio worst{"Lambda_* vs reference quadrature"};
  for (int n = 1; n <= 8; ++n) {
    SCOPED_TRACE("N = " + std::to_string(n));
    const RitzBasis b(n);
    for (double l : {0.37, 1.0, 4.6}) {  // the matrices must not depend on l
      SCOPED_TRACE("l = " + std::to_string(l));
      const LambdaSet s = reference_lambdas(n, l);
      expect_close(b.lambda1(), s.l1, s.a1, kBasisRelTol, "Lambda_1", worst);
      expect_close(b.lambda2(), s.l2, s.a2, kBasisRelTol, "Lambda_2", worst);
      expect_close(b.lambda21(), s.l21, s.a21, kBasisRelTol, "Lambda_21", worst);
      expect_close(b.lambda11(), s.l11, s.a11, kBasisRelTol, "Lambda_11", worst);
      expect_close(b.lambda12(), s.l12, s.a12, kBasisRelTol, "Lambda_12", worst);
      expect_close(b.lambda22(), s.l22, s.a22, kBasisRelTol, "Lambda_22", worst);
      expect_close(b.lambda33(), s.l33, s.a33, kBasisRelTol, "Lambda_33", worst);
    }
  }
}

TEST(RitzBasis, ClosedForms) {
  const double pi = std::numbers::pi;
  MaxRatio w12{"|Lambda_1 - Lambda_2|"}, wcf{"closed forms (abs)"};
  for (int n = 1; n <= 8; ++n) {
    SCOPED_TRACE("N = " + std::to_string(n));
    const RitzBasis b(n);
    for (int k = 1; k <= n; ++k) {
      const int i = k - 1;
      EXPECT_NEAR(b.lambda1()(i), b.lambda2()(i), kLambda1EqualsLambda2Tol);
      w12.add(std::abs(b.lambda1()(i) - b.lambda2()(i)), 1.0);
      // int_0^1 sin(k pi xi / 2) dxi
      const double l2 = 2.0 * (1.0 - std::cos(k * pi / 2.0)) / (k * pi);
      EXPECT_NEAR(b.lambda2()(i), l2, kBasisRelTol * 2.0) << "Lambda_2 k=" << k;
      wcf.add(std::abs(b.lambda2()(i) - l2), 1.0);
      const double l22 = 0.5 - std::sin(k * pi) / (2.0 * k * pi);
      EXPECT_NEAR(b.lambda22()(i, i), l22, kBasisRelTol) << "Lambda_22 k=" << k;
      wcf.add(std::abs(b.lambda22()(i, i) - l22), 1.0);
      // Psi_l = sin(k pi / 2) = 1, 0, -1, 0, ...
      const double tip = (k % 2 == 0) ? 0.0 : ((k % 4 == 1) ? 1.0 : -1.0);
      EXPECT_NEAR(b.psi_tip()(i), tip, 1e-15) << "Psi_l k=" << k;  // sin(k pi/2) to 1 ulp of pi
      EXPECT_NEAR(b.dpsi_root()(i), k * pi / 2.0, 1e-15 * k * pi) << "psi'(0) k=" << k;
      for (int m = 1; m <= n; ++m) {
        // int_0^1 (k pi/2)(m pi/2) cos(k pi xi/2) cos(m pi xi/2) dxi
        auto s = [&](int j) {
          return j == 0 ? 1.0 : 2.0 * std::sin(j * pi / 2.0) / (j * pi);  // int cos(j pi xi/2)
        };
        const double l33 = (k * m * pi * pi / 8.0) * (s(k - m) + s(k + m));
        const double sc = k * m * pi * pi / 4.0;  // |integrand| bound
        EXPECT_NEAR(b.lambda33()(k - 1, m - 1), l33, kBasisRelTol * sc)
            << "Lambda_33(" << k << "," << m << ")";
        wcf.add(std::abs(b.lambda33()(k - 1, m - 1) - l33) / sc, 1.0);
      }
    }
  }
}

// ---- The simulator's per-sample evaluation ------------------------------------------------------

// CraneModel::observe computes a sample row's quantities from one kernel call and one sin/cos; it
// must give what the separate functions (each tested above or in test_model_limits against an
// independent computation) give. The same operations in the same order, so the bound is round-off
// of a few ulps, not a physics tolerance.
TEST(Observe, EqualsTheSeparateEvaluations) {
  const unsigned seed = test_seed() + 5;
  SCOPED_TRACE("seed " + std::to_string(seed));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uf(-2000.0, 2000.0), ut(-500.0, 500.0);
  constexpr double kRoundoff = 1e-14;
  MaxRatio worst{"observe vs separate evaluations (relative)"};
  for (const Case& c : cases(rng)) {
    SCOPED_TRACE(c.name);
    const CraneModel model(c.params);
    auto ws = model.make_workspace();
    const int n = model.dof();
    for (int k = 0; k < kStatesPerCase; ++k) {
      const auto [q, qd] = reference::random_state(rng, c.params);
      const Eigen::Vector2d u(uf(rng), ut(rng));
      Eigen::VectorXd qdd_observe(n), qdd(n);
      ModelSnapshot snap{};
      model.observe(q, qd, u, qdd_observe, snap);
      model.forward_dynamics(q, qd, u, qdd, ws);
      auto expect_close = [&](double got, double want, double scale, const char* what) {
        const double err = std::abs(got - want);
        worst.add(err, scale);
        EXPECT_LE(err, kRoundoff * scale) << what << ": " << got << " vs " << want;
      };
      for (int i = 0; i < n; ++i)
        expect_close(qdd_observe(i), qdd(i), qdd.cwiseAbs().maxCoeff(), "qddot");
      const CableTension t = model.tension(q, qd, qdd);
      const double t_scale = std::abs(t.winch) + std::abs(t.payload);
      expect_close(snap.tension.winch, t.winch, t_scale, "tension at the winch");
      expect_close(snap.tension.payload, t.payload, t_scale, "tension at the payload");
      const Eigen::Vector2d p = model.payload_position(q), v = model.payload_velocity(q, qd);
      for (int i = 0; i < 2; ++i) {
        expect_close(snap.payload_position(i), p(i), p.norm(), "payload position");
        expect_close(snap.payload_velocity(i), v(i), v.norm(), "payload velocity");
      }
      const double kinetic = model.kinetic_energy(q, qd, ws);
      const double potential = model.potential_energy(q);
      expect_close(snap.kinetic_energy, kinetic, kinetic, "kinetic energy");
      expect_close(snap.potential_energy, potential,
                   std::abs(model.gravity_energy(q)) + model.elastic_energy(q), "potential energy");
      expect_close(snap.hoist_length, model.hoist_length(q), c.params.nominal_length,
                   "hoist length");
    }
  }
}

}  // namespace
}  // namespace cranelab

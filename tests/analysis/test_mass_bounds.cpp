// Mass-matrix bounds of thesis Sections 4.2.3 and 4.5 (Figs. 4.1, 4.3): M_bar and its derivatives
// against independent computations, positive definiteness for both mass sets of Fig. 4.1, and the
// delta constants as true upper bounds of the inequality the passivity proofs use.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/AutoDiff>

#include "cranelab/analysis/mass_bounds.h"
#include "cranelab/rigid_reduction.h"

namespace cranelab {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr unsigned kSeed = 20261214;

CraneParams section_3_4_params() { return CraneParams{}; }  // m1 = 5, m2 = 500, mw = 20

CraneParams heavy_trolley_params() {
  CraneParams p;
  p.trolley_mass = 500.0;
  p.payload_mass = 5.0;
  return p;
}

double lambda_min(const Eigen::Matrix2d& m) {
  return Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(m).eigenvalues()(0);
}

// Independent M_bar: the Schur complement of the 3 x 3 rigid M with the entries as the thesis lists
// them in Section 4.2.3 (no cancellation of powers of l), in automatic differentiation over
// (theta, phi).
using Ad = Eigen::AutoDiffScalar<Eigen::Vector2d>;
Eigen::Matrix<Ad, 2, 2> mbar_autodiff(const CraneParams& p, double phi, double theta) {
  const Ad th(theta, 2, 0), ph(phi, 2, 1);
  const double r = p.winch_radius, m2 = p.payload_mass, mu = p.cable_mass_per_length();
  const Ad l = p.nominal_length - r * ph;
  const Ad m11 = Ad(p.trolley_mass + m2 + p.winch_mass + mu * p.nominal_length);
  const Ad m12 = r * sin(th) * (m2 + mu * l);
  const Ad m13 = -cos(th) * (m2 * l + 0.5 * mu * l * l);
  const Ad m22 = Ad(r * r * (0.5 * p.winch_mass + m2 + mu * p.nominal_length));
  const Ad m33 = l * l * (m2 + mu * l / 3.0);
  Eigen::Matrix<Ad, 2, 2> out;
  out(0, 0) = m11 - m13 * m13 / m33;
  out(0, 1) = m12;  // M23 = 0
  out(1, 0) = m12;
  out(1, 1) = m22;
  return out;
}

TEST(MassBounds, MbarMatchesRigidReduction) {
  std::mt19937 rng(kSeed);
  std::printf("seed %u\n", kSeed);
  const CraneParams p = section_3_4_params();
  std::uniform_real_distribution<double> th(-0.5 * kPi, 0.5 * kPi), ph(0.0, 0.999 * p.nominal_length / p.winch_radius);
  for (int k = 0; k < 200; ++k) {
    const double t = th(rng), f = ph(rng);
    const Eigen::Matrix2d ref = rigid_reduction(p, f, t, Eigen::Vector3d::Zero()).m_bar;
    const Eigen::Matrix2d got = mass_matrix_derivatives(p, f, t).m_bar;
    // Same quantity by two rearrangements: agreement to a few ulps of the largest entry (~525 kg).
    EXPECT_LT((got - ref).cwiseAbs().maxCoeff(), 1e-12 * ref.cwiseAbs().maxCoeff()) << t << " " << f;
  }
}

TEST(MassBounds, DerivativesMatchAutodiffAndFiniteDifferences) {
  std::mt19937 rng(kSeed + 1);
  for (const CraneParams& p : {section_3_4_params(), heavy_trolley_params()}) {
    std::uniform_real_distribution<double> th(-0.5 * kPi, 0.5 * kPi),
        ph(0.0, 0.99 * p.nominal_length / p.winch_radius);
    for (int k = 0; k < 100; ++k) {
      const double t = th(rng), f = ph(rng);
      const MassMatrixDerivatives d = mass_matrix_derivatives(p, f, t);
      const auto ad = mbar_autodiff(p, f, t);
      // Central differences of rigid_reduction (independent code), step h: truncation ~h^2 M'''
      // ~ 1e-8 relative, rounding ~eps M / h ~ 1e-10 relative.
      const double h = 1e-4;
      const Eigen::Matrix2d fd_t = (rigid_reduction(p, f, t + h, Eigen::Vector3d::Zero()).m_bar -
                                    rigid_reduction(p, f, t - h, Eigen::Vector3d::Zero()).m_bar) /
                                   (2 * h);
      const Eigen::Matrix2d fd_p = (rigid_reduction(p, f + h, t, Eigen::Vector3d::Zero()).m_bar -
                                    rigid_reduction(p, f - h, t, Eigen::Vector3d::Zero()).m_bar) /
                                   (2 * h);
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
          // AD is exact to rounding; the scale of dM/dtheta is ~m2, of dM/dphi ~r^2 mu ~1e-4 but
          // its (1,1) entry is a difference of O(m2) quantities in the thesis form, so absolute
          // error ~ eps m2 / r.
          EXPECT_NEAR(d.d_theta(i, j), ad(i, j).derivatives()(0), 1e-11 * p.payload_mass + 1e-12);
          EXPECT_NEAR(d.d_phi(i, j), ad(i, j).derivatives()(1), 1e-11 * p.payload_mass);
          EXPECT_NEAR(d.d_theta(i, j), fd_t(i, j), 1e-7 * (std::abs(fd_t(i, j)) + p.payload_mass * 1e-3));
          // rounding in FD of the (1,1) entry: eps * 525 / 1e-4 ~ 1e-9.
          EXPECT_NEAR(d.d_phi(i, j), fd_p(i, j), 1e-7 * std::abs(fd_p(i, j)) + 5e-9);
        }
    }
  }
}

TEST(MassBounds, RhoCoordinatesAreCongruence) {
  const CraneParams p = section_3_4_params();
  const Eigen::Matrix2d m = mass_matrix_derivatives(p, 12.0, 0.4).m_bar;
  Eigen::Matrix2d j;
  j << 1.0, 0.0, 0.0, -p.winch_radius;
  const Eigen::Matrix2d ref = j.inverse().transpose() * m * j.inverse();
  EXPECT_LT((to_rho_coordinates(m, p.winch_radius) - ref).cwiseAbs().maxCoeff(), 1e-12 * ref.norm());
}

// Fig. 4.1: lambda_min(M_bar) > 0 over the whole range, for both mass sets, and the reported
// minimum is the true infimum (no random sample below it).
TEST(MassBounds, MbarPositiveDefiniteBothMassSets) {
  std::mt19937 rng(kSeed + 2);
  for (const CraneParams& p : {section_3_4_params(), heavy_trolley_params()}) {
    const MassBounds b = compute_mass_bounds(p);
    EXPECT_GT(b.min_eig_mbar.value, 0.0);
    std::uniform_real_distribution<double> th(-0.5 * kPi, 0.5 * kPi), ph(0.0, p.nominal_length / p.winch_radius);
    double sampled_min = 1e300;
    for (int k = 0; k < 200000; ++k) {
      const double t = th(rng), f = ph(rng);
      const double v = lambda_min(mass_matrix_derivatives(p, f, t).m_bar);
      ASSERT_GT(v, 0.0) << "theta " << t << " phi " << f;
      sampled_min = std::min(sampled_min, v);
    }
    // Relative 1e-9: the refined value sits on the boundary of the range; samples cannot go below.
    EXPECT_LE(b.min_eig_mbar.value, sampled_min * (1 + 1e-9));
    // And it is attained (within the refinement's tolerance) at the reported point.
    EXPECT_NEAR(lambda_min(mass_matrix_derivatives(p, b.min_eig_mbar.phi, b.min_eig_mbar.theta).m_bar),
                b.min_eig_mbar.value, 1e-12 * std::abs(b.min_eig_mbar.value) + 1e-15);
  }
}

// What the proofs need (docs/analysis.md): for every state and every sign of the rates,
//   s' Mdot s <= (delta_theta |thetadot| + delta_phi |phidot|) |s|^2.
TEST(MassBounds, DeltasAreTrueUpperBounds) {
  std::mt19937 rng(kSeed + 3);
  for (const CraneParams& p : {section_3_4_params(), heavy_trolley_params()}) {
    const MassBounds b = compute_mass_bounds(p);
    std::uniform_real_distribution<double> th(-0.5 * kPi, 0.5 * kPi),
        ph(0.0, p.nominal_length / p.winch_radius), u(-1.0, 1.0);
    for (int k = 0; k < 300000; ++k) {
      const double t = th(rng), f = ph(rng);
      const MassMatrixDerivatives d = mass_matrix_derivatives(p, f, t);
      const double td = 3.0 * u(rng), pd = 10.0 * u(rng);
      const Eigen::Vector2d s(u(rng), u(rng));
      const Eigen::Matrix2d mdot = d.d_theta * td + d.d_phi * pd;
      const Eigen::Matrix2d mdot_rho = to_rho_coordinates(mdot, p.winch_radius);
      // Rounding allowance: 1e-12 of the bound's scale.
      const double bound = (b.delta_theta * std::abs(td) + b.delta_phi * std::abs(pd)) * s.squaredNorm();
      const double bound_rho =
          (b.delta_theta_rho * std::abs(td) + b.delta_phi_rho * std::abs(pd)) * s.squaredNorm();
      ASSERT_LE(s.dot(mdot * s), bound * (1 + 1e-12) + 1e-300) << t << " " << f;
      ASSERT_LE(s.dot(mdot_rho * s), bound_rho * (1 + 1e-12) + 1e-300) << t << " " << f;
      // Each eigenvalue lies inside the reported extremes.
      const MassBoundsPoint e = mass_bounds_at(p, f, t);
      ASSERT_LE(e.eig_dmbar_dphi(1), b.max_eig_dmbar_dphi.value * (1 + 1e-12));
      ASSERT_GE(e.eig_dmbar_dphi(0), b.min_eig_dmbar_dphi.value * (1 + 1e-12));
      ASSERT_LE(e.eig_dmrho_dtheta(1), b.max_eig_dmrho_dtheta.value * (1 + 1e-12));
      ASSERT_LE(e.eig_dmbar_dtheta(1), b.max_eig_dmbar_dtheta.value * (1 + 1e-12));
    }
  }
}

// The bounds are tight: each reported extreme is attained at its reported point, and refinement
// only improves on the grid.
TEST(MassBounds, ExtremaAttainedAndRefinementImprovesGrid) {
  const CraneParams p = section_3_4_params();
  MassBoundsOptions coarse;
  coarse.refine = false;
  const MassBounds g = compute_mass_bounds(p, coarse);
  const MassBounds b = compute_mass_bounds(p);
  EXPECT_GE(b.delta_theta, g.delta_theta);
  EXPECT_GE(b.delta_phi, g.delta_phi);
  EXPECT_GE(b.delta_theta_rho, g.delta_theta_rho);
  EXPECT_GE(b.delta_phi_rho, g.delta_phi_rho);
  EXPECT_LE(b.min_eig_mbar.value, g.min_eig_mbar.value);
  const auto at = [&](const ExtremeEigenvalue& e) { return mass_bounds_at(p, e.phi, e.theta); };
  EXPECT_DOUBLE_EQ(at(b.max_eig_dmbar_dtheta).eig_dmbar_dtheta(1), b.max_eig_dmbar_dtheta.value);
  EXPECT_DOUBLE_EQ(at(b.max_eig_dmbar_dphi).eig_dmbar_dphi(1), b.max_eig_dmbar_dphi.value);
  EXPECT_DOUBLE_EQ(at(b.max_eig_dmrho_dphi).eig_dmrho_dphi(1), b.max_eig_dmrho_dphi.value);
  // theta -> -theta maps dM/dtheta to -diag(1,-1) dM/dtheta diag(1,-1): its spectrum is symmetric.
  EXPECT_NEAR(b.max_eig_dmbar_dtheta.value, -b.min_eig_dmbar_dtheta.value, 1e-9 * b.delta_theta);
  EXPECT_NEAR(b.max_eig_dmrho_dtheta.value, -b.min_eig_dmrho_dtheta.value, 1e-9 * b.delta_theta_rho);
}

// At theta = 0, dM/dphi = diag(r dm2e/dl, 0) (independent of the refinement): its maximum over l
// from a dense 1-D scan bounds delta_phi from below, and the refinement must reach it.
TEST(MassBounds, DeltaPhiReachesClosedFormAtZeroSway) {
  const CraneParams p = section_3_4_params();
  const double r = p.winch_radius, m2 = p.payload_mass, mu = p.cable_mass_per_length();
  double best = 0.0;
  for (int k = 0; k <= 100000; ++k) {
    const double l = p.nominal_length * k / 100000.0;
    // d/dl of (m2 l + mu l^2/2)^2 / (m2 l^2 + mu l^3/3), by central difference of the thesis form.
    auto m2e = [&](double x) {
      return std::pow(m2 * x + 0.5 * mu * x * x, 2) / (m2 * x * x + mu * x * x * x / 3.0);
    };
    const double x = std::max(l, 1e-3), h = 1e-4;
    best = std::max(best, r * (m2e(x + h) - m2e(x - h)) / (2 * h));
  }
  const MassBounds b = compute_mass_bounds(p);
  // The leading term 2 r mu / 3 (heavy payload) is ~8.4e-4; FD rounding ~eps m2 / h ~ 1e-9.
  EXPECT_NEAR(b.max_eig_dmbar_dphi.value, best, 1e-8);
  EXPECT_NEAR(b.delta_phi, 2.0 * r * mu / 3.0, 1e-3 * b.delta_phi);
}

// Erratum (thesis Section 4.5 with (4.12)): delta_phi = 1.5e-4 is below max |lambda(dM_bar/dphi)|
// (~8.4e-4 at theta = 0), so the inequality fails at a concrete state; the other three thesis
// values do bound their derivatives.
TEST(MassBounds, ThesisDeltasChecked) {
  const CraneParams p = section_3_4_params();
  const MassBounds b = compute_mass_bounds(p);
  EXPECT_LE(b.delta_theta, 550.0);
  EXPECT_LE(b.delta_theta_rho, 750.0);
  EXPECT_LE(b.delta_phi_rho, 1.5e-3);
  EXPECT_GT(b.delta_phi, 1.5e-4);
  // Witness: theta = 0, phi = 0, thetadot = 0, phidot = 1 rad/s, s = [1, 0].
  const MassMatrixDerivatives d = mass_matrix_derivatives(p, 0.0, 0.0);
  const Eigen::Vector2d s(1.0, 0.0);
  EXPECT_GT(s.dot(d.d_phi * s), 1.5e-4 * s.squaredNorm());
  // The thesis figure matches the bound of the off-diagonal term alone, r^2 mu = 1.26e-4, as if
  // the phi-dependence of M13^2 / M33 had been dropped.
  const double off_only = p.winch_radius * p.winch_radius * p.cable_mass_per_length();
  EXPECT_LT(off_only, 1.5e-4);
  EXPECT_NEAR(-b.min_eig_dmbar_dphi.value, off_only, 1e-3 * off_only);
}

// Erratum (4.11)-(4.13): with the signed rates, Mdot <= (delta_theta thetadot + delta_phi phidot) 1
// fails for any delta as soon as a rate is negative: thetadot = -1 rad/s, phidot = 0, s = e2 gives
// s' Mdot s = -dM22/dtheta = 0 > -delta_theta.
TEST(MassBounds, SignedRateBoundOfThesisFails) {
  const CraneParams p = section_3_4_params();
  const MassBounds b = compute_mass_bounds(p);
  const MassMatrixDerivatives d = mass_matrix_derivatives(p, 10.0, 0.3);
  const double td = -1.0;
  const Eigen::Vector2d s(0.0, 1.0);
  EXPECT_GT(s.dot(d.d_theta * td * s), b.delta_theta * td * s.squaredNorm());
  // The absolute-rate form holds there.
  EXPECT_LE(s.dot(d.d_theta * td * s), b.delta_theta * std::abs(td) * s.squaredNorm());
}

TEST(MassBounds, OptionsValidated) {
  MassBoundsOptions o;
  o.theta_points = 2;
  EXPECT_THROW(compute_mass_bounds(CraneParams{}, o), std::invalid_argument);
  o = {};
  o.phi_points = 0;
  EXPECT_THROW(compute_mass_bounds(CraneParams{}, o), std::invalid_argument);
}

}  // namespace
}  // namespace cranelab

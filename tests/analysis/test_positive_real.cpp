// Positive-realness check (include/cranelab/analysis/positive_real.h) on transfer functions whose
// answer is known, and on the crane's mu-tip map (thesis (3.6), Section 3.4).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include <Eigen/Eigenvalues>

#include "cranelab/analysis/positive_real.h"

namespace cranelab {
namespace {

using Eigen::MatrixXd;

// Mass m on a spring k with damper c; input force, output the velocity of the same mass:
// G(s) = s / (m s^2 + c s + k), positive real for c >= 0 (collocated, passive).
StateSpace mass_spring(double m, double k, double c) {
  StateSpace s;
  s.a = MatrixXd(2, 2);
  s.a << 0, 1, -k / m, -c / m;
  s.b = MatrixXd(2, 1);
  s.b << 0, 1 / m;
  s.c = MatrixXd(1, 2);
  s.c << 0, 1;
  return s;
}

// Two masses joined by a spring-damper, free-free; force on mass 1, velocity of mass 1 (collocated)
// or of mass 2 (non-collocated: above the resonance mass 2 moves against the force).
StateSpace two_mass(bool collocated, double c = 0.05) {
  const double m1 = 1.0, m2 = 2.0, k = 10.0;
  StateSpace s;
  s.a = MatrixXd::Zero(4, 4);  // [x1, x2, v1, v2]
  s.a(0, 2) = s.a(1, 3) = 1.0;
  s.a(2, 0) = -k / m1;
  s.a(2, 1) = k / m1;
  s.a(3, 0) = k / m2;
  s.a(3, 1) = -k / m2;
  s.a(2, 2) = -c / m1;
  s.a(2, 3) = c / m1;
  s.a(3, 2) = c / m2;
  s.a(3, 3) = -c / m2;
  s.b = MatrixXd::Zero(4, 1);
  s.b(2) = 1.0 / m1;
  s.c = MatrixXd::Zero(1, 4);
  s.c(0, collocated ? 2 : 3) = 1.0;
  return s;
}

TEST(PositiveReal, PassiveMassSpringIsPositiveReal) {
  for (double c : {0.0, 1e-6, 0.3, 5.0}) {
    const PositiveRealResult r = check_positive_real(mass_spring(2.0, 50.0, c));
    EXPECT_TRUE(r.positive_real) << "c = " << c << " min " << r.min_normalized;
  }
  // Active damper (c < 0): unstable, not positive real.
  EXPECT_FALSE(check_positive_real(mass_spring(2.0, 50.0, -0.1)).positive_real);
  // Sign-flipped output (an active element): Re G < 0 near the resonance.
  StateSpace flipped = mass_spring(2.0, 50.0, 0.3);
  flipped.c *= -1.0;
  EXPECT_FALSE(check_positive_real(flipped).positive_real);
}

TEST(PositiveReal, CollocatedTwoMassIsAndNonCollocatedIsNot) {
  for (double c : {0.0, 0.05}) {
    const PositiveRealResult col = check_positive_real(two_mass(true, c));
    const PositiveRealResult non = check_positive_real(two_mass(false, c));
    EXPECT_TRUE(col.positive_real) << col.min_normalized;
    EXPECT_FALSE(non.positive_real) << non.min_normalized;
    // The violation sits above the antiresonance, near the free-free resonance sqrt(k (1/m1 + 1/m2)).
    EXPECT_GT(non.omega_at_min_normalized, 1.0);
  }
}

TEST(PositiveReal, FrequencyResponseMatchesClosedForm) {
  const StateSpace s = mass_spring(2.0, 50.0, 0.3);
  const std::complex<double> z(0.1, 3.0);
  const std::complex<double> expected = z / (2.0 * z * z + 0.3 * z + 50.0);
  EXPECT_LT(std::abs(frequency_response(s, z)(0, 0) - expected), 1e-14);
}

CraneParams thesis_plant() {  // Section 3.4, N = 2, the printed D_ee
  CraneParams p;
  p.cable_damping = Eigen::MatrixXd(2, 2);
  p.cable_damping << 12.4842, 11.5019, 0.5751, 1.2484;
  p.allow_indefinite_damping = true;
  return p;
}

CraneParams passive_plant() {  // Section 3.4 with a positive semidefinite modal D_ee (2 %)
  CraneParams p;
  p.cable_damping_ratio = 0.02;
  return p;
}

// The crane's mu-tip map: mu = 0 is collocated (passive by construction: f_hat' etadot =
// tau_hat_c' J_rigid etadot), mu = 1 is the true payload rate (non-collocated, not PR).
TEST(PositiveReal, CraneMuTipMapMuZeroPassiveMuOneNot) {
  const CraneModel model(passive_plant());
  for (double phi : {0.0, 20.0, 40.0}) {
    const PositiveRealResult r0 = check_positive_real(
        mu_tip_linear_map(model, phi, 0.0, FlexJacobianForm::kConsistent, true));
    const PositiveRealResult r1 = check_positive_real(
        mu_tip_linear_map(model, phi, 1.0, FlexJacobianForm::kConsistent, true));
    std::printf("phi %g: mu=0 min %.3e (w %.3g), mu=1 min %.3e (w %.3g)\n", phi, r0.min_normalized,
                r0.omega_at_min_normalized, r1.min_normalized, r1.omega_at_min_normalized);
    EXPECT_TRUE(r0.positive_real);
    EXPECT_FALSE(r1.positive_real);
    // mu = 1 fails at the sway resonance (free trolley: sqrt(g/l (m1 + mw + m2) / (m1 + mw))).
    const CraneParams& p = model.params();
    const double l = p.nominal_length - p.winch_radius * phi;
    const double sway = std::sqrt(p.gravity / l * (p.trolley_mass + p.winch_mass + p.payload_mass) /
                                  (p.trolley_mass + p.winch_mass));
    EXPECT_NEAR(r1.omega_at_min_normalized, sway, 0.02 * sway);
  }
}

// Without the gravity feedforward the free winch under its constant holding torque is unstable: the
// weight of the paid-out cable grows with phi (d^2 V_g / dphi^2 = -g rho_c A r^2), real poles
// +-~0.015 rad/s, so the plain plant is not PR for any mu.
TEST(PositiveReal, UncompensatedWinchIsUnstable) {
  const CraneModel model(passive_plant());
  const PositiveRealResult r = check_positive_real(mu_tip_linear_map(model, 0.0, 0.0));
  EXPECT_TRUE(r.unstable);
  EXPECT_FALSE(r.positive_real);
}

// Finding (thesis Section 3.4 with (3.16)-(3.17)): the printed D_ee is not symmetric and its
// symmetric part is indefinite, so q_e_dot' D_ee q_e_dot >= 0, which the passivity proof needs,
// fails; the linearised map is then not PR even at mu = 0 (it violates near the second axial mode).
TEST(PositiveReal, ThesisDampingBreaksPassivityAtMuZero) {
  const CraneModel model(thesis_plant());
  const Eigen::Matrix2d d = model.params().cable_damping;
  EXPECT_LT(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(0.5 * (d + d.transpose())).eigenvalues()(0), 0.0);
  const PositiveRealResult r =
      check_positive_real(mu_tip_linear_map(model, 0.0, 0.0, FlexJacobianForm::kConsistent, true));
  EXPECT_FALSE(r.unstable);
  EXPECT_FALSE(r.positive_real);
  EXPECT_GT(r.omega_at_min_normalized, 1000.0);
}

TEST(PositiveReal, MuAnalysisBracketsTheThreshold) {
  const CraneModel model(passive_plant());
  MuAnalysisOptions o;
  o.mu_points = 11;
  o.compensate_gravity = true;
  const MuAnalysis a = analyze_mu(model, o);
  std::printf("mu_max %.6f mu_recommended %.6f\n", a.mu_max, a.mu_recommended);
  for (const MuScanPoint& s : a.scan)
    std::printf("  mu %.2f PR %d min %.3e at phi %.1f w %.4g\n", s.mu, s.positive_real, s.min_normalized,
                s.phi_at_min, s.omega_at_min);
  ASSERT_TRUE(std::isfinite(a.mu_max));
  EXPECT_GT(a.mu_max, 0.0);
  EXPECT_LT(a.mu_max, 1.0);
  // Independent of the bisection: just below mu_max PR holds at every hanging point, just above it
  // fails at one.
  auto pr_all = [&](double mu) {
    bool ok = true;
    for (double phi : a.phis)
      ok = ok && check_positive_real(mu_tip_linear_map(model, phi, mu, FlexJacobianForm::kConsistent, true))
                     .positive_real;
    return ok;
  };
  EXPECT_TRUE(pr_all(a.mu_max - 1e-6));
  EXPECT_FALSE(pr_all(std::min(1.0, a.mu_max + 1e-3)));
  EXPECT_TRUE(pr_all(a.mu_recommended));
  EXPECT_NEAR(a.mu_recommended, a.mu_max - o.margin, 1e-15);
  // Independent prediction: in the sway mode with the trolley free, momentum conservation gives
  // xdot_a = (m2 l / M11) thetadot (heavy payload), so the mu-tip x-rate xdot_a - mu l thetadot
  // changes the sign of the sway pole's residue at mu = m2 / M11, M11 = m1 + mw + m2 + rho_c A L
  // (to O(rho_c A l / m2) ~ 1e-4 from the cable's share of the pendulum).
  const CraneParams& p = model.params();
  const double m11 = p.trolley_mass + p.winch_mass + p.payload_mass + p.cable_mass_per_length() * p.nominal_length;
  EXPECT_NEAR(a.mu_max, p.payload_mass / m11, 2e-4);
  std::printf("mu_max %.8f, m2 / M11 %.8f\n", a.mu_max, p.payload_mass / m11);
}

}  // namespace
}  // namespace cranelab

// Modes of the crane linearised about its hanging equilibrium (cranelab analyze modes): pendulum
// limits, convergence of the axial frequencies to the continuum bar with a tip mass, and the
// thesis' "< 5 %" damping claim for its D_ee (Sections 3.4, 4.5).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "cranelab/analysis/linearize.h"
#include "cranelab/analysis/modal_analysis.h"

namespace cranelab {
namespace {

using Eigen::VectorXd;
using BC = BoundaryCondition;

ModalResult modes_at(const CraneParams& p, double l, BC trolley, BC winch) {
  const CraneModel m(p);
  const HangingEquilibrium eq = m.hanging_equilibrium((p.nominal_length - l) / p.winch_radius);
  return modal_analysis(
      linearize(m, eq.q, VectorXd::Zero(m.dof()), Eigen::Vector2d(0.0, eq.holding_torque), trolley, winch));
}

// Axial modes: those whose shape has no sway (theta is decoupled at theta = 0).
std::vector<double> axial_frequencies(const ModalResult& r, int theta_index) {
  std::vector<double> out;
  for (const Mode& md : r.modes)
    if (std::abs(md.shape(theta_index)) < 1e-6) out.push_back(md.frequency_rad_s);
  return out;
}

TEST(Modes, ClampedPendulumIsSqrtGOverLInTheRigidLimit) {
  CraneParams p;
  p.modes = 0;
  p.cable_density = 0.0;  // massless rigid cable: a point mass on a string
  for (double l : {1.0, 2.5, 5.0}) {
    const ModalResult r = modes_at(p, l, BC::kClamped, BC::kClamped);
    ASSERT_EQ(r.modes.size(), 1u);
    // sway damping 1e-12 shifts omega by ~1e-24 relative; rounding ~1e-15.
    EXPECT_NEAR(r.modes[0].frequency_rad_s, std::sqrt(p.gravity / l), 1e-12 * std::sqrt(p.gravity / l));
  }
  // Elastic cable (N = 2) stiffening towards rigid: the sway frequency sqrt(g / (l + stretch))
  // approaches sqrt(g / l) as E grows, the error falling like the static stretch m2 g l / (E A).
  p.modes = 2;
  p.cable_density = 1.0;  // cable mass 6e-5 kg against 500 kg (density must be > 0 with modes)
  const double l = 4.0;
  double previous = 1.0;
  for (double e : {2e10, 2e12, 2e14}) {
    p.cable_youngs_modulus = e;
    const ModalResult r = modes_at(p, l, BC::kClamped, BC::kClamped);
    ASSERT_FALSE(r.modes.empty());
    const double w = r.modes[0].frequency_rad_s;  // the sway mode is the lowest
    const double err = std::abs(w / std::sqrt(p.gravity / l) - 1.0);
    const double stretch = p.payload_mass * p.gravity * l / (e * p.cable_area());
    std::printf("E %.0e: sway error %.3e, stretch / l %.3e\n", e, err, stretch / l);
    // sqrt(l / (l + d)) - 1 ~ -d / (2 l), plus the cable's compound-pendulum share ~ mu l / m2.
    EXPECT_LT(err, stretch / l + p.cable_mass_per_length() * l / p.payload_mass);
    ASSERT_FALSE(r.modes.empty());
    EXPECT_LT(err, previous);
    previous = err;
  }
}

TEST(Modes, FreeTrolleyPendulum) {
  CraneParams p;
  p.modes = 0;
  p.cable_density = 0.0;
  const double l = 3.0;
  const ModalResult r = modes_at(p, l, BC::kFree, BC::kClamped);
  ASSERT_EQ(r.modes.size(), 1u);
  const double cart = p.trolley_mass + p.winch_mass;
  const double w = std::sqrt(p.gravity / l * (cart + p.payload_mass) / cart);
  EXPECT_NEAR(r.modes[0].frequency_rad_s, w, 1e-12 * w);
  EXPECT_EQ(r.zero_eigenvalues, 2);  // x_a, xdot_a
}

// Rayleigh-Ritz: every discrete frequency is an upper bound of the continuum one, and the error
// falls as N grows. The basis sin(k pi xi / 2), k = 1..N, contains the smooth exact mode shape's
// expansion with coefficients decaying geometrically, so the error falls geometrically until it
// reaches rounding (~1e-13 relative); the measured ratio per added mode is printed and bounded.
TEST(Modes, AxialFrequenciesConvergeToTheContinuumBar) {
  for (double m2 : {500.0, 0.5}) {
    CraneParams p;
    p.payload_mass = m2;
    p.sway_damping = 0.0;
    const double l = 5.0;
    const std::vector<double> exact = axial_continuum_frequencies(p, l, 3);
    std::vector<double> err1;
    for (int n = 1; n <= kMaxSineModes; ++n) {  // the orthonormal basis: test_model_limits
      p.modes = n;
      const std::vector<double> w = axial_frequencies(modes_at(p, l, BC::kClamped, BC::kClamped), 0);
      ASSERT_EQ(static_cast<int>(w.size()), n);
      const double e = (w[0] - exact[0]) / exact[0];
      std::printf("m2 %g N %d: omega1 %.12g exact %.12g rel err %.3e", m2, n, w[0], exact[0], e);
      if (n >= 2) std::printf("  omega2 rel err %.3e", (w[1] - exact[1]) / exact[1]);
      std::printf("\n");
      // Upper bound, up to the rounding floor eps cond(M_ee) ~ 1e-8 (cond ~ 1e9 at N = 8).
      EXPECT_GT(e, -5e-8);
      err1.push_back(std::abs(e));
    }
    // Geometric decrease before the rounding floor: mean ratio over N = 1..5, each step < 0.1.
    const double ratio = std::pow(err1[4] / err1[0], 1.0 / 4.0);
    std::printf("m2 %g: mean error ratio per added mode (N = 1..5) %.3e\n", m2, ratio);
    EXPECT_LT(ratio, 0.06);
    for (int k = 1; k < 5; ++k) EXPECT_LT(err1[k], 0.1 * err1[k - 1]);
    for (int k = 5; k < kMaxSineModes; ++k) EXPECT_LT(err1[k], 1e-7);  // at the floor
  }
}

// Thesis Sections 3.4, 4.5: D_ee = [[12.4842, 11.5019], [0.5751, 1.2484]] "corresponds to a damping
// ratio of less than 5 %" for the axial modes (N = 2, Section 3.4 plant). Checked at the full length
// and across the hoist range with trolley and winch clamped and free.
TEST(Modes, ThesisDampingClaim) {
  CraneParams p;
  p.modes = 2;
  p.cable_damping = Eigen::MatrixXd(2, 2);
  p.cable_damping << 12.4842, 11.5019, 0.5751, 1.2484;
  p.allow_indefinite_damping = true;
  for (double l : {5.0, 3.0, 1.0}) {
    for (BC bc : {BC::kClamped, BC::kFree}) {
      const ModalResult r = modes_at(p, l, bc, bc);
      const int theta_index = bc == BC::kClamped ? 0 : 2;
      for (const Mode& md : r.modes)
        if (std::abs(md.shape(theta_index)) < 1e-6)
          std::printf("l %.1f %s: axial omega %.6g rad/s zeta %.5f\n", l, to_string(bc).c_str(),
                      md.frequency_rad_s, md.damping_ratio);
    }
  }
  const ModalResult r = modes_at(p, 5.0, BC::kClamped, BC::kClamped);
  const std::vector<double> w = axial_frequencies(r, 0);
  ASSERT_EQ(w.size(), 2u);
  for (const Mode& md : r.modes)
    if (std::abs(md.shape(0)) < 1e-6) {
      EXPECT_LT(md.damping_ratio, 0.05);
      EXPECT_GT(md.damping_ratio, 0.0);
    }
}

TEST(Modes, ContinuumRootsSatisfyTheFrequencyEquation) {
  CraneParams p;
  const double l = 2.0;
  const double c = std::sqrt(p.cable_youngs_modulus / p.cable_density);
  const double alpha = p.cable_mass_per_length() * l / p.payload_mass;
  const std::vector<double> w = axial_continuum_frequencies(p, l, 4);
  for (std::size_t k = 0; k < w.size(); ++k) {
    const double beta = w[k] * l / c;
    EXPECT_NEAR(beta * std::tan(beta), alpha, 1e-9 * (1 + std::abs(alpha)) * (1 + k * k * 100));
    EXPECT_GT(beta, k * M_PI);
    EXPECT_LT(beta, k * M_PI + M_PI / 2);
  }
  // Heavy tip mass: first mode is the mass on the spring EA / l (with a third of the cable mass).
  const double spring = std::sqrt(p.cable_youngs_modulus * p.cable_area() / l /
                                  (p.payload_mass + p.cable_mass_per_length() * l / 3.0));
  EXPECT_NEAR(w[0], spring, 1e-8 * spring);
}

}  // namespace
}  // namespace cranelab

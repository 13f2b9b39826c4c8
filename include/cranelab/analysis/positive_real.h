// Positive realness of a linear system G(s) = C (sI - A)^-1 B + D (thesis Section 1.3.2, 3.4) and the
// mu-tip map of thesis (3.6) linearised about hanging points (docs/analysis.md).
//
// Definition used: G is positive real iff G is analytic in Re s > 0 and G(s) + G(s)^H >= 0 there.
// Poles on the jw axis (the free trolley's rigid-body pole, the undamped sway) are allowed by this
// definition when simple with Hermitian PSD residues. The check evaluates
//   lambda_min(G(sigma + jw) + G(sigma + jw)^H)
// on the line Re s = sigma > 0 (small): x^H (G + G^H) x is harmonic in s, so its minimum over
// Re s >= sigma is taken on that line or at infinity, and the test is exact for the shifted system
// G(s + sigma); a jw-axis pole with an indefinite residue shows as a large negative value near it,
// a pole in Re s > sigma makes G not positive real.
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>

#include "cranelab/crane_model.h"
#include "cranelab/controllers/payload_jacobians.h"

namespace cranelab {

struct StateSpace {
  Eigen::MatrixXd a, b, c, d;  // d empty or p x m
};

Eigen::MatrixXcd frequency_response(const StateSpace& sys, std::complex<double> s);

struct PositiveRealOptions {
  double sigma = -1.0;          // shift [1/s]; < 0: 1e-4 * the smallest nonzero |lambda(A)|
  double omega_min = 1e-3;      // [rad/s]
  double omega_max = 1e5;
  int omega_points = 2000;      // log grid, plus the imaginary parts of the poles and neighbours
  // Not PR where lambda_min(G + G^H) < -tolerance * |G|_F at the same s: rounding in G(s) is
  // relative to |G|, and this also holds in the 1/w tail of a strictly proper G.
  double tolerance = 1e-8;
};

struct PositiveRealResult {
  bool positive_real = false;
  bool unstable = false;        // a pole with Re lambda > sigma (then not PR)
  double min_eigenvalue = 0.0;  // min over the grid of lambda_min(G + G^H) on Re s = sigma
  double omega_at_min = 0.0;
  double min_normalized = 0.0;  // min over the grid of lambda_min(G + G^H) / |G|_F (decides PR)
  double omega_at_min_normalized = 0.0;
  double sigma = 0.0;           // the shift used
};

PositiveRealResult check_positive_real(const StateSpace& sys, const PositiveRealOptions& options = {});

// The linearised map from the modified input tau_hat_c to the mu-tip rate at the hanging equilibrium
// with winch angle phi (holding torque as the operating input), trolley and winch free:
//   u = u0 + J_rigid' dtau_hat_c          (f_hat = u = J_rigid' tau_hat_c, thesis (3.3)-(3.4))
//   y = J_rigid etadot + mu J_flex qbar_e_dot      (3.6), J_flex in the given form.
// compensate_gravity: u = J_rigid' tau_hat_c - G_r(q) instead, G_r = [0, -dV/dphi], i.e. the
// state-dependent gravity feedforward of (3.18) included in the plant (its winch row then has no
// potential stiffness, and the stiffness is no longer symmetric).
StateSpace mu_tip_linear_map(const CraneModel& model, double phi, double mu,
                             FlexJacobianForm form = FlexJacobianForm::kConsistent,
                             bool compensate_gravity = false);

struct MuScanPoint {
  double mu = 0.0;
  double min_eigenvalue = 0.0;  // min over hanging points and frequency of lambda_min(G + G^H)
  double min_normalized = 0.0;  // the same divided by |G|_F (what decides PR)
  double phi_at_min = 0.0, omega_at_min = 0.0;  // where min_normalized is
  bool positive_real = false;
};

struct MuAnalysis {
  std::vector<double> phis;       // hanging points scanned [rad]
  std::vector<MuScanPoint> scan;  // ascending mu
  double mu_max = 0.0;            // largest mu with PR at every hanging point (bisection refined)
  double mu_recommended = 0.0;    // mu_max minus the margin
  double margin = 0.0;
};

struct MuAnalysisOptions {
  int length_points = 5;       // hanging points over the hoist range [l_min, L]
  double min_length = -1.0;    // [m]; < 0: 0.2 L
  int mu_points = 41;          // scan over [0, 1]
  double margin = 0.05;        // mu_recommended = mu_max - margin (absolute)
  bool compensate_gravity = true;  // see mu_tip_linear_map (the plain plant is unstable)
  PositiveRealOptions pr;
};

MuAnalysis analyze_mu(const CraneModel& model, const MuAnalysisOptions& options = {});

}  // namespace cranelab

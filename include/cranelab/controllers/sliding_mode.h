// Adaptive sliding-mode-inspired control on the rigid cable (thesis Ch. 4) and the two
// experimental laws of Chapter 5:
//   (4.21)  q_a coordinates:   U = W a_hat - 1/2 (delta_theta |thetadot| + delta_phi |phidot|) s - K_d s
//   (4.43)  rho_a coordinates: the same in rho_a = J_ra0 q_a + [0, L], U = J_ra0' U_rho
//   (4.46)  boundary layer:    -K_d sat(s / epsilon) in place of -K_d s
//   (5.1)   U = -K_d s                      (no feedforward, no adaptation)
//   (5.2)   U = G_hat - K_d s               (gravity-only adaptation)
// with a_hat' = -Gamma W' s. docs/controllers/sliding_mode.md has the equations and the choices.
#pragma once

#include <memory>
#include <optional>

#include <Eigen/Core>

#include "cranelab/controller.h"
#include "cranelab/crane_params.h"
#include "cranelab/trajectory.h"

namespace cranelab {

enum class SlidingCoordinates { kQa, kRhoA };
// Which terms of the adaptive feedforward are applied.
enum class SlidingFeedforward {
  kFull,     // W a_hat - 1/2 (delta ...) s           (4.21), (4.43), (4.46)
  kGravity,  // G_hat only                              (5.2)
  kNone,     // nothing                                 (5.1)
};
// How the delta term weights the rates. The printed laws use delta_theta thetadot (signed), which
// does not bound s' Mdot_bar s / 2 when thetadot < 0; kAbsolute uses |thetadot| (docs, errata).
enum class DeltaRate { kAbsolute, kSigned };
enum class AdaptiveInit { kNominal, kZero };

using AdaptiveGain = Eigen::Matrix<double, 12, 12>;

struct SlidingModeConfig {
  SlidingCoordinates coordinates = SlidingCoordinates::kQa;
  SlidingFeedforward feedforward = SlidingFeedforward::kFull;
  Eigen::Vector2d lambda{16.0, 4.0};     // diag(lambda_1, lambda_2) [1/s], > 0
  double alpha = 4.0;                    // alpha_1 [m/(s rad)] (alpha_rho,1 in rho_a coordinates)
  Eigen::Matrix2d kd = 1e5 * Eigen::Matrix2d::Identity();  // K_d, symmetric > 0
  AdaptiveGain gamma = AdaptiveGain::Identity();            // Gamma, symmetric >= 0
  double epsilon = 0.0;                  // boundary-layer thickness; 0 = linear -K_d s (4.21)
  AdaptiveInit initial_estimate = AdaptiveInit::kNominal;
  DeltaRate delta_rate = DeltaRate::kAbsolute;
  // Unset: computed from the design model by compute_mass_bounds (analysis/mass_bounds.h).
  std::optional<double> delta_theta, delta_phi;  // [kg m^2/rad]-like units of dM_bar/dq
};

// Field meanings per coordinate system (the config is read in the law's own coordinates):
//   kQa:   lambda, alpha, kd, gamma, delta_* are lambda, alpha, K_d, Gamma, delta_theta/phi of
//          (4.6), (4.20), Theorem 5, (4.11)-(4.12); kd in [N s/m, N m s/rad] (diagonal entries).
//   kRhoA: they are lambda_rho, alpha_rho, K_d,rho, Gamma_rho, delta_theta,rho/phi,rho of (4.28),
//          (4.42), Theorem 7, (4.33)-(4.34); kd in [N s/m].
// Validation (std::invalid_argument naming the key): lambda > 0; alpha finite; kd symmetric
// positive definite (and diagonal when epsilon > 0, see the .md); gamma symmetric, positive
// definite for kFull (the storage needs Gamma^-1), positive semidefinite for kGravity/kNone;
// epsilon >= 0; delta_theta, delta_phi >= 0 when set.

// design: the rigid crane the law is built on (its modes are ignored). stretch maps rho_d to the
// desired actuated coordinates (kStatic uses design's cable stiffness; then design.modes > 0).
std::unique_ptr<Controller> make_sliding_mode_controller(const SlidingModeConfig& config,
                                                         const CraneParams& design,
                                                         QuinticTrajectory trajectory,
                                                         StretchModel stretch);

// ---- Building blocks, exposed for tests and analyses -------------------------------------------

// a = [m_bar(4), b_bar(4), c_bar(2), g_bar(2)] (after (4.9)), matrices vectorised row by row.
using AdaptiveVector = Eigen::Matrix<double, 12, 1>;
// W of Section 4.3.2 (W_rho of 4.4.3), 2 x 12.
using SlidingRegressor = Eigen::Matrix<double, 2, 12>;

// W = [acc_r' 0 0 vel' 0 0 rate_u 0 1 0; 0 0 acc_r' 0 0 vel' 0 rate_u 0 1], so that
// W a = M acc_r + B vel + C rate_u + G. q_a: (qdd_a,r, qd_a, thetadot); rho_a: (rhodd_a,r,
// rhod_a, thetadot).
SlidingRegressor sliding_regressor(const Eigen::Vector2d& acc_r, const Eigen::Vector2d& vel,
                                   double rate_u);

// The true parameter vector of the design model at the measurement (q, qdot) (entries 0..2):
//   kQa:   a     = [vec M_bar, vec B_bar, C_bar, G_bar]                                (4.4)
//   kRhoA: a_rho = [vec J^-T M_bar J^-1, vec J^-T B_bar J^-1, J^-T C_bar, J^-T G_bar]   (4.26)
// with J = J_ra0 = diag(1, -r).
AdaptiveVector sliding_parameter_vector(const CraneParams& design, SlidingCoordinates coordinates,
                                        const Eigen::Vector3d& q, const Eigen::Vector3d& qdot);

// The diagonal of T with a_rho = T a: entry (i, j) of a 2 x 2 block scales by p_i p_j and entry
// i of a column by p_i, p = diag(J_ra0^-1) = [1, -1/r].
AdaptiveVector rho_parameter_map(double winch_radius);

// J_ra0 = J_ra(theta = 0) = diag(1, -r) of Section 4.4.1.
inline Eigen::Matrix2d actuated_payload_jacobian(double winch_radius) {
  return Eigen::Vector2d(1.0, -winch_radius).asDiagonal();
}

// The deltas a law built from (config, design) uses: config's if set, else compute_mass_bounds'
// delta_theta/delta_phi (kQa) or delta_theta_rho/delta_phi_rho (kRhoA). Zero for kGravity and
// kNone, which have no delta term. [0] = delta_theta, [1] = delta_phi.
Eigen::Vector2d resolved_sliding_deltas(const SlidingModeConfig& config, const CraneParams& design);

}  // namespace cranelab

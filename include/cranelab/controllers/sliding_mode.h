// Adaptive sliding-mode-inspired control on the rigid cable (thesis Ch. 4) and the two
// experimental laws of Chapter 5:
//   (4.21)  q_a coordinates:   U = W a_hat - 1/2 (delta_theta |thetadot| + delta_phi |phidot|) s - K_d s
//   (4.43)  rho_a coordinates: the same in rho_a = J_ra0 q_a + [0, L], U = J_ra0' U_rho
//   (4.46)  boundary layer:    -K_d sat(s / epsilon) in place of -K_d s
//   (5.1)   U = -K_d s                      (no feedforward, no adaptation)
//   (5.2)   U = G_hat - K_d s               (gravity-only adaptation)
// with a_hat' = -Gamma W' s. docs/controllers.md has the equations and the choices.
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

// design: the rigid crane the law is built on (its modes are ignored). stretch maps rho_d to the
// desired actuated coordinates (kStatic uses design's cable stiffness; then design.modes > 0).
std::unique_ptr<Controller> make_sliding_mode_controller(const SlidingModeConfig& config,
                                                         const CraneParams& design,
                                                         QuinticTrajectory trajectory,
                                                         StretchModel stretch);

}  // namespace cranelab

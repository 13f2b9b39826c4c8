// mu-tip passivity-based control, thesis (3.18), and the PD baselines of Fig. 3.6.
//
// Config structs are filled by the scenario loader (src/scenario.cpp); the laws, their derivation
// and the thesis errata are in docs/controllers/mu_tip.md. Building blocks: payload_jacobians.h
// ((3.1), (3.2), (3.6)) and massive_payload.h ((3.3), (3.4)).
//
// mu-tip law (3.18), controller state z = rho_tilde_mu = rho_mu - rho_mu,d (2, [m]):
//   zdot        = rhodot_mu - rhodot_mu,d       (3.6) at the measured and the desired coordinates
//   z(t0)       = rho(t0) - rho_d(t0)           (payload position of the design model)
//   rhodot_r    = rhodot_d - Lambda z,   rhoddot_r = rhoddot_d - Lambda zdot
//   s_mu        = zdot + Lambda z
//   tau_hat_c   = M_rhorho rhoddot_r - C_rho rhodot_r - G_rho - K_d s_mu,   u = J_rigid' tau_hat_c
// Desired coordinates (DesiredMap): x_a,d, phi_d, theta_d = 0, q_e,d = static stretch at l_d.
#pragma once

#include <memory>
#include <string_view>

#include <Eigen/Core>

#include "cranelab/controller.h"
#include "cranelab/controllers/payload_jacobians.h"
#include "cranelab/crane_params.h"
#include "cranelab/trajectory.h"

namespace cranelab {

// FlexJacobianForm (kConsistent, kPrinted) is defined in payload_jacobians.h with the Jacobians.

struct MuTipConfig {
  double mu = 0.95;                                           // [0, 1)
  Eigen::Matrix2d lambda = Eigen::Matrix2d::Identity();       // Lambda [1/s], symmetric > 0
  Eigen::Matrix2d kd = 1e4 * Eigen::Matrix2d::Identity();     // K_d [N s/m], symmetric > 0
  FlexJacobianForm jacobian = FlexJacobianForm::kConsistent;
};

// PD on the true payload position and velocity with one of three feedforwards (Fig. 3.6):
//   tau_c = tau_ff - K_d (rhodot_tilde + Lambda rho_tilde),
//   PD1: tau_ff = (3.8) with rho_r;  PD2: (3.8) with rho_r -> rho_d;  PD3: -G_rho (gravity only).
enum class PdFeedforward { kReference, kDesired, kGravity };

struct PdConfig {
  PdFeedforward feedforward = PdFeedforward::kReference;
  Eigen::Matrix2d lambda = Eigen::Matrix2d::Identity();       // [1/s], symmetric > 0
  Eigen::Matrix2d kd = 1e2 * Eigen::Matrix2d::Identity();     // [N s/m], symmetric > 0
};

// design: the crane the law is built on (N = plant modes for mu-tip; the desired axial
// coordinates come from desired, which must use StretchModel::kStatic when design.modes > 0).
// Throws std::invalid_argument naming the offending field.
std::unique_ptr<Controller> make_mu_tip_controller(const MuTipConfig& config,
                                                   const CraneParams& design,
                                                   QuinticTrajectory trajectory,
                                                   StretchModel stretch);
std::unique_ptr<Controller> make_pd_controller(const PdConfig& config, const CraneParams& design,
                                               QuinticTrajectory trajectory, StretchModel stretch);

// Throw std::invalid_argument naming the key ("mu", "lambda", "kd"), its value and what is allowed.
void validate(const MuTipConfig& config);
void validate(const PdConfig& config);
// Throws std::invalid_argument unless m is finite, symmetric (to 1e-12 relative) and positive
// definite; the message names law and key.
void require_symmetric_positive_definite(const Eigen::Matrix2d& m, std::string_view law,
                                         std::string_view key);

}  // namespace cranelab

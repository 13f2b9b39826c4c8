// mu-tip passivity-based control, thesis (3.18), and the PD baselines of Fig. 3.6.
//
// Config structs are filled by the scenario loader (src/scenario.cpp); the laws are documented in
// docs/controllers.md.
#pragma once

#include <memory>

#include <Eigen/Core>

#include "cranelab/controller.h"
#include "cranelab/crane_params.h"
#include "cranelab/trajectory.h"

namespace cranelab {

// Form of J_flex in the mu-tip rate (3.6). The printed J_flex has r phi / mu in its first column,
// which makes the two lines of (3.6) disagree and mu = 0 not collocated (docs/model.md, errata);
// kConsistent is J_flex|mu=1 in both lines.
enum class FlexJacobianForm { kConsistent, kPrinted };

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

}  // namespace cranelab

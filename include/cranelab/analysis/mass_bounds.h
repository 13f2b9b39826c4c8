// Bounds on M_bar of (4.4) and on its derivatives over the rigid crane's range (thesis Section
// 4.2.3, Fig. 4.1; Section 4.5, Fig. 4.3): the delta constants of the adaptive laws (4.21), (4.43).
#pragma once

#include <Eigen/Core>

#include "cranelab/crane_params.h"

namespace cranelab {

struct MassBoundsOptions {
  int theta_points = 181;  // grid over (-pi/2, pi/2), open ends
  int phi_points = 101;    // grid over (0, L/r)
  bool refine = true;      // refine each extremum beyond the grid
};

struct ExtremeEigenvalue {
  double value = 0.0;   // the extreme eigenvalue
  double theta = 0.0;   // where [rad]
  double phi = 0.0;     // [rad]
};

struct MassBounds {
  ExtremeEigenvalue min_eig_mbar;                       // min over the range of lambda_min(M_bar)
  ExtremeEigenvalue max_eig_dmbar_dtheta, min_eig_dmbar_dtheta;
  ExtremeEigenvalue max_eig_dmbar_dphi, min_eig_dmbar_dphi;
  ExtremeEigenvalue max_eig_dmrho_dtheta, min_eig_dmrho_dtheta;  // M_bar_rhorho = J^-T M_bar J^-1
  ExtremeEigenvalue max_eig_dmrho_dphi, min_eig_dmrho_dphi;
  // The constants the passivity proofs need: delta >= the largest |eigenvalue| of the derivative.
  double delta_theta = 0.0, delta_phi = 0.0, delta_theta_rho = 0.0, delta_phi_rho = 0.0;
};

MassBounds compute_mass_bounds(const CraneParams& params, const MassBoundsOptions& options = {});

}  // namespace cranelab

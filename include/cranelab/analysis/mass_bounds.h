// Bounds on M_bar of (4.4) and on its derivatives over the rigid crane's range (thesis Section
// 4.2.3, Fig. 4.1; Section 4.5, Fig. 4.3): the delta constants of the adaptive laws (4.21), (4.43).
//
// Range: -pi/2 < theta < pi/2, 0 < phi < L/r (free length 0 < l <= L). The grid is the interior
// of a uniform partition, theta_i = -pi/2 + pi (i + 1) / (theta_points + 1), i = 0..theta_points-1,
// and likewise for phi on (0, L/r). With refine, each extremum found on the grid (the best few
// discrete local extrema) is polished by a projected compass search on the closed box, so an
// extremum on the boundary of the open range is reported as the supremum (the formulas below are
// continuous up to l = 0). docs/analysis.md has the derivation.
#pragma once

#include <Eigen/Core>

#include "cranelab/crane_params.h"

namespace cranelab {

struct MassBoundsOptions {
  int theta_points = 181;  // grid over (-pi/2, pi/2), open ends; >= 3
  int phi_points = 101;    // grid over (0, L/r), open ends; >= 3
  bool refine = true;      // refine each extremum beyond the grid

  // Throws std::invalid_argument naming the field, its value and the allowed range.
  void validate() const;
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
  // Number of (M_bar, derivative) evaluations spent, grid plus refinement.
  long evaluations = 0;
};

MassBounds compute_mass_bounds(const CraneParams& params, const MassBoundsOptions& options = {});

// M_bar of (4.4) and its partial derivatives at (phi, theta), closed form in l = L - r phi:
//   M_bar = [[M11 - c^2 m2e, r s A], [r s A, M22]],  m2e = (m2 + mu l/2)^2 / (m2 + mu l/3),
//   dM/dtheta = [[2 s c m2e, r c A], [r c A, 0]],
//   dM/dphi   = [[2 r c^2 (m2 + mu l/2)(mu m2/3 + mu^2 l/12) / (m2 + mu l/3)^2, -r^2 s mu], [., 0]],
// with A = m2 + mu l, mu = rho_c pi r_c^2. Valid on the closed range, including l = 0.
struct MassMatrixDerivatives {
  Eigen::Matrix2d m_bar;
  Eigen::Matrix2d d_theta;  // dM_bar/dtheta
  Eigen::Matrix2d d_phi;    // dM_bar/dphi
};
MassMatrixDerivatives mass_matrix_derivatives(const CraneParams& params, double phi, double theta);

// M_rhorho = J_ra0^-T m J_ra0^-1 with J_ra0 = diag(1, -r) (thesis (4.26)); also maps derivatives,
// J_ra0 being constant.
Eigen::Matrix2d to_rho_coordinates(const Eigen::Matrix2d& m, double winch_radius);

// Eigenvalues (ascending) of the four derivatives and lambda_min(M_bar) at one point.
struct MassBoundsPoint {
  double min_eig_mbar = 0.0;
  Eigen::Vector2d eig_dmbar_dtheta, eig_dmbar_dphi, eig_dmrho_dtheta, eig_dmrho_dphi;
};
MassBoundsPoint mass_bounds_at(const CraneParams& params, double phi, double theta);

// The grid compute_mass_bounds uses (interior points of a uniform partition).
Eigen::VectorXd mass_bounds_theta_grid(const MassBoundsOptions& options);
Eigen::VectorXd mass_bounds_phi_grid(const CraneParams& params, const MassBoundsOptions& options);

}  // namespace cranelab

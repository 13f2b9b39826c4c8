// Physical parameters of the 2 DOF tower crane with a flexible hoist cable (thesis Section 2.2).
//
// Defaults are the Section 3.4 numerical example. One field table (plant_scalar_fields()) drives
// loading from scenario files, printing into summaries and validation, so the three never drift.
#pragma once

#include <span>
#include <string_view>

#include <Eigen/Core>

#include "cranelab/ritz_basis.h"

namespace cranelab {

struct CraneParams {
  double trolley_mass = 5.0;            // m1 [kg]
  double payload_mass = 500.0;          // m2 [kg]
  double winch_mass = 20.0;             // mw [kg]; drum inertia is mw r^2 / 2
  double winch_radius = 0.1;            // r [m]
  double winch_inertia = 0.0;           // J_m [kg m^2]: motor rotor and gearbox inertia reflected
                                        // to the drum axis, added to the disc's mw r^2 / 2
  double cable_youngs_modulus = 20e9;   // E [Pa]
  double cable_density = 1000.0;        // rho_c [kg/m^3]; 0 (massless cable) only with modes = 0
  double cable_radius = 0.002;          // r_c [m]; A = pi r_c^2
  double nominal_length = 5.0;          // L [m]: free cable length at phi = 0 (all cable unwound)
  double gravity = 9.81;                // g [m/s^2]
  double sway_damping = 1e-12;          // c_theta [N m s/rad], >= 0
  int modes = 2;                        // N, number of axial Ritz modes (limits: see basis)

  // The Ritz basis of the axial displacement (ritz_basis.h): the thesis' sines (2.1), N <=
  // kMaxSineModes, or the orthonormalised sines, N <= kMaxModes: the same subspace in
  // well-conditioned coordinates q_e.
  RitzBasisKind basis = RitzBasisKind::kSine;

  // D_ee [N s/m], N x N. Empty means zero unless cable_damping_ratio is set.
  Eigen::MatrixXd cable_damping;
  // Modal damping ratio zeta in [0, 1); < 0 means unset. Replaces cable_damping (see
  // CraneModel::modal_damping_matrix for its definition).
  double cable_damping_ratio = -1.0;
  // Free length l [m] at which cable_damping_ratio is met (the modes and D_ee depend on l);
  // <= 0 means nominal_length. Must not exceed nominal_length.
  double cable_damping_length = -1.0;
  // Accept a D_ee whose symmetric part is not positive semidefinite (it can feed energy into the
  // cable). Off by default; on, the first such model of the process warns (on stderr).
  bool allow_indefinite_damping = false;

  double cable_area() const;          // A = pi r_c^2 [m^2]
  double cable_mass_per_length() const;  // rho_c A [kg/m]

  // Throws std::invalid_argument naming the field, its value and the allowed range.
  void validate() const;
};

// The sines of (2.1) on [0, 1] grow nearly linearly dependent with N (cond(Lambda_22) ~ 1.8e9 at
// N = 8, 1.3e15 at N = 12), and M stops being numerically positive definite from N = 10
// (tests/test_lagrangian.cpp). Eight modes already converge the axial frequencies to ~1e-11.
inline constexpr int kMaxSineModes = 8;
// The orthonormal basis is computed in quadruple precision, which keeps ~2e-13 of the matrices at
// N = 16 (cond(Lambda_22) = 1.1e21) and would keep 2e-7 at N = 20 (ritz_basis.h).
inline constexpr int kMaxModes = 16;

// "sine", "orthonormal"; throws std::invalid_argument naming the allowed values otherwise.
RitzBasisKind parse_ritz_basis_kind(std::string_view name);
std::string_view to_string(RitzBasisKind kind);

// A scalar plant field: scenario key, unit, valid range, and where it lives in CraneParams.
struct ScalarField {
  std::string_view key;
  std::string_view unit;
  std::string_view symbol;
  double CraneParams::*member;
  double min;             // inclusive lower bound
  double max;             // upper bound
  bool min_exclusive;     // true: value must be > min
  std::string_view description;
};

std::span<const ScalarField> plant_scalar_fields();

// Smallest eigenvalue of (a + a^T)/2; 0 for an empty matrix.
double min_symmetric_eigenvalue(const Eigen::MatrixXd& a);

}  // namespace cranelab

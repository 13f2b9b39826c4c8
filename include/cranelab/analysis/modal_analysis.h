// Modes of a linear model x' = A x (natural frequencies, damping ratios, mode shapes), and the exact
// axial frequencies of the continuum fixed bar with a tip mass they are compared with
// (docs/analysis.md, `cranelab analyze modes`).
#pragma once

#include <complex>
#include <vector>

#include <Eigen/Core>

#include "cranelab/analysis/linearize.h"
#include "cranelab/crane_params.h"

namespace cranelab {

struct Mode {
  std::complex<double> eigenvalue;  // the one with Im >= 0
  double frequency_rad_s = 0.0;     // |lambda|, the undamped natural frequency
  double damping_ratio = 0.0;       // -Re(lambda) / |lambda|
  Eigen::VectorXcd shape;           // position part of the eigenvector, largest entry = 1
};

struct ModalResult {
  std::vector<Mode> modes;         // complex pairs, ascending frequency
  std::vector<double> real_poles;  // nonzero real eigenvalues [1/s], ascending
  int zero_eigenvalues = 0;        // |lambda| < zero_tolerance (rigid-body motion)
};

// zero_tolerance: eigenvalues smaller in magnitude count as rigid-body (0 = 1e-9 * max |lambda|,
// rounding of the eigen-solver on A being ~eps |A|).
ModalResult modal_analysis(const LinearModel& model, double zero_tolerance = 0.0);

// The first `count` axial frequencies [rad/s] of a fixed-free bar of length l, axial stiffness EA,
// mass per length rho_c A, with tip mass m2: beta tan(beta) = rho_c A l / m2, omega = beta c / l,
// c = sqrt(E / rho_c). Roots by bisection-safeguarded Newton in ((k-1) pi, (k-1/2) pi).
std::vector<double> axial_continuum_frequencies(const CraneParams& params, double free_length,
                                                int count);

}  // namespace cranelab

#include "cranelab/ritz_basis.h"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace cranelab {

void gauss_legendre_unit(int n, Eigen::VectorXd& nodes, Eigen::VectorXd& weights) {
  if (n < 1) throw std::invalid_argument("gauss_legendre_unit: n must be >= 1");
  nodes.resize(n);
  weights.resize(n);
  for (int i = 0; i < n; ++i) {
    // Tricomi's initial guess, then Newton on P_n.
    double z = std::cos(std::numbers::pi * (i + 0.75) / (n + 0.5));
    double dp = 1.0;
    for (int iter = 0; iter < 100; ++iter) {
      double p0 = 1.0, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) p0 = 1.0;
      dp = n * (z * p1 - p0) / (z * z - 1.0);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-16) break;
    }
    // Recompute the derivative at the converged node for the weight.
    double p0 = 1.0, p1 = z;
    for (int k = 2; k <= n; ++k) {
      const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    dp = (n == 1) ? 1.0 : n * (z * p1 - p0) / (z * z - 1.0);
    nodes(i) = 0.5 * (1.0 - z);
    weights(i) = 1.0 / ((1.0 - z * z) * dp * dp);  // (2/((1-z^2)P'^2)) * 1/2 for [0, 1]
  }
}

RitzBasis::RitzBasis(int modes) : modes_(modes) {
  if (modes < 0) throw std::invalid_argument("RitzBasis: modes must be >= 0");
  const int n = modes;
  lambda1_ = Eigen::RowVectorXd::Zero(n);
  lambda2_ = Eigen::RowVectorXd::Zero(n);
  lambda21_ = Eigen::RowVectorXd::Zero(n);
  lambda11_ = Eigen::MatrixXd::Zero(n, n);
  lambda12_ = Eigen::MatrixXd::Zero(n, n);
  lambda22_ = Eigen::MatrixXd::Zero(n, n);
  lambda33_ = Eigen::MatrixXd::Zero(n, n);
  psi_tip_.resize(n);
  dpsi_root_.resize(n);
  for (int k = 0; k < n; ++k) {
    psi_tip_(k) = std::sin((k + 1) * std::numbers::pi / 2.0);
    dpsi_root_(k) = (k + 1) * std::numbers::pi / 2.0;
  }
  // Snap the tip values to exact 0, +-1 (sin(k pi/2) leaves ~1e-16 residue).
  psi_tip_ = psi_tip_.array().round();
  if (n == 0) return;

  // Integrands are trigonometric polynomials of frequency <= N pi times polynomials of degree <= 2
  // on [0, 1]; 2N + 32 Gauss points integrate them to round-off (checked against closed forms).
  Eigen::VectorXd xs, ws;
  gauss_legendre_unit(2 * n + 32, xs, ws);
  Eigen::RowVectorXd psi(n), dpsi(n);
  for (int i = 0; i < xs.size(); ++i) {
    const double xi = xs(i), w = ws(i);
    shape(xi, psi);
    shape_derivative(xi, dpsi);
    const Eigen::RowVectorXd phi = (1.0 - xi) * dpsi;
    lambda1_ += w * phi;
    lambda2_ += w * psi;
    lambda21_ += w * xi * psi;
    lambda11_ += w * phi.transpose() * phi;
    lambda12_ += w * phi.transpose() * psi;
    lambda22_ += w * psi.transpose() * psi;
    lambda33_ += w * dpsi.transpose() * dpsi;
  }
  // Symmetric by definition; remove round-off asymmetry.
  lambda11_ = 0.5 * (lambda11_ + lambda11_.transpose()).eval();
  lambda22_ = 0.5 * (lambda22_ + lambda22_.transpose()).eval();
  lambda33_ = 0.5 * (lambda33_ + lambda33_.transpose()).eval();
}

void RitzBasis::shape(double xi, Eigen::Ref<Eigen::RowVectorXd> psi) const {
  for (int k = 0; k < modes_; ++k) psi(k) = std::sin((k + 1) * std::numbers::pi * xi / 2.0);
}

void RitzBasis::shape_derivative(double xi, Eigen::Ref<Eigen::RowVectorXd> dpsi) const {
  for (int k = 0; k < modes_; ++k) {
    const double a = (k + 1) * std::numbers::pi / 2.0;
    dpsi(k) = a * std::cos(a * xi);
  }
}

}  // namespace cranelab

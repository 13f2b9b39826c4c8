// The length-dependent sine basis of thesis (2.1) and its constant Lambda matrices (Section 2.4.1).
//
//   Psi_k(x_hat, l) = sin(k pi x_hat / (2 l)),   k = 1..N,   x_hat in [0, l],  xi = x_hat / l.
//
// The basis is differentiated along a material element of the cable (material coordinate x fixed,
// x_hat = x - r phi), as the thesis' formula dPsi/dt = -r phidot dPsi/dl says:
//   Phi(x_hat, l) := dPsi/dl |_x = psi'(xi) (1 - xi) / l.
// With that reading every matrix below is independent of l, and Lambda_1 = Lambda_2
// (integrate (1 - xi) psi'(xi) by parts), which tests check.
//
//   Lambda_1  = int_0^l Phi dx_hat            = int_0^1 (1-xi) psi' dxi            (1 x N)
//   Lambda_2  = 1/l int_0^l Psi dx_hat        = int_0^1 psi dxi                    (1 x N)
//   Lambda_11 = l int_0^l Phi^T Phi dx_hat    = int_0^1 (1-xi)^2 psi'^T psi' dxi   (N x N, sym)
//   Lambda_12 = int_0^l Phi^T Psi dx_hat      = int_0^1 (1-xi) psi'^T psi dxi      (N x N)
//   Lambda_21 = 1/l^2 int_0^l Psi x_hat dx_hat = int_0^1 xi psi dxi                (1 x N)
//   Lambda_22 = 1/l int_0^l Psi^T Psi dx_hat  = int_0^1 psi^T psi dxi              (N x N, sym)
//   Lambda_33 = l int_0^l Psi'^T Psi' dx_hat  = int_0^1 psi'^T psi' dxi            (N x N, sym)
//   Psi_l     = Psi(l, l) = [1 0 -1 0 1 ...]                                       (1 x N)
#pragma once

#include <Eigen/Core>

namespace cranelab {

class RitzBasis {
 public:
  explicit RitzBasis(int modes);

  int modes() const { return modes_; }

  // psi_k(xi) = sin(k pi xi / 2) and its xi-derivative, for xi in [0, 1].
  void shape(double xi, Eigen::Ref<Eigen::RowVectorXd> psi) const;
  void shape_derivative(double xi, Eigen::Ref<Eigen::RowVectorXd> dpsi) const;

  const Eigen::RowVectorXd& lambda1() const { return lambda1_; }
  const Eigen::RowVectorXd& lambda2() const { return lambda2_; }
  const Eigen::MatrixXd& lambda11() const { return lambda11_; }
  const Eigen::MatrixXd& lambda12() const { return lambda12_; }
  const Eigen::RowVectorXd& lambda21() const { return lambda21_; }
  const Eigen::MatrixXd& lambda22() const { return lambda22_; }
  const Eigen::MatrixXd& lambda33() const { return lambda33_; }
  const Eigen::RowVectorXd& psi_tip() const { return psi_tip_; }      // Psi_l
  const Eigen::RowVectorXd& dpsi_root() const { return dpsi_root_; }  // psi'(0) = k pi / 2

 private:
  int modes_;
  Eigen::RowVectorXd lambda1_, lambda2_, lambda21_, psi_tip_, dpsi_root_;
  Eigen::MatrixXd lambda11_, lambda12_, lambda22_, lambda33_;
};

// Gauss-Legendre nodes and weights on [0, 1] (Newton on the Legendre recurrence).
void gauss_legendre_unit(int n, Eigen::VectorXd& nodes, Eigen::VectorXd& weights);

}  // namespace cranelab

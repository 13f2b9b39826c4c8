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
//
// The sines grow nearly linearly dependent with N (cond Lambda_22 = 1.8e9 at N = 8, 1.3e15 at
// N = 12, 1.1e21 at N = 16): each family, odd k and even k, is complete on [0, 1] by itself. The
// orthonormal basis spans the same Ritz subspace (so the same dynamics, in other coordinates):
//   psi~(xi) = psi(xi) T,  T upper triangular with positive diagonal,  T' Lambda_22 T = I,
// the Gram-Schmidt orthonormalisation of the sines in the order k = 1..N (so the first m
// functions are those of N = m, and Lambda~(m) is the leading block of Lambda~(N)). T and every
// Lambda~ = T' Lambda T are computed in quadruple precision (GCC's __float128) from the sines'
// matrices, themselves by Gauss-Legendre in quadruple precision, then rounded: at N = 16 the
// cancellation costs cond(Lambda_22) x 2e-34 ~ 2e-13 of the result. Matrices are cached per N.
#pragma once

#include <memory>

#include <Eigen/Core>

namespace cranelab {

enum class RitzBasisKind {
  kSine,         // thesis (2.1), N <= kMaxSineModes
  kOrthonormal,  // the same subspace, orthonormal in L2(0, 1), N <= kMaxModes
};

class RitzBasis {
 public:
  explicit RitzBasis(int modes, RitzBasisKind kind = RitzBasisKind::kSine);

  int modes() const { return modes_; }
  RitzBasisKind kind() const { return kind_; }

  // The basis functions at xi in [0, 1] and their xi-derivatives: psi_k(xi) = sin(k pi xi / 2)
  // for the sines; psi(xi) T for the orthonormal basis (evaluated in quadruple precision, ~20 us
  // per call at N = 16: for checks and plots, not for inner loops).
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

  struct Orthonormalisation;  // T in quadruple precision (ritz_basis.cpp)

 private:
  int modes_;
  RitzBasisKind kind_;
  std::shared_ptr<const Orthonormalisation> transform_;  // null for the sines
  Eigen::RowVectorXd lambda1_, lambda2_, lambda21_, psi_tip_, dpsi_root_;
  Eigen::MatrixXd lambda11_, lambda12_, lambda22_, lambda33_;
};

// Gauss-Legendre nodes and weights on [0, 1] (Newton on the Legendre recurrence).
void gauss_legendre_unit(int n, Eigen::VectorXd& nodes, Eigen::VectorXd& weights);

}  // namespace cranelab

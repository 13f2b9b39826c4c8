#include "cranelab/ritz_basis.h"

#include <quadmath.h>

#include <cmath>
#include <map>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <vector>

namespace cranelab {

using Quad = __float128;

// T (column-major, N x N) and the Lambda~ matrices, computed once per N.
struct RitzBasis::Orthonormalisation {
  int n = 0;
  std::vector<Quad> t;  // t[i + n j] = T_ij, zero below the diagonal
  Eigen::RowVectorXd lambda1, lambda2, lambda21, psi_tip, dpsi_root;
  Eigen::MatrixXd lambda11, lambda12, lambda22, lambda33;
};

namespace {

const Quad kQuadPi = 4 * atanq(Quad(1));

// Gauss-Legendre nodes and weights on [0, 1] in quadruple precision (Newton on the Legendre
// recurrence from the double-precision nodes).
void gauss_legendre_unit_quad(int n, std::vector<Quad>& nodes, std::vector<Quad>& weights) {
  Eigen::VectorXd x, w;
  gauss_legendre_unit(n, x, w);
  nodes.resize(n);
  weights.resize(n);
  for (int i = 0; i < n; ++i) {
    Quad z = 1 - 2 * static_cast<Quad>(x(i));  // back to [-1, 1]
    Quad dp = 1;
    for (int iter = 0; iter < 20; ++iter) {
      Quad p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const Quad p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) p0 = 1;
      dp = n == 1 ? Quad(1) : n * (z * p1 - p0) / (z * z - 1);
      const Quad dz = p1 / dp;
      z -= dz;
      if (fabsq(dz) < Quad(1e-33)) break;
    }
    Quad p0 = 1, p1 = z;
    for (int k = 2; k <= n; ++k) {
      const Quad p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    dp = n == 1 ? Quad(1) : n * (z * p1 - p0) / (z * z - 1);
    nodes[i] = (1 - z) / 2;
    weights[i] = 1 / ((1 - z * z) * dp * dp);
  }
}

// The sines' psi_k(xi) and psi'_k(xi) in quadruple precision.
void sines_quad(int n, Quad xi, std::vector<Quad>& psi, std::vector<Quad>& dpsi) {
  for (int k = 0; k < n; ++k) {
    const Quad a = (k + 1) * kQuadPi / 2;
    psi[k] = sinq(a * xi);
    dpsi[k] = a * cosq(a * xi);
  }
}

std::shared_ptr<const RitzBasis::Orthonormalisation> orthonormalise(int n) {
  using Mat = std::vector<Quad>;  // column-major n x n
  auto at = [n](Mat& m, int i, int j) -> Quad& { return m[i + n * j]; };
  Mat l11(n * n, 0), l12(n * n, 0), l22(n * n, 0), l33(n * n, 0);
  std::vector<Quad> l1(n, 0), l2(n, 0), l21(n, 0), tip(n), root(n);
  // Integrands: trigonometric polynomials of frequency <= N pi times polynomials of degree <= 2;
  // 2N + 48 points integrate them to quadruple-precision round-off.
  std::vector<Quad> xs, ws, psi(n), dpsi(n);
  gauss_legendre_unit_quad(2 * n + 48, xs, ws);
  for (std::size_t g = 0; g < xs.size(); ++g) {
    const Quad xi = xs[g], w = ws[g];
    sines_quad(n, xi, psi, dpsi);
    for (int i = 0; i < n; ++i) {
      const Quad phi_i = (1 - xi) * dpsi[i];
      l1[i] += w * phi_i;
      l2[i] += w * psi[i];
      l21[i] += w * xi * psi[i];
      for (int j = 0; j < n; ++j) {
        const Quad phi_j = (1 - xi) * dpsi[j];
        at(l11, i, j) += w * phi_i * phi_j;
        at(l12, i, j) += w * phi_i * psi[j];
        at(l22, i, j) += w * psi[i] * psi[j];
        at(l33, i, j) += w * dpsi[i] * dpsi[j];
      }
    }
  }
  for (int k = 0; k < n; ++k) {
    tip[k] = (k % 4 == 0) ? 1 : (k % 4 == 2) ? -1 : 0;  // sin((k + 1) pi / 2) exactly
    root[k] = (k + 1) * kQuadPi / 2;
  }
  // Lambda_22 = R R' (Cholesky, R lower), T = R'^-1 (upper): T' Lambda_22 T = I.
  Mat r(n * n, 0);
  for (int j = 0; j < n; ++j) {
    Quad d = at(l22, j, j);
    for (int k = 0; k < j; ++k) d -= at(r, j, k) * at(r, j, k);
    if (!(d > 0)) {
      throw std::runtime_error(
          "RitzBasis: Lambda_22 is not positive definite in quadruple "
          "precision (too many modes)");
    }
    at(r, j, j) = sqrtq(d);
    for (int i = j + 1; i < n; ++i) {
      Quad v = at(l22, i, j);
      for (int k = 0; k < j; ++k) v -= at(r, i, k) * at(r, j, k);
      at(r, i, j) = v / at(r, j, j);
    }
  }
  auto out = std::make_shared<RitzBasis::Orthonormalisation>();
  out->n = n;
  Mat& t = out->t;
  t.assign(n * n, 0);
  for (int c = 0; c < n; ++c) {  // column c of T solves R' t_c = e_c (back substitution)
    for (int i = n - 1; i >= 0; --i) {
      Quad v = i == c ? 1 : 0;
      for (int k = i + 1; k < n; ++k) v -= at(r, k, i) * at(t, k, c);
      at(t, i, c) = v / at(r, i, i);
    }
  }
  auto row = [&](const std::vector<Quad>& v) {  // v T
    Eigen::RowVectorXd o(n);
    for (int j = 0; j < n; ++j) {
      Quad sum = 0;
      for (int i = 0; i <= j; ++i) sum += v[i] * at(t, i, j);
      o(j) = static_cast<double>(sum);
    }
    return o;
  };
  auto congruence = [&](Mat& a) {  // T' a T
    Mat at_(n * n, 0);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        Quad sum = 0;
        for (int k = 0; k <= j; ++k) sum += at(a, i, k) * at(t, k, j);
        at_[i + n * j] = sum;
      }
    Eigen::MatrixXd o(n, n);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        Quad sum = 0;
        for (int k = 0; k <= i; ++k) sum += at(t, k, i) * at_[k + n * j];
        o(i, j) = static_cast<double>(sum);
      }
    return o;
  };
  out->lambda1 = row(l1);
  out->lambda2 = row(l2);
  out->lambda21 = row(l21);
  out->psi_tip = row(tip);
  out->dpsi_root = row(root);
  out->lambda11 = congruence(l11);
  out->lambda12 = congruence(l12);
  out->lambda22 = congruence(l22);
  out->lambda33 = congruence(l33);
  return out;
}

// One computation per N for the process (sweeps build thousands of models).
std::shared_ptr<const RitzBasis::Orthonormalisation> cached_orthonormalisation(int n) {
  static std::mutex mutex;
  static std::map<int, std::shared_ptr<const RitzBasis::Orthonormalisation>> cache;
  const std::lock_guard<std::mutex> lock(mutex);
  auto& entry = cache[n];
  if (!entry) entry = orthonormalise(n);
  return entry;
}

}  // namespace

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

RitzBasis::RitzBasis(int modes, RitzBasisKind kind) : modes_(modes), kind_(kind) {
  if (modes < 0) throw std::invalid_argument("RitzBasis: modes must be >= 0");
  const int n = modes;
  if (kind == RitzBasisKind::kOrthonormal) {
    if (n > 0) {
      transform_ = cached_orthonormalisation(n);
      const Orthonormalisation& o = *transform_;
      lambda1_ = o.lambda1;
      lambda2_ = o.lambda2;
      lambda21_ = o.lambda21;
      psi_tip_ = o.psi_tip;
      dpsi_root_ = o.dpsi_root;
      lambda11_ = o.lambda11;
      lambda12_ = o.lambda12;
      lambda22_ = o.lambda22;
      lambda33_ = o.lambda33;
      // Symmetric by definition; remove round-off asymmetry.
      lambda11_ = 0.5 * (lambda11_ + lambda11_.transpose()).eval();
      lambda22_ = 0.5 * (lambda22_ + lambda22_.transpose()).eval();
      lambda33_ = 0.5 * (lambda33_ + lambda33_.transpose()).eval();
    } else {
      lambda1_ = lambda2_ = lambda21_ = psi_tip_ = dpsi_root_ = Eigen::RowVectorXd(0);
      lambda11_ = lambda12_ = lambda22_ = lambda33_ = Eigen::MatrixXd(0, 0);
    }
    return;
  }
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

namespace {

// psi(xi) T or psi'(xi) T in quadruple precision, rounded.
void transformed(const RitzBasis::Orthonormalisation& o, double xi, bool derivative,
                 Eigen::Ref<Eigen::RowVectorXd> out) {
  const int n = o.n;
  std::vector<Quad> psi(n), dpsi(n);
  sines_quad(n, xi, psi, dpsi);
  const std::vector<Quad>& v = derivative ? dpsi : psi;
  for (int j = 0; j < n; ++j) {
    Quad sum = 0;
    for (int i = 0; i <= j; ++i) sum += v[i] * o.t[i + n * j];
    out(j) = static_cast<double>(sum);
  }
}

}  // namespace

void RitzBasis::shape(double xi, Eigen::Ref<Eigen::RowVectorXd> psi) const {
  if (transform_) return transformed(*transform_, xi, false, psi);
  for (int k = 0; k < modes_; ++k) psi(k) = std::sin((k + 1) * std::numbers::pi * xi / 2.0);
}

void RitzBasis::shape_derivative(double xi, Eigen::Ref<Eigen::RowVectorXd> dpsi) const {
  if (transform_) return transformed(*transform_, xi, true, dpsi);
  for (int k = 0; k < modes_; ++k) {
    const double a = (k + 1) * std::numbers::pi / 2.0;
    dpsi(k) = a * std::cos(a * xi);
  }
}

}  // namespace cranelab

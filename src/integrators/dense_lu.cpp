#include "dense_lu.h"

#include <cassert>
#include <cmath>
#include <utility>

namespace cranelab {
namespace {

// Plain loops over column-major storage with leading dimension ld: at n ~ 20 the per-expression
// set-up of Eigen's vectorised segment operations (alignment peeling, a tail loop) costs more than
// the arithmetic. Returns the first zero pivot's column, or -1.
Eigen::Index factor_in_place(double* d, Eigen::Index n, Eigen::Index ld, int* pivots) {
  Eigen::Index first_zero_pivot = -1;
  for (Eigen::Index k = 0; k < n; ++k) {
    double* ck = d + k * ld;
    // The first entry of largest magnitude, as Eigen's maxCoeff (strict >, so NaN is never it).
    Eigen::Index p = k;
    double biggest = std::abs(ck[k]);
    for (Eigen::Index i = k + 1; i < n; ++i) {
      const double v = std::abs(ck[i]);
      if (v > biggest) {
        biggest = v;
        p = i;
      }
    }
    pivots[k] = static_cast<int>(p);
    if (biggest != 0.0) {
      if (p != k)
        for (Eigen::Index j = 0; j < n; ++j) std::swap(d[j * ld + k], d[j * ld + p]);
      const double pivot = ck[k];
      for (Eigen::Index i = k + 1; i < n; ++i) ck[i] /= pivot;
    } else if (first_zero_pivot < 0) {
      first_zero_pivot = k;
    }
    for (Eigen::Index j = k + 1; j < n; ++j) {
      double* cj = d + j * ld;
      const double u = cj[k];
      for (Eigen::Index i = k + 1; i < n; ++i) cj[i] -= u * ck[i];
    }
  }
  return first_zero_pivot;
}

void solve_with_factor(const double* d, Eigen::Index n, Eigen::Index ld, const int* pivots,
                       double* x) {
  for (Eigen::Index k = 0; k < n; ++k)
    if (pivots[k] != k) std::swap(x[k], x[pivots[k]]);
  for (Eigen::Index k = 0; k < n; ++k) {  // L y = P b, L unit lower triangular
    const double* ck = d + k * ld;
    const double xk = x[k];
    for (Eigen::Index i = k + 1; i < n; ++i) x[i] -= xk * ck[i];
  }
  for (Eigen::Index k = n - 1; k >= 0; --k) {  // U x = y
    const double* ck = d + k * ld;
    x[k] /= ck[k];
    const double xk = x[k];
    for (Eigen::Index i = 0; i < k; ++i) x[i] -= xk * ck[i];
  }
}

}  // namespace

Eigen::Index DenseLu::trailing_diagonal_block(const Eigen::Ref<const Eigen::MatrixXd>& a) const {
  const Eigen::Index n = a.rows();
  // The largest k whose trailing k x k block is diagonal with nonzero diagonal: grow it by the
  // row and column j = n - k - 1 while both vanish inside the block.
  Eigen::Index k = 0;
  while (k < n) {
    const Eigen::Index j = n - k - 1;
    if (!(a(j, j) != 0.0)) break;
    bool clear = true;
    for (Eigen::Index i = j + 1; i < n && clear; ++i) clear = a(i, j) == 0.0 && a(j, i) == 0.0;
    if (!clear) break;
    ++k;
  }
  // A 1 x 1 "block" is any matrix's last entry; two or more need exact zeros, i.e. structure.
  if (k < 2) return 0;
  // Partial pivoting with these states first would pivot on each d_i: |d_i| at least every entry
  // above it in its column (A_12's column; D itself has no other entries). Else: no block.
  const Eigen::Index m = n - k;
  for (Eigen::Index i = m; i < n; ++i) {
    const double di = std::abs(a(i, i));
    for (Eigen::Index r = 0; r < m; ++r)
      if (!(di >= std::abs(a(r, i)))) return 0;  // also for NaN
  }
  return k;
}

Eigen::Index DenseLu::factor(const Eigen::Ref<const Eigen::MatrixXd>& a) {
  assert(a.rows() == lu_.rows() && a.cols() == lu_.cols());
  const Eigen::Index n = lu_.rows();
  k_ = trailing_diagonal_block(a);
  if (k_ == 0) {
    lu_ = a;
    return factor_in_place(lu_.data(), n, n, pivots_.data());
  }
  const Eigen::Index m = n - k_, k = k_;
  for (Eigen::Index i = 0; i < k; ++i) d_inverse_[i] = 1.0 / a(m + i, m + i);
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index r = 0; r < m; ++r) a12_[i * m + r] = a(r, m + i);
  for (Eigen::Index j = 0; j < m; ++j)
    for (Eigen::Index i = 0; i < k; ++i) c_[j * k + i] = a(m + i, j) * d_inverse_[i];
  // S = A_11 - A_12 D^-1 A_21 in the leading m x m corner of lu_.
  double* s = lu_.data();
  for (Eigen::Index j = 0; j < m; ++j) {
    double* sj = s + j * n;
    for (Eigen::Index r = 0; r < m; ++r) sj[r] = a(r, j);
    for (Eigen::Index i = 0; i < k; ++i) {
      const double cij = c_[j * k + i];
      const double* a12i = a12_.data() + i * m;
      for (Eigen::Index r = 0; r < m; ++r) sj[r] -= a12i[r] * cij;
    }
  }
  for (Eigen::Index i = 0; i < k; ++i) pivots_(m + i) = static_cast<int>(m + i);
  return factor_in_place(s, m, n, pivots_.data());
}

void DenseLu::solve_in_place(Eigen::Ref<Eigen::VectorXd> b) const {
  assert(b.size() == lu_.rows());
  const Eigen::Index n = lu_.rows();
  double* x = b.data();
  if (k_ == 0) {
    solve_with_factor(lu_.data(), n, n, pivots_.data(), x);
    return;
  }
  const Eigen::Index m = n - k_, k = k_;
  double* t = x + m;  // b_2, then D^-1 b_2, then x_2
  for (Eigen::Index i = 0; i < k; ++i) t[i] *= d_inverse_[i];
  for (Eigen::Index i = 0; i < k; ++i) {  // b_1 - A_12 D^-1 b_2
    const double ti = t[i];
    const double* a12i = a12_.data() + i * m;
    for (Eigen::Index r = 0; r < m; ++r) x[r] -= a12i[r] * ti;
  }
  solve_with_factor(lu_.data(), m, n, pivots_.data(), x);  // x_1 = S^-1 (...)
  for (Eigen::Index j = 0; j < m; ++j) {                   // x_2 = D^-1 b_2 - D^-1 A_21 x_1
    const double xj = x[j];
    const double* cj = c_.data() + j * k;
    for (Eigen::Index i = 0; i < k; ++i) t[i] -= cj[i] * xj;
  }
}

}  // namespace cranelab

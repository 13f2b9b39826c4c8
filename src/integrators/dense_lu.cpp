#include "dense_lu.h"

#include <cassert>
#include <cmath>
#include <complex>
#include <type_traits>
#include <utility>

namespace cranelab {
namespace {

using Complex = std::complex<double>;

// Products and reciprocals in plain arithmetic (dense_lu.h: not std::complex's Annex G calls).
inline double mul(double a, double b) { return a * b; }
inline Complex mul(Complex a, Complex b) {
  return {a.real() * b.real() - a.imag() * b.imag(), a.real() * b.imag() + a.imag() * b.real()};
}
inline double reciprocal(double a) { return 1.0 / a; }
inline Complex reciprocal(Complex a) {
  const double m = a.real() * a.real() + a.imag() * a.imag();
  return {a.real() / m, -a.imag() / m};
}
// sum_i a_i b_i, in that order.
template <typename Scalar>
inline Scalar dot(const Scalar* a, const Scalar* b, Eigen::Index k) {
  Scalar sum(0);
  for (Eigen::Index i = 0; i < k; ++i) sum += mul(a[i], b[i]);
  return sum;
}
// sum_i a_i b_i, in that order, on split arrays (a_i = ar_i + i ai_i, b likewise): as dot() on
// interleaved ones.
Complex dot(Eigen::Index k, const double* ar, const double* ai, const double* br,
            const double* bi) {
  double sum_re = 0.0, sum_im = 0.0;
  for (Eigen::Index i = 0; i < k; ++i) {
    sum_re += ar[i] * br[i] - ai[i] * bi[i];
    sum_im += ar[i] * bi[i] + ai[i] * br[i];
  }
  return {sum_re, sum_im};
}

// t <- t d elementwise for i < k, on split arrays (complex t_i = tr_i + i ti_i, d likewise): as
// t[i] = mul(t[i], d[i]) on interleaved ones.
void multiply(Eigen::Index k, const double* __restrict dr, const double* __restrict di,
              double* __restrict tr, double* __restrict ti) {
  for (Eigen::Index i = 0; i < k; ++i) {
    const double a = tr[i], b = ti[i];
    tr[i] = a * dr[i] - b * di[i];
    ti[i] = a * di[i] + b * dr[i];
  }
}

// t -= c x for i < k, on split arrays (complex c_i = cr_i + i ci_i, x = xr + i xi): as
// t[i] -= mul(c[i], x) on interleaved ones. Separate restrict-qualified arrays: GCC vectorises it.
void subtract_product(Eigen::Index k, const double* __restrict cr, const double* __restrict ci,
                      double xr, double xi, double* __restrict tr, double* __restrict ti) {
  for (Eigen::Index i = 0; i < k; ++i) {
    tr[i] -= cr[i] * xr - ci[i] * xi;
    ti[i] -= cr[i] * xi + ci[i] * xr;
  }
}

// What pivoting compares: |a|, or for complex a the squared modulus, which orders as the modulus.
inline double magnitude(double a) { return std::abs(a); }
inline double magnitude(Complex a) { return a.real() * a.real() + a.imag() * a.imag(); }

// Plain loops over column-major storage with leading dimension ld: at n ~ 20 the per-expression
// set-up of Eigen's vectorised segment operations (alignment peeling, a tail loop) costs more than
// the arithmetic. Returns the first zero pivot's column, or -1.
// (The real division by the pivot is kept: Eigen divides, and the factors are Eigen's to the bit.)
template <typename Scalar, typename Size>
Eigen::Index factor_in_place(Scalar* d, Size n, Eigen::Index ld, int* pivots) {
  Eigen::Index first_zero_pivot = -1;
  for (Eigen::Index k = 0; k < n; ++k) {
    Scalar* ck = d + k * ld;
    // The first entry of largest magnitude, as Eigen's maxCoeff (strict >, so NaN is never it).
    Eigen::Index p = k;
    double biggest = magnitude(ck[k]);
    for (Eigen::Index i = k + 1; i < n; ++i) {
      const double v = magnitude(ck[i]);
      if (v > biggest) {
        biggest = v;
        p = i;
      }
    }
    pivots[k] = static_cast<int>(p);
    if (biggest != 0.0) {
      if (p != k)
        for (Eigen::Index j = 0; j < n; ++j) std::swap(d[j * ld + k], d[j * ld + p]);
      if constexpr (std::is_same_v<Scalar, double>) {
        const double pivot = ck[k];
        for (Eigen::Index i = k + 1; i < n; ++i) ck[i] /= pivot;
      } else {
        const Scalar inverse = reciprocal(ck[k]);
        for (Eigen::Index i = k + 1; i < n; ++i) ck[i] = mul(ck[i], inverse);
      }
    } else if (first_zero_pivot < 0) {
      first_zero_pivot = k;
    }
    for (Eigen::Index j = k + 1; j < n; ++j) {
      Scalar* cj = d + j * ld;
      const Scalar u = cj[k];
      for (Eigen::Index i = k + 1; i < n; ++i) cj[i] -= mul(u, ck[i]);
    }
  }
  return first_zero_pivot;
}

template <typename Scalar, typename Size>
void solve_with_factor(const Scalar* d, Size n, Eigen::Index ld, const int* pivots, Scalar* x) {
  for (Eigen::Index k = 0; k < n; ++k)
    if (pivots[k] != k) std::swap(x[k], x[pivots[k]]);
  for (Eigen::Index k = 0; k < n; ++k) {  // L y = P b, L unit lower triangular
    const Scalar* ck = d + k * ld;
    const Scalar xk = x[k];
    for (Eigen::Index i = k + 1; i < n; ++i) x[i] -= mul(xk, ck[i]);
  }
  for (Eigen::Index k = n - 1; k >= 0; --k) {  // U x = y
    const Scalar* ck = d + k * ld;
    if constexpr (std::is_same_v<Scalar, double>) {
      x[k] /= ck[k];
    } else {
      x[k] = mul(x[k], reciprocal(ck[k]));
    }
    const Scalar xk = x[k];
    for (Eigen::Index i = 0; i < k; ++i) x[i] -= mul(xk, ck[i]);
  }
}

}  // namespace

template <typename Scalar>
Eigen::Index BasicDenseLu<Scalar>::structural_block(const Eigen::Ref<const Matrix>& a) {
  const Eigen::Index n = a.rows();
  // The largest k whose trailing k x k block is zero off its diagonal: grow it by the row and
  // column j = n - k - 1 while both vanish inside the block.
  Eigen::Index k = 0;
  while (k < n) {
    const Eigen::Index j = n - k - 1;
    bool clear = true;
    for (Eigen::Index i = j + 1; i < n && clear; ++i)
      clear = a(i, j) == Scalar(0) && a(j, i) == Scalar(0);
    if (!clear) break;
    ++k;
  }
  return k;
}

template <typename Scalar>
Eigen::Index BasicDenseLu<Scalar>::usable_block(const Eigen::Ref<const Matrix>& a,
                                                Eigen::Index structural) const {
  const Eigen::Index n = a.rows();
  // Its trailing run of nonzero d_i (a zero d_i ends the block above it).
  Eigen::Index k = 0;
  while (k < structural && magnitude(a(n - k - 1, n - k - 1)) != 0.0) ++k;
  // A 1 x 1 "block" is any matrix's last entry; two or more need exact zeros, i.e. structure.
  if (k < 2) return 0;
  // Partial pivoting with these states first would pivot on each d_i: |d_i| at least every entry
  // above it in its column (A_12's column; D itself has no other entries). Else: no block.
  const Eigen::Index m = n - k;
  const auto dominant = [&](auto rows) {  // rows = m, a constant for the 3 x 3 Schur complement
    for (Eigen::Index i = m; i < n; ++i) {
      const Scalar* column = a.data() + i * a.outerStride();
      const double di = magnitude(column[i]);
      bool below = true;  // no early exit within a column: the short loop unrolls
      for (Eigen::Index r = 0; r < rows; ++r) below &= di >= magnitude(column[r]);  // NaN: false
      if (!below) return false;
    }
    return true;
  };
  const bool usable = m == 3 ? dominant(std::integral_constant<Eigen::Index, 3>()) : dominant(m);
  return usable ? k : 0;
}

template <typename Scalar>
Eigen::Index BasicDenseLu<Scalar>::factor(const Eigen::Ref<const Matrix>& a) {
  return factor(a, structural_block(a));
}

template <typename Scalar>
Eigen::Index BasicDenseLu<Scalar>::factor(const Eigen::Ref<const Matrix>& a,
                                          Eigen::Index structural) {
  assert(a.rows() == lu_.rows() && a.cols() == lu_.cols());
  assert(structural <= structural_block(a));
  const Eigen::Index n = lu_.rows();
  k_ = usable_block(a, structural);
  if (k_ == 0) {
    lu_ = a;
    return factor_in_place(lu_.data(), n, n, pivots_.data());
  }
  const Eigen::Index m = n - k_, k = k_;
  // The blocks through column pointers (a is column-major, leading dimension ld).
  const Scalar* const a0 = a.data();
  const Eigen::Index ld = a.outerStride();
  Scalar* s = lu_.data();
  if constexpr (kComplex) {
    // The same operations as below on split arrays (the solve's, split_), with the complex
    // products written out.
    double* a12_re = split_.data();
    double* a12_im = a12_re + m * k;
    double* c_re = a12_im + m * k;
    double* c_im = c_re + m * k;
    double* d_re = c_im + m * k;
    double* d_im = d_re + k;
    for (Eigen::Index i = 0; i < k; ++i) {
      const Scalar d = reciprocal(a0[(m + i) * ld + m + i]);
      d_re[i] = d.real();
      d_im[i] = d.imag();
      const Scalar* column = a0 + (m + i) * ld;
      for (Eigen::Index r = 0; r < m; ++r) {
        a12_re[r * k + i] = column[r].real();
        a12_im[r * k + i] = column[r].imag();
      }
    }
    for (Eigen::Index j = 0; j < m; ++j) {
      const Scalar* column = a0 + j * ld + m;
      for (Eigen::Index i = 0; i < k; ++i) {
        const double ar = column[i].real(), ai = column[i].imag();
        c_re[j * k + i] = ar * d_re[i] - ai * d_im[i];
        c_im[j * k + i] = ar * d_im[i] + ai * d_re[i];
      }
    }
    for (Eigen::Index j = 0; j < m; ++j) {
      Scalar* sj = s + j * n;
      const double* cr = c_re + j * k;
      const double* ci = c_im + j * k;
      for (Eigen::Index r = 0; r < m; ++r) {
        const Complex sum = dot(k, a12_re + r * k, a12_im + r * k, cr, ci);
        const Scalar a_rj = a0[j * ld + r];
        sj[r] = Scalar(a_rj.real() - sum.real(), a_rj.imag() - sum.imag());
      }
    }
  } else {
    for (Eigen::Index i = 0; i < k; ++i) d_inverse_[i] = reciprocal(a0[(m + i) * ld + m + i]);
    for (Eigen::Index i = 0; i < k; ++i) {
      const Scalar* column = a0 + (m + i) * ld;
      for (Eigen::Index r = 0; r < m; ++r) a12_[r * k + i] = column[r];
    }
    for (Eigen::Index j = 0; j < m; ++j) {
      const Scalar* column = a0 + j * ld + m;
      for (Eigen::Index i = 0; i < k; ++i) c_[j * k + i] = mul(column[i], d_inverse_[i]);
    }
    // S = A_11 - A_12 D^-1 A_21 in the leading m x m corner of lu_: each entry one dot product of
    // length k (m is the small side: 3 unknowns of a rigid sliding-mode loop against 12).
    for (Eigen::Index j = 0; j < m; ++j) {
      Scalar* sj = s + j * n;
      const Scalar* cj = c_.data() + j * k;
      for (Eigen::Index r = 0; r < m; ++r)
        sj[r] = a0[j * ld + r] - dot(a12_.data() + r * k, cj, k);
    }
  }
  for (Eigen::Index i = 0; i < k; ++i) pivots_(m + i) = static_cast<int>(m + i);
  // The Schur complement of a rigid sliding-mode loop is 3 x 3 (see solve_in_place).
  if (m == 3)
    return factor_in_place(s, std::integral_constant<Eigen::Index, 3>(), n, pivots_.data());
  return factor_in_place(s, m, n, pivots_.data());
}

template <typename Scalar>
void BasicDenseLu<Scalar>::solve_in_place(Eigen::Ref<Vector> b) const {
  assert(b.size() == lu_.rows());
  const Eigen::Index n = lu_.rows();
  if constexpr (kComplex) {
    double* re = b_split_.data();
    double* im = re + n;
    for (Eigen::Index i = 0; i < n; ++i) {
      re[i] = b[i].real();
      im[i] = b[i].imag();
    }
    solve_in_place(re, im);
    for (Eigen::Index i = 0; i < n; ++i) b[i] = Scalar(re[i], im[i]);
  } else {
    double* x = b.data();
    if (k_ == 0) {
      solve_with_factor(lu_.data(), n, n, pivots_.data(), x);
      return;
    }
    const Eigen::Index m = n - k_, k = k_;
    double* t = x + m;  // b_2, then D^-1 b_2, then x_2
    for (Eigen::Index i = 0; i < k; ++i) t[i] = mul(t[i], d_inverse_[i]);
    // b_1 - A_12 t, then x_1 = S^-1 (...). The Schur complement of a rigid sliding-mode loop is
    // 3 x 3: with its size a constant the loops unroll (the same operations in the same order).
    for (Eigen::Index r = 0; r < m; ++r) x[r] -= dot(a12_.data() + r * k, t, k);
    if (m == 3)
      solve_with_factor(lu_.data(), std::integral_constant<Eigen::Index, 3>(), n, pivots_.data(),
                        x);
    else
      solve_with_factor(lu_.data(), m, n, pivots_.data(), x);
    for (Eigen::Index j = 0; j < m; ++j) {  // x_2 = D^-1 b_2 - D^-1 A_21 x_1
      const double xj = x[j];
      const double* cj = c_.data() + j * k;
      for (Eigen::Index i = 0; i < k; ++i) t[i] -= mul(cj[i], xj);
    }
  }
}

template <typename Scalar>
void BasicDenseLu<Scalar>::solve_in_place(double* re, double* im) const
  requires(!std::is_same_v<Scalar, double>)
{
  const Eigen::Index n = lu_.rows();
  Scalar* x = x_scratch_.data();
  if (k_ == 0) {
    for (Eigen::Index i = 0; i < n; ++i) x[i] = Scalar(re[i], im[i]);
    solve_with_factor(lu_.data(), n, n, pivots_.data(), x);
    for (Eigen::Index i = 0; i < n; ++i) {
      re[i] = x[i].real();
      im[i] = x[i].imag();
    }
    return;
  }
  // As the real solve: t = D^-1 b_2 (in place of b_2), x_1 = S^-1 (b_1 - A_12 t) on an
  // interleaved copy, t -= D^-1 A_21 x_1, with the complex products written out.
  const Eigen::Index m = n - k_, k = k_;
  const double* a12_re = split_.data();
  const double* a12_im = a12_re + m * k;
  const double* c_re = a12_im + m * k;
  const double* c_im = c_re + m * k;
  const double* d_re = c_im + m * k;
  const double* d_im = d_re + k;
  double* t_re = re + m;
  double* t_im = im + m;
  multiply(k, d_re, d_im, t_re, t_im);
  for (Eigen::Index r = 0; r < m; ++r) {
    const Complex sum = dot(k, a12_re + r * k, a12_im + r * k, t_re, t_im);
    x[r] = Scalar(re[r] - sum.real(), im[r] - sum.imag());
  }
  if (m == 3)
    solve_with_factor(lu_.data(), std::integral_constant<Eigen::Index, 3>(), n, pivots_.data(), x);
  else
    solve_with_factor(lu_.data(), m, n, pivots_.data(), x);
  for (Eigen::Index j = 0; j < m; ++j) {
    subtract_product(k, c_re + j * k, c_im + j * k, x[j].real(), x[j].imag(), t_re, t_im);
    re[j] = x[j].real();
    im[j] = x[j].imag();
  }
}

template class BasicDenseLu<double>;
template class BasicDenseLu<std::complex<double>>;

}  // namespace cranelab

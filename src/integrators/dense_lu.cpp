#include "dense_lu.h"

#include <cassert>
#include <cmath>
#include <utility>

namespace cranelab {

// Plain loops over the column-major storage: at n ~ 20 the per-expression set-up of Eigen's
// vectorised segment operations (alignment peeling, a tail loop) costs more than the arithmetic.
Eigen::Index DenseLu::factor(const Eigen::Ref<const Eigen::MatrixXd>& a) {
  assert(a.rows() == lu_.rows() && a.cols() == lu_.cols());
  lu_ = a;
  const Eigen::Index n = lu_.rows();
  double* d = lu_.data();
  Eigen::Index first_zero_pivot = -1;
  for (Eigen::Index k = 0; k < n; ++k) {
    double* ck = d + k * n;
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
    pivots_(k) = static_cast<int>(p);
    if (biggest != 0.0) {
      if (p != k)
        for (Eigen::Index j = 0; j < n; ++j) std::swap(d[j * n + k], d[j * n + p]);
      const double pivot = ck[k];
      for (Eigen::Index i = k + 1; i < n; ++i) ck[i] /= pivot;
    } else if (first_zero_pivot < 0) {
      first_zero_pivot = k;
    }
    for (Eigen::Index j = k + 1; j < n; ++j) {
      double* cj = d + j * n;
      const double u = cj[k];
      for (Eigen::Index i = k + 1; i < n; ++i) cj[i] -= u * ck[i];
    }
  }
  return first_zero_pivot;
}

void DenseLu::solve_in_place(Eigen::Ref<Eigen::VectorXd> b) const {
  assert(b.size() == lu_.rows());
  const Eigen::Index n = lu_.rows();
  const double* d = lu_.data();
  double* x = b.data();
  for (Eigen::Index k = 0; k < n; ++k)
    if (pivots_(k) != k) std::swap(x[k], x[pivots_(k)]);
  for (Eigen::Index k = 0; k < n; ++k) {  // L y = P b, L unit lower triangular
    const double* ck = d + k * n;
    const double xk = x[k];
    for (Eigen::Index i = k + 1; i < n; ++i) x[i] -= xk * ck[i];
  }
  for (Eigen::Index k = n - 1; k >= 0; --k) {  // U x = y
    const double* ck = d + k * n;
    x[k] /= ck[k];
    const double xk = x[k];
    for (Eigen::Index i = 0; i < k; ++i) x[i] -= xk * ck[i];
  }
}

}  // namespace cranelab

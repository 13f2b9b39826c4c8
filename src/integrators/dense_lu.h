// Private: LU factorisation with partial pivoting of the small dense Newton matrices of the
// implicit integrators (CVODE and ARKODE through dense_lu_solver.h, rodas4 and radau5), n ~ 10-40;
// real, or complex for the complex-conjugate pair of radau5's eigenvalue-transformed Newton system.
//
// The algorithm is Eigen's own unblocked PartialPivLU (Golub & Van Loan, Algorithm 3.4.1, LAPACK's
// dgetf2): column k takes the first entry of largest magnitude as its pivot, rows are swapped in
// full, the column below the pivot is divided by it, and the trailing block gets the rank-one
// update column by column. Eigen switches to its blocked algorithm above n = 16, whose triangular
// solves and matrix-product kernels cost more than they save at these sizes: on an 18 x 18 system
// one factorisation took 23,400 instructions, one solve 3,300 (callgrind, docs/performance.md).
// For n <= 16 the factors are Eigen's to the bit (test_dense_lu_solver). Triangular solves are
// column-oriented, as SUNDIALS' denseGETRS.
//
// A trailing diagonal block. States whose rates do not depend on themselves (a controller's
// adaptive parameters: a_hat_dot = -Gamma W' s reads q and qdot only) make the trailing k x k
// block of I - gamma J exactly diagonal, D (k >= 2: a block of one is no structure). Where partial
// pivoting on the matrix with those k states ordered first would pivot on D itself (|d_i| >= every
// other entry of its column, which elimination with a diagonal D leaves unchanged), the
// factorisation is that one: x_2 is eliminated through D and only the Schur complement S = A_11 -
// A_12 D^-1 A_21, of size n - k, is factored with partial pivoting; the same backward stability as
// pivoting on the whole matrix in that order, at (n - k)^3 instead of n^3 (18 unknowns of a rigid
// sliding-mode loop: 6). Otherwise the whole matrix is factored. The block is found anew at every
// factorisation, or, where the caller knows the zero pattern (radau5: its Jacobian's), only its
// diagonal and the pivoting condition are checked.
//
// A pivot that is exactly zero is recorded, as Eigen does, and that column is left unscaled; a
// solve then divides by it and returns non-finite values. No heap allocation after construction.
//
// Complex scalars (ComplexDenseLu) pivot on the modulus, as Eigen does, and multiply by the
// pivot's reciprocal written out in real arithmetic: std::complex's operator* and operator/
// follow C's Annex G (a call that checks for infinities and NaN at every product), which would
// cost more than the elimination itself. The factors then agree with Eigen's to round-off, not to
// the bit.
#pragma once

#include <complex>
#include <type_traits>

#include <Eigen/Core>

namespace cranelab {

template <typename Scalar>
class BasicDenseLu {
 public:
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  BasicDenseLu() = default;
  explicit BasicDenseLu(Eigen::Index n)
      : lu_(n, n),
        pivots_(n),
        a12_(kComplex ? 0 : n * n),
        c_(kComplex ? 0 : n * n),
        d_inverse_(kComplex ? 0 : n),
        split_(kComplex ? 4 * n * n + 2 * n : 0),
        b_split_(kComplex ? 2 * n : 0),
        x_scratch_(kComplex ? n : 0) {}

  Eigen::Index size() const { return lu_.rows(); }

  // Factors the n x n matrix a. Returns -1, or the (0-based) column of the first zero pivot.
  Eigen::Index factor(const Eigen::Ref<const Matrix>& a);
  // The same where the caller knows that a's trailing structural x structural block is zero off
  // its diagonal (at most structural_block(a); the zero pattern of a Jacobian that several
  // matrices are made from): the scan for the block is skipped, and only its diagonal and the
  // pivoting condition are checked. factor(a) is factor(a, structural_block(a)).
  Eigen::Index factor(const Eigen::Ref<const Matrix>& a, Eigen::Index structural);

  // The largest k whose trailing k x k block of a is zero off its diagonal.
  static Eigen::Index structural_block(const Eigen::Ref<const Matrix>& a);

  // b <- A^-1 b with the last factorisation.
  void solve_in_place(Eigen::Ref<Vector> b) const;
  // The same for complex scalars with b given by its real and imaginary parts, re[0..n) and
  // im[0..n): the numbers of solve_in_place on the interleaved b, which calls it.
  void solve_in_place(double* re, double* im) const
    requires(!std::is_same_v<Scalar, double>);

  // The size k of the trailing diagonal block the last factorisation eliminated (0: none, the
  // whole matrix was factored).
  Eigen::Index diagonal_block() const { return k_; }
  // P A = L U packed as Eigen's PartialPivLU::matrixLU(), and the row swapped with row k at step
  // k, of the matrix factored: A itself, or with diagonal_block() > 0 the Schur complement (its
  // leading (n - k) x (n - k) corner).
  const Matrix& packed() const { return lu_; }
  const Eigen::VectorXi& transpositions() const { return pivots_; }

 private:
  // The block factor() eliminates, of at most the structural one: the trailing run of nonzero
  // d_i, if it has two or more, where pivoting would pivot on them; else 0.
  Eigen::Index usable_block(const Eigen::Ref<const Matrix>& a, Eigen::Index structural) const;

  Matrix lu_;  // the factors, leading dimension n (of the leading m x m corner)
  Eigen::VectorXi pivots_;
  Eigen::Index k_ = 0;         // the eliminated diagonal block's size; m = n - k_
  Vector a12_;        // A_12, m x k row-major (leading dimension k)
  Vector c_;          // D^-1 A_21, k x m column-major (leading dimension k)
  Vector d_inverse_;  // 1 / d_i
  // Complex scalars: a12_, c_ and d_inverse_ (left empty) as split_, real and imaginary parts in
  // separate arrays, and the solve on split vectors, so that the loops over the block's k entries
  // vectorise (interleaved, each complex product needs shuffles). The same operations in the
  // same order as on interleaved arrays: the same numbers.
  static constexpr bool kComplex = !std::is_same_v<Scalar, double>;
  Eigen::VectorXd split_;            // [a12 re | a12 im | c re | c im | 1/d re | 1/d im]
  mutable Eigen::VectorXd b_split_;  // the interleaved solve's b, split: [re | im]
  mutable Vector x_scratch_;         // the split solve's interleaved x_1 (or x, without a block)
};

using DenseLu = BasicDenseLu<double>;
using ComplexDenseLu = BasicDenseLu<std::complex<double>>;

extern template class BasicDenseLu<double>;
extern template class BasicDenseLu<std::complex<double>>;

}  // namespace cranelab

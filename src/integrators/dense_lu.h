// Private: LU factorisation with partial pivoting of the small dense Newton matrices of the
// implicit integrators (CVODE and ARKODE through dense_lu_solver.h, and rodas4), n ~ 10-40.
//
// The algorithm is Eigen's own unblocked PartialPivLU (Golub & Van Loan, Algorithm 3.4.1, LAPACK's
// dgetf2): column k takes the first entry of largest magnitude as its pivot, rows are swapped in
// full, the column below the pivot is divided by it, and the trailing block gets the rank-one
// update column by column. Eigen switches to its blocked algorithm above n = 16, whose triangular
// solves and matrix-product kernels cost more than they save at these sizes: on an 18 x 18 system
// one factorisation took 23,400 instructions, one solve 3,300 (callgrind, docs/performance.md).
// For n <= 16 the factors are Eigen's to the bit (test_dense_lu). Triangular solves are
// column-oriented, as SUNDIALS' denseGETRS.
//
// A pivot that is exactly zero is recorded, as Eigen does, and that column is left unscaled; a
// solve then divides by it and returns non-finite values. No heap allocation after construction.
#pragma once

#include <Eigen/Core>

namespace cranelab {

class DenseLu {
 public:
  DenseLu() = default;
  explicit DenseLu(Eigen::Index n) : lu_(n, n), pivots_(n) {}

  Eigen::Index size() const { return lu_.rows(); }

  // Factors the n x n matrix a. Returns -1, or the (0-based) column of the first zero pivot.
  Eigen::Index factor(const Eigen::Ref<const Eigen::MatrixXd>& a);

  // b <- A^-1 b with the last factorisation.
  void solve_in_place(Eigen::Ref<Eigen::VectorXd> b) const;

  // P A = L U packed as Eigen's PartialPivLU::matrixLU(), and the row swapped with row k at step k.
  const Eigen::MatrixXd& packed() const { return lu_; }
  const Eigen::VectorXi& transpositions() const { return pivots_; }

 private:
  Eigen::MatrixXd lu_;
  Eigen::VectorXi pivots_;
};

}  // namespace cranelab

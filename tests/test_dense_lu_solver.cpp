// The LU behind CVODE's, ARKODE's, rodas4's and radau5's Newton iterations
// (src/integrators/dense_lu.h) against Eigen's PartialPivLU: the same factors to the bit where
// Eigen runs the same unblocked algorithm (n <= 16), the same solutions to round-off above, and
// for complex matrices the same solutions to round-off; and its SUNDIALS wrapper
// (src/integrators/dense_lu_solver.h) against SUNDIALS' own dense solver on the same matrices: the
// same solution to round-off, the same zero-pivot convention, an in-place solve, and no heap
// allocation per setup or solve.
#include <gtest/gtest.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "allocation_counter.h"
#include "dense_lu.h"
#include "dense_lu_solver.h"

namespace {

using cranelab::DenseLu;
using cranelab::make_dense_lu_solver;

// Owns the SUNDIALS objects of one n x n system: a context, a dense matrix, two vectors and the
// solver under test.
class DenseSystem {
 public:
  explicit DenseSystem(int n) : n_(n) {
    EXPECT_EQ(SUNContext_Create(nullptr, &context_), 0);
    a_ = SUNDenseMatrix(n, n, context_);
    x_ = N_VNew_Serial(n, context_);
    b_ = N_VNew_Serial(n, context_);
    solver_ = make_dense_lu_solver(n, context_);
  }
  ~DenseSystem() {
    SUNLinSolFree(solver_);
    N_VDestroy(b_);
    N_VDestroy(x_);
    SUNMatDestroy(a_);
    SUNContext_Free(&context_);
  }
  DenseSystem(const DenseSystem&) = delete;
  DenseSystem& operator=(const DenseSystem&) = delete;

  Eigen::Map<Eigen::MatrixXd> matrix() { return {SUNDenseMatrix_Data(a_), n_, n_}; }
  Eigen::Map<Eigen::VectorXd> x() { return {N_VGetArrayPointer(x_), n_}; }
  Eigen::Map<Eigen::VectorXd> b() { return {N_VGetArrayPointer(b_), n_}; }
  SUNContext context() const { return context_; }
  SUNMatrix a() const { return a_; }
  N_Vector x_vector() const { return x_; }
  N_Vector b_vector() const { return b_; }
  SUNLinearSolver solver() const { return solver_; }

 private:
  int n_;
  SUNContext context_ = nullptr;
  SUNMatrix a_ = nullptr;
  N_Vector x_ = nullptr, b_ = nullptr;
  SUNLinearSolver solver_ = nullptr;
};

// A Newton matrix of the kind CVODE forms, I - gamma J, with a J whose entries span six decades
// (a stiff loop's), and non-symmetric, so pivoting matters.
Eigen::MatrixXd newton_matrix(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd j(n, n);
  for (int c = 0; c < n; ++c)
    for (int r = 0; r < n; ++r) j(r, c) = u(rng) * std::pow(10.0, 3.0 * (u(rng) + 1.0));
  return Eigen::MatrixXd::Identity(n, n) - 1e-3 * j;
}

// Up to n = 16 Eigen factors with its unblocked algorithm, which DenseLu is: the same pivots and
// the same packed L and U, bit for bit. Above, Eigen blocks; the factors then agree to round-off.
TEST(DenseLu, FactorsAsEigensPartialPivLu) {
  std::mt19937 rng(21);
  const double eps = std::numeric_limits<double>::epsilon();
  for (const int n : {1, 2, 5, 16, 17, 18, 23, 40}) {
    DenseLu lu(n);
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::MatrixXd m = newton_matrix(n, rng);
      ASSERT_EQ(lu.factor(m), -1);
      const Eigen::PartialPivLU<Eigen::MatrixXd> ref(m);
      // Row k was swapped with transpositions()(k) at step k: P of P A = L U, as Eigen forms it.
      Eigen::PermutationMatrix<Eigen::Dynamic> p;
      p = Eigen::Transpositions<Eigen::Dynamic>(lu.transpositions());
      EXPECT_EQ(p.indices(), ref.permutationP().indices()) << "n = " << n;
      if (n <= 16) {
        EXPECT_TRUE((lu.packed().array() == ref.matrixLU().array()).all()) << "n = " << n;
      } else {
        EXPECT_LE((lu.packed() - ref.matrixLU()).norm(), 100.0 * n * eps * m.norm() * m.inverse().norm() *
                                                              ref.matrixLU().norm())
            << "n = " << n;
      }
    }
  }
}

// Solutions are backward stable, as Eigen's, and agree with them to cond(A) eps.
TEST(DenseLu, SolvesAsEigenDoes) {
  std::mt19937 rng(22);
  const double eps = std::numeric_limits<double>::epsilon();
  for (const int n : {1, 3, 8, 18, 23, 40}) {
    DenseLu lu(n);
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::MatrixXd m = newton_matrix(n, rng);
      const Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
      lu.factor(m);
      Eigen::VectorXd x = rhs;
      lu.solve_in_place(x);
      const Eigen::VectorXd xr = m.partialPivLu().solve(rhs);
      const double cond = m.norm() * m.inverse().norm();
      EXPECT_LE((m * x - rhs).norm(), 20.0 * n * eps * m.norm() * x.norm()) << "n = " << n;
      EXPECT_LE((x - xr).norm(), 20.0 * n * cond * eps * xr.norm()) << "n = " << n;
    }
  }
}

// A zero pivot is reported with its column; a solve with that factor is not finite (rodas4 then
// rejects the step), and a later regular matrix factors again normally.
TEST(DenseLu, ZeroPivotIsReportedAndPoisonsTheSolve) {
  const int n = 6;
  DenseLu lu(n);
  Eigen::MatrixXd m = Eigen::MatrixXd::Random(n, n) + 4.0 * Eigen::MatrixXd::Identity(n, n);
  m.col(3).setZero();
  EXPECT_EQ(lu.factor(m), 3);
  Eigen::VectorXd x = Eigen::VectorXd::Ones(n);
  lu.solve_in_place(x);
  EXPECT_FALSE(x.allFinite());
  m.col(3).setRandom();
  m(3, 3) += 4.0;
  EXPECT_EQ(lu.factor(m), -1);
  x.setOnes();
  lu.solve_in_place(x);
  EXPECT_LE((m * x - Eigen::VectorXd::Ones(n)).norm(), 1e-13);
}

// A Newton matrix of a loop with adaptive parameters: I - gamma J where the last k states' rates
// do not depend on those states, so the trailing k x k block is exactly I (or, for rodas4's
// G = I / (h gamma) - J, a multiple of it); the coupling blocks as large as `coupling`.
Eigen::MatrixXd newton_matrix_with_free_block(int m, int k, double coupling, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::MatrixXd a = Eigen::MatrixXd::Identity(m + k, m + k);
  a.topLeftCorner(m, m) = newton_matrix(m, rng);
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < m; ++i) {
      a(i, m + j) = coupling * u(rng);  // the plant's rates through the parameters
      a(m + j, i) = 30.0 * u(rng);     // the parameters' rates through the plant's states
    }
  return a;
}

// The trailing identity block is eliminated and only the Schur complement factored; the solution
// is as backward stable as a full factorisation's and agrees with Eigen's within cond(A) eps.
TEST(DenseLu, EliminatesATrailingDiagonalBlockAndSolvesAsEigenDoes) {
  std::mt19937 rng(23);
  const double eps = std::numeric_limits<double>::epsilon();
  for (const auto& [m, k] : std::vector<std::pair<int, int>>{{6, 12}, {3, 2}, {1, 5}, {10, 2}}) {
    DenseLu lu(m + k);
    for (const double d : {1.0, 250.0}) {  // I - gamma J, and G = I / (h gamma) - J
      for (int trial = 0; trial < 10; ++trial) {
        Eigen::MatrixXd a = newton_matrix_with_free_block(m, k, 0.5, rng);
        a.bottomRightCorner(k, k) *= d;
        ASSERT_EQ(lu.factor(a), -1);
        EXPECT_EQ(lu.diagonal_block(), k) << m << " + " << k;
        const Eigen::VectorXd rhs = Eigen::VectorXd::Random(m + k);
        Eigen::VectorXd x = rhs;
        lu.solve_in_place(x);
        const Eigen::VectorXd xr = a.partialPivLu().solve(rhs);
        const double cond = a.norm() * a.inverse().norm();
        EXPECT_LE((a * x - rhs).norm(), 20.0 * (m + k) * eps * a.norm() * x.norm())
            << m << " + " << k << ", d = " << d;
        EXPECT_LE((x - xr).norm(), 20.0 * (m + k) * cond * eps * xr.norm())
            << m << " + " << k << ", d = " << d;
      }
    }
  }
}

// The complex factorisation (radau5's E2 = (alpha + i beta) / h I - J): the solution of Eigen's
// complex PartialPivLU within cond(A) eps, with and without a trailing diagonal block, and a
// residual at round-off.
TEST(ComplexDenseLu, SolvesAsEigenDoesWithAndWithoutADiagonalBlock) {
  std::mt19937 rng(29);
  const double eps = std::numeric_limits<double>::epsilon();
  const std::complex<double> shift(2.68, 3.05);
  // {3, 12}: the rigid sliding-mode loop's shape (its 3 x 3 Schur complement has a solve of its own).
  const std::vector<std::pair<int, int>> shapes = {{6, 12}, {3, 12}, {10, 0}, {20, 0}, {4, 3}};
  for (const auto& [m, k] : shapes) {
    cranelab::ComplexDenseLu lu(m + k);
    for (int trial = 0; trial < 10; ++trial) {
      const Eigen::MatrixXd j =
          k > 0 ? newton_matrix_with_free_block(m, k, 0.5, rng) : newton_matrix(m, rng);
      // -J + shift I with the real structure of j: its trailing block stays diagonal.
      Eigen::MatrixXcd a =
          (j - Eigen::MatrixXd::Identity(m + k, m + k)).cast<std::complex<double>>();
      a.diagonal().array() += shift;
      ASSERT_EQ(lu.factor(a), -1);
      EXPECT_EQ(lu.diagonal_block(), k) << m << " + " << k;
      const Eigen::VectorXcd rhs = Eigen::VectorXcd::Random(m + k);
      Eigen::VectorXcd x = rhs;
      lu.solve_in_place(x);
      const Eigen::VectorXcd xr = a.partialPivLu().solve(rhs);
      const double cond = a.norm() * a.inverse().norm();
      EXPECT_LE((a * x - rhs).norm(), 20.0 * (m + k) * eps * a.norm() * x.norm())
          << m << " + " << k;
      EXPECT_LE((x - xr).norm(), 20.0 * (m + k) * cond * eps * xr.norm()) << m << " + " << k;
    }
  }
}

// The block is used only where partial pivoting would pivot on it: a coupling entry above a d_i
// larger than d_i, a non-diagonal or a single trailing entry means the whole matrix is factored.
TEST(DenseLu, FactorsTheWholeMatrixWhereTheBlockWouldNotBeThePivot) {
  std::mt19937 rng(24);
  DenseLu lu(8);
  Eigen::MatrixXd a = newton_matrix_with_free_block(5, 3, 0.5, rng);
  lu.factor(a);
  EXPECT_EQ(lu.diagonal_block(), 3);
  a(2, 6) = 1.5;  // above d = 1 in its column
  lu.factor(a);
  EXPECT_EQ(lu.diagonal_block(), 0);
  Eigen::VectorXd x = Eigen::VectorXd::Ones(8);
  lu.solve_in_place(x);
  EXPECT_LE((a * x - Eigen::VectorXd::Ones(8)).norm(), 1e-12 * x.norm() * a.norm());
  a(2, 6) = 0.5;
  a(7, 6) = 1e-3;  // no longer diagonal: the block shrinks to the last state, which is no block
  lu.factor(a);
  EXPECT_EQ(lu.diagonal_block(), 0);
  a(7, 6) = 0.0;
  a(5, 5) = 0.0;  // a zero d_i ends the block above it: two states are left
  lu.factor(a);
  EXPECT_EQ(lu.diagonal_block(), 2);
}

// A zero pattern the caller knows (radau5: its Jacobian's) gives the factors factor(a) finds by
// itself; a known block of 0 factors the whole matrix, and a zero d_i still ends the block.
TEST(DenseLu, AKnownStructuralBlockGivesTheFactorsOfTheScan) {
  std::mt19937 rng(26);
  const int m = 4, k = 5;
  Eigen::MatrixXd a = newton_matrix_with_free_block(m, k, 0.5, rng);
  EXPECT_EQ(DenseLu::structural_block(a), k);
  DenseLu scanned(m + k), known(m + k), whole(m + k);
  ASSERT_EQ(scanned.factor(a), -1);
  ASSERT_EQ(known.factor(a, k), -1);
  ASSERT_EQ(whole.factor(a, 0), -1);
  EXPECT_EQ(known.diagonal_block(), k);
  EXPECT_EQ(whole.diagonal_block(), 0);
  EXPECT_EQ(known.packed().topLeftCorner(m, m), scanned.packed().topLeftCorner(m, m));
  EXPECT_EQ(known.transpositions(), scanned.transpositions());
  const Eigen::VectorXd rhs = Eigen::VectorXd::Random(m + k);
  Eigen::VectorXd x_known = rhs, x_scanned = rhs, x_whole = rhs;
  known.solve_in_place(x_known);
  scanned.solve_in_place(x_scanned);
  whole.solve_in_place(x_whole);
  EXPECT_EQ(x_known, x_scanned);
  EXPECT_LE((x_whole - x_known).norm(), 1e-12 * x_known.norm());
  a(m + 1, m + 1) = 0.0;  // a zero d_i: the three below it are left
  known.factor(a, k);
  EXPECT_EQ(known.diagonal_block(), 3);
  a(m + 3, m + 2) = 0.25;  // off the diagonal: only the two states below it are left
  EXPECT_EQ(DenseLu::structural_block(a), 2);
}

// A singular Schur complement is a zero pivot in its column, as a full factorisation reports it.
TEST(DenseLu, ZeroPivotOfTheSchurComplementIsReported) {
  std::mt19937 rng(25);
  const int m = 4, k = 3;
  DenseLu lu(m + k);
  Eigen::MatrixXd a = newton_matrix_with_free_block(m, k, 0.5, rng);
  a.col(2).setZero();  // so S = A11 - A12 A21 has a zero column 2, exactly
  EXPECT_EQ(lu.factor(a), 2);
  EXPECT_EQ(lu.diagonal_block(), k);
  Eigen::VectorXd x = Eigen::VectorXd::Ones(m + k);
  lu.solve_in_place(x);
  EXPECT_FALSE(x.allFinite());
}

TEST(DenseLuSolver, SolvesAsSundialsDenseSolverDoes) {
  std::mt19937 rng(12);
  for (const int n : {1, 3, 6, 18, 23}) {
    DenseSystem sys(n);
    // SUNDIALS' dense solver, on its own copy of the matrix (its setup factors in place).
    SUNMatrix a_ref = SUNDenseMatrix(n, n, sys.context());
    N_Vector x_ref = N_VNew_Serial(n, sys.context());
    SUNLinearSolver ref = SUNLinSol_Dense(x_ref, a_ref, sys.context());
    ASSERT_EQ(SUNLinSolInitialize(sys.solver()), SUNLS_SUCCESS);
    ASSERT_EQ(SUNLinSolInitialize(ref), SUNLS_SUCCESS);
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::MatrixXd m = newton_matrix(n, rng);
      const Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
      sys.matrix() = m;
      Eigen::Map<Eigen::MatrixXd>(SUNDenseMatrix_Data(a_ref), n, n) = m;
      ASSERT_EQ(SUNLinSolSetup(sys.solver(), sys.a()), SUNLS_SUCCESS);
      ASSERT_EQ(SUNLinSolSetup(ref, a_ref), SUNLS_SUCCESS);
      sys.b() = rhs;
      ASSERT_EQ(SUNLinSolSolve(sys.solver(), sys.a(), sys.x_vector(), sys.b_vector(), 0.0),
                SUNLS_SUCCESS);
      N_Vector b_ref = N_VClone(x_ref);
      Eigen::Map<Eigen::VectorXd>(N_VGetArrayPointer(b_ref), n) = rhs;
      ASSERT_EQ(SUNLinSolSolve(ref, a_ref, x_ref, b_ref, 0.0), SUNLS_SUCCESS);
      const Eigen::Map<const Eigen::VectorXd> xr(N_VGetArrayPointer(x_ref), n);
      // Both are backward stable: residuals and the difference are of order cond(m) eps.
      const double cond = m.norm() * m.inverse().norm();
      const double eps = std::numeric_limits<double>::epsilon();
      const Eigen::VectorXd x = sys.x();
      EXPECT_LE((m * x - rhs).norm(), 20.0 * n * eps * m.norm() * x.norm()) << "n = " << n;
      EXPECT_LE((x - xr).norm(), 20.0 * n * cond * eps * xr.norm()) << "n = " << n;
      // The matrix is the integrator's: setup must not overwrite it.
      EXPECT_EQ(sys.matrix(), m);
      N_VDestroy(b_ref);
    }
    SUNLinSolFree(ref);
    N_VDestroy(x_ref);
    SUNMatDestroy(a_ref);
  }
}

TEST(DenseLuSolver, SolvesInPlaceWhenXIsB) {
  std::mt19937 rng(3);
  const int n = 18;
  DenseSystem sys(n);
  const Eigen::MatrixXd m = newton_matrix(n, rng);
  const Eigen::VectorXd rhs = Eigen::VectorXd::Random(n);
  sys.matrix() = m;
  ASSERT_EQ(SUNLinSolSetup(sys.solver(), sys.a()), SUNLS_SUCCESS);
  sys.b() = rhs;
  ASSERT_EQ(SUNLinSolSolve(sys.solver(), sys.a(), sys.b_vector(), sys.b_vector(), 0.0),
            SUNLS_SUCCESS);
  const Eigen::VectorXd expected = m.partialPivLu().solve(rhs);
  EXPECT_LE((Eigen::VectorXd(sys.b()) - expected).norm(), 1e-12 * expected.norm());
}

TEST(DenseLuSolver, ZeroPivotIsARecoverableFailureNamingTheColumnAsSundialsDoes) {
  const int n = 5;
  DenseSystem sys(n);
  SUNMatrix a_ref = SUNDenseMatrix(n, n, sys.context());
  N_Vector x_ref = N_VNew_Serial(n, sys.context());
  SUNLinearSolver ref = SUNLinSol_Dense(x_ref, a_ref, sys.context());
  Eigen::MatrixXd m = Eigen::MatrixXd::Random(n, n) + 4.0 * Eigen::MatrixXd::Identity(n, n);
  m.col(2).setZero();  // singular: the third column has no pivot
  sys.matrix() = m;
  Eigen::Map<Eigen::MatrixXd>(SUNDenseMatrix_Data(a_ref), n, n) = m;
  EXPECT_EQ(SUNLinSolSetup(sys.solver(), sys.a()), SUNLS_LUFACT_FAIL);
  EXPECT_EQ(SUNLinSolSetup(ref, a_ref), SUNLS_LUFACT_FAIL);
  EXPECT_EQ(SUNLinSolLastFlag(sys.solver()), 3);  // 1-based column, as SUNLinSol_Dense reports
  EXPECT_EQ(SUNLinSolLastFlag(ref), 3);
  EXPECT_GT(SUNLS_LUFACT_FAIL, 0);  // positive: CVODE and ARKODE retry with a smaller step
  // A wrongly sized matrix is refused, not read past its end.
  SUNMatrix small = SUNDenseMatrix(n - 1, n - 1, sys.context());
  EXPECT_EQ(SUNLinSolSetup(sys.solver(), small), SUNLS_ILL_INPUT);
  SUNMatDestroy(small);
  SUNLinSolFree(ref);
  N_VDestroy(x_ref);
  SUNMatDestroy(a_ref);
}

TEST(DenseLuSolver, SetupAndSolveDoNotAllocate) {
  std::mt19937 rng(5);
  const int n = 23;
  DenseSystem sys(n);
  sys.matrix() = newton_matrix(n, rng);
  sys.b().setRandom();
  AllocationCount count;
  for (int k = 0; k < 10; ++k) {
    SUNLinSolSetup(sys.solver(), sys.a());
    SUNLinSolSolve(sys.solver(), sys.a(), sys.x_vector(), sys.b_vector(), 0.0);
    SUNLinSolSolve(sys.solver(), sys.a(), sys.b_vector(), sys.b_vector(), 0.0);
  }
  EXPECT_EQ(count.stop(), 0);
}

}  // namespace

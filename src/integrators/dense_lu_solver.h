// Private: a SUNDIALS direct linear solver that factors the dense Newton matrix with DenseLu
// (dense_lu.h) instead of SUNDIALS' own dense routines (SUNDlsMat_denseGETRF/GETRS).
#pragma once

#include <sundials/sundials_context.h>
#include <sundials/sundials_linearsolver.h>

namespace cranelab {

// For CVODE and ARKODE with a SUNDenseMatrix of size n x n: setup() factors the matrix the
// integrator formed (I - gamma J, column-major), solve() solves with that factor. The same
// algorithm as SUNLinSol_Dense (Gaussian elimination with partial pivoting), compiled with this
// project's flags: Debian's SUNDIALS is built without optimisation, and on an 18 x 18 system (a
// rigid sliding-mode loop) one factorisation with a solve took 9 us with its routines
// (docs/performance.md, section 0a). A pivot that is exactly zero makes setup() return
// SUNLS_LUFACT_FAIL, as SUNLinSol_Dense does, which the integrator treats as a recoverable
// failure. No heap allocation after construction. Returns nullptr if allocation fails.
SUNLinearSolver make_dense_lu_solver(long n, SUNContext context);

}  // namespace cranelab

// Private: the hot operations of SUNDIALS' serial N_Vector and dense SUNMatrix, compiled with this
// project's flags and installed in their operation tables.
//
// Why: Debian 12's libsundials 6.4.1 is built without optimisation (its object code keeps every
// operand on the stack). On a rigid sliding-mode loop the vector and matrix operations were over
// half of CVODE's instructions (callgrind: N_VLinearSum alone 26 %), though each is a loop over
// 20 numbers. SUNDIALS dispatches every operation through the table of the vector or matrix it is
// given, and a vector cloned from another copies its table, so replacing the entries on the
// vectors an integrator is created with covers every vector it makes (a dense matrix's clone gets
// the library's table, so the clone operation is replaced as well).
//
// What: the same arithmetic, operation by operation, as nvector_serial.c and sunmatrix_dense.c,
// including N_VLinearSum's special cases (a (x + y) when a == b is not a x + a y in floating
// point), compiled without floating-point contraction, so each result is bitwise the library's
// own (test_compiled_serial_ops compares them on random data, every special case and aliasing).
// Operations not listed keep the library's implementation.
#pragma once

#include <sundials/sundials_matrix.h>
#include <sundials/sundials_nvector.h>

namespace cranelab {

// v must be a serial vector (N_VNew_Serial / N_VMake_Serial). Replaces linearsum, const, prod,
// div, scale, abs, inv, addconst, maxnorm, wrmsnorm, min and wsqrsumlocal.
void use_compiled_serial_ops(N_Vector v);

// a must be a dense matrix (SUNDenseMatrix). Replaces copy, scaleaddi (A = c A + I) and clone, so
// that clones (unlike the library's) carry this table too.
void use_compiled_dense_ops(SUNMatrix a);

}  // namespace cranelab

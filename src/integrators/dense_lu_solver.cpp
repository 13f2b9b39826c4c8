#include "dense_lu_solver.h"

#include <nvector/nvector_serial.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/Core>
#include <new>

#include "dense_lu.h"

namespace cranelab {
namespace {

struct Content {
  explicit Content(Eigen::Index n) : lu(n) {}
  DenseLu lu;
  sunindextype last_flag = 0;
};

Content& content(SUNLinearSolver s) { return *static_cast<Content*>(s->content); }

SUNLinearSolver_Type get_type(SUNLinearSolver) { return SUNLINEARSOLVER_DIRECT; }
SUNLinearSolver_ID get_id(SUNLinearSolver) { return SUNLINEARSOLVER_CUSTOM; }
int initialize(SUNLinearSolver s) {
  content(s).last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

int setup(SUNLinearSolver s, SUNMatrix a) {
  Content& c = content(s);
  const sunindextype n = SUNDenseMatrix_Columns(a);
  if (n != c.lu.size() || SUNDenseMatrix_Rows(a) != n) return c.last_flag = SUNLS_ILL_INPUT;
  const Eigen::Index zero_pivot =
      c.lu.factor(Eigen::Map<const Eigen::MatrixXd>(SUNDenseMatrix_Data(a), n, n));
  // SUNLinSol_Dense's convention: the (1-based) column of the first zero pivot, a positive,
  // recoverable flag; the integrator then retries with a smaller step.
  if (zero_pivot >= 0) {
    c.last_flag = zero_pivot + 1;
    return SUNLS_LUFACT_FAIL;
  }
  return c.last_flag = SUNLS_SUCCESS;
}

int solve(SUNLinearSolver s, SUNMatrix /*a*/, N_Vector x, N_Vector b, realtype /*tol*/) {
  Content& c = content(s);
  const Eigen::Index n = c.lu.size();
  Eigen::Map<Eigen::VectorXd> xv(N_VGetArrayPointer(x), n);
  if (N_VGetArrayPointer(x) != N_VGetArrayPointer(b))
    xv = Eigen::Map<const Eigen::VectorXd>(N_VGetArrayPointer(b), n);
  c.lu.solve_in_place(xv);
  return c.last_flag = SUNLS_SUCCESS;
}

sunindextype last_flag(SUNLinearSolver s) { return content(s).last_flag; }

int free_solver(SUNLinearSolver s) {
  if (s == nullptr) return SUNLS_SUCCESS;
  delete static_cast<Content*>(s->content);
  s->content = nullptr;
  SUNLinSolFreeEmpty(s);
  return SUNLS_SUCCESS;
}

}  // namespace

SUNLinearSolver make_dense_lu_solver(long n, SUNContext context) {
  SUNLinearSolver s = SUNLinSolNewEmpty(context);
  if (s == nullptr) return nullptr;
  s->content = new (std::nothrow) Content(n);
  if (s->content == nullptr) {
    SUNLinSolFreeEmpty(s);
    return nullptr;
  }
  s->ops->gettype = get_type;
  s->ops->getid = get_id;
  s->ops->initialize = initialize;
  s->ops->setup = setup;
  s->ops->solve = solve;
  s->ops->lastflag = last_flag;
  s->ops->free = free_solver;
  return s;
}

}  // namespace cranelab

#include "eigen_dense_solver.h"

#include <nvector/nvector_serial.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <Eigen/LU>
#include <new>

namespace cranelab {
namespace {

struct Content {
  explicit Content(Eigen::Index n) : lu(n), scratch(n) {}
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  Eigen::VectorXd scratch;  // for a solve whose x and b are the same vector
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
  if (n != c.lu.rows() || SUNDenseMatrix_Rows(a) != n) return c.last_flag = SUNLS_ILL_INPUT;
  c.lu.compute(Eigen::Map<const Eigen::MatrixXd>(SUNDenseMatrix_Data(a), n, n));
  // SUNLinSol_Dense's convention: the (1-based) column of the first zero pivot, a positive,
  // recoverable flag; the integrator then retries with a smaller step.
  const auto& u = c.lu.matrixLU();
  for (sunindextype j = 0; j < n; ++j) {
    if (u(j, j) == 0.0) {
      c.last_flag = j + 1;
      return SUNLS_LUFACT_FAIL;
    }
  }
  return c.last_flag = SUNLS_SUCCESS;
}

int solve(SUNLinearSolver s, SUNMatrix /*a*/, N_Vector x, N_Vector b, realtype /*tol*/) {
  Content& c = content(s);
  const Eigen::Index n = c.lu.rows();
  Eigen::Map<Eigen::VectorXd> xv(N_VGetArrayPointer(x), n);
  const Eigen::Map<const Eigen::VectorXd> bv(N_VGetArrayPointer(b), n);
  if (xv.data() == bv.data()) {
    c.scratch = bv;
    xv = c.lu.solve(c.scratch);
  } else {
    xv = c.lu.solve(bv);
  }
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

SUNLinearSolver make_eigen_dense_solver(long n, SUNContext context) {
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

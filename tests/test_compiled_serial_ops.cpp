// The optimised serial vector and dense matrix operations (src/integrators/compiled_serial_ops.h)
// against SUNDIALS' own N_V*_Serial and SUNMat*_Dense: bitwise the same result on random data,
// for every case N_VLinearSum distinguishes and with the output aliasing either input; clones
// inherit the table; and a CVODE run with them installed takes the same steps to the same bits.
#include <cvodes/cvodes.h>
#include <gtest/gtest.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "compiled_serial_ops.h"

namespace {

using cranelab::use_compiled_dense_ops;
using cranelab::use_compiled_serial_ops;

constexpr int kLength = 23;  // odd, so no loop unrolling hides a remainder bug

class Context {
 public:
  Context() { EXPECT_EQ(SUNContext_Create(nullptr, &context_), 0); }
  ~Context() { SUNContext_Free(&context_); }
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  operator SUNContext() const { return context_; }

 private:
  SUNContext context_ = nullptr;
};

// Entries spanning twelve decades, of both signs, so that rounding differences would show.
void fill_random(N_Vector v, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double* d = N_VGetArrayPointer(v);
  for (int i = 0; i < N_VGetLength(v); ++i) d[i] = u(rng) * std::pow(10.0, 6.0 * u(rng));
}

bool same_bits(N_Vector a, N_Vector b) {
  return N_VGetLength(a) == N_VGetLength(b) &&
         std::memcmp(N_VGetArrayPointer(a), N_VGetArrayPointer(b),
                     sizeof(double) * static_cast<size_t>(N_VGetLength(a))) == 0;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Two sets of three vectors with the same contents: `lib` keeps SUNDIALS' table, `ours` gets the
// compiled one.
struct VectorPairs {
  explicit VectorPairs(SUNContext ctx) {
    for (int k = 0; k < 3; ++k) {
      lib[k] = N_VNew_Serial(kLength, ctx);
      ours[k] = N_VNew_Serial(kLength, ctx);
      use_compiled_serial_ops(ours[k]);
    }
  }
  ~VectorPairs() {
    for (int k = 0; k < 3; ++k) {
      N_VDestroy(lib[k]);
      N_VDestroy(ours[k]);
    }
  }
  VectorPairs(const VectorPairs&) = delete;
  VectorPairs& operator=(const VectorPairs&) = delete;
  void randomize(std::mt19937& rng) {
    for (int k = 0; k < 3; ++k) {
      fill_random(lib[k], rng);
      N_VScale_Serial(1.0, lib[k], ours[k]);
    }
  }
  bool equal() const {
    for (int k = 0; k < 3; ++k)
      if (!same_bits(lib[k], ours[k])) return false;
    return true;
  }
  std::array<N_Vector, 3> lib{}, ours{};
};

TEST(CompiledSerialOps, InstallsTheTableAndClonesInheritIt) {
  Context ctx;
  N_Vector v = N_VNew_Serial(kLength, ctx);
  const auto library_linear_sum = v->ops->nvlinearsum;
  use_compiled_serial_ops(v);
  EXPECT_NE(v->ops->nvlinearsum, library_linear_sum);
  N_Vector clone = N_VClone(v);
  EXPECT_EQ(clone->ops->nvlinearsum, v->ops->nvlinearsum);
  EXPECT_EQ(clone->ops->nvwrmsnorm, v->ops->nvwrmsnorm);
  // Fused operations stay off, so SUNDIALS' fallbacks call the operations above.
  EXPECT_EQ(clone->ops->nvlinearcombination, nullptr);
  EXPECT_EQ(clone->ops->nvscaleaddmulti, nullptr);
  N_VDestroy(clone);
  N_VDestroy(v);

  SUNMatrix a = SUNDenseMatrix(4, 4, ctx);
  const auto library_copy = a->ops->copy;
  use_compiled_dense_ops(a);
  EXPECT_NE(a->ops->copy, library_copy);
  SUNMatrix b = SUNMatClone(a);
  EXPECT_EQ(b->ops->copy, a->ops->copy);
  EXPECT_EQ(b->ops->scaleaddi, a->ops->scaleaddi);
  SUNMatDestroy(b);
  SUNMatDestroy(a);
}

TEST(CompiledSerialOps, LinearSumMatchesTheLibraryInEveryCaseAndAliasing) {
  Context ctx;
  VectorPairs v(ctx);
  std::mt19937 rng(7);
  const double c = 0.3183098861837907, d = -2.718281828459045;
  // Each case of N_VLinearSum_Serial: axpy, sum, difference (both orders), lin1 and lin2 (both
  // orders), a (x + y), a (x - y), the general form, and zero coefficients.
  const std::vector<std::pair<double, double>> coefficients = {
      {1.0, 1.0}, {1.0, -1.0}, {-1.0, 1.0}, {-1.0, -1.0}, {1.0, c},  {c, 1.0}, {-1.0, c},
      {c, -1.0},  {c, c},      {c, -c},     {-c, c},      {c, d},    {d, c},   {0.0, c},
      {c, 0.0},   {0.0, 0.0},  {1.0, 0.0},  {0.0, -1.0},  {-1.0, d}, {d, d}};
  // Output distinct, z == x, z == y, and x == y == z.
  const std::vector<std::array<int, 3>> aliasing = {{0, 1, 2}, {0, 1, 0}, {0, 1, 1}, {0, 0, 0}};
  for (const auto& [a, b] : coefficients) {
    for (const auto& [ix, iy, iz] : aliasing) {
      for (int trial = 0; trial < 3; ++trial) {
        v.randomize(rng);
        N_VLinearSum_Serial(a, v.lib[ix], b, v.lib[iy], v.lib[iz]);
        N_VLinearSum(a, v.ours[ix], b, v.ours[iy], v.ours[iz]);
        EXPECT_TRUE(v.equal()) << "a = " << a << ", b = " << b << ", x, y, z = " << ix << iy << iz;
      }
    }
  }
}

TEST(CompiledSerialOps, ElementwiseOperationsMatchTheLibrary) {
  Context ctx;
  VectorPairs v(ctx);
  std::mt19937 rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    for (const int iz : {2, 0}) {  // output distinct, and in place
      const double c = trial == 0 ? 1.0 : trial == 1 ? -1.0 : 1.7 * trial - 9.1;
      v.randomize(rng);
      N_VConst_Serial(c, v.lib[iz]);
      N_VConst(c, v.ours[iz]);
      EXPECT_TRUE(v.equal()) << "const";
      v.randomize(rng);
      N_VProd_Serial(v.lib[0], v.lib[1], v.lib[iz]);
      N_VProd(v.ours[0], v.ours[1], v.ours[iz]);
      EXPECT_TRUE(v.equal()) << "prod";
      v.randomize(rng);
      N_VDiv_Serial(v.lib[0], v.lib[1], v.lib[iz]);
      N_VDiv(v.ours[0], v.ours[1], v.ours[iz]);
      EXPECT_TRUE(v.equal()) << "div";
      v.randomize(rng);
      N_VScale_Serial(c, v.lib[0], v.lib[iz]);  // c = 1 and -1 are the library's copy and negation
      N_VScale(c, v.ours[0], v.ours[iz]);
      EXPECT_TRUE(v.equal()) << "scale by " << c;
      v.randomize(rng);
      N_VAbs_Serial(v.lib[0], v.lib[iz]);
      N_VAbs(v.ours[0], v.ours[iz]);
      EXPECT_TRUE(v.equal()) << "abs";
      v.randomize(rng);
      N_VInv_Serial(v.lib[0], v.lib[iz]);
      N_VInv(v.ours[0], v.ours[iz]);
      EXPECT_TRUE(v.equal()) << "inv";
      v.randomize(rng);
      N_VAddConst_Serial(v.lib[0], c, v.lib[iz]);
      N_VAddConst(v.ours[0], c, v.ours[iz]);
      EXPECT_TRUE(v.equal()) << "addconst";
    }
  }
}

TEST(CompiledSerialOps, ReductionsMatchTheLibrary) {
  Context ctx;
  VectorPairs v(ctx);
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    v.randomize(rng);
    if (trial == 1) N_VConst_Serial(0.0, v.lib[0]);  // a zero norm (SUNRsqrt's guard)
    N_VScale_Serial(1.0, v.lib[0], v.ours[0]);
    EXPECT_TRUE(same_bits(N_VMaxNorm_Serial(v.lib[0]), N_VMaxNorm(v.ours[0])));
    EXPECT_TRUE(same_bits(N_VMin_Serial(v.lib[0]), N_VMin(v.ours[0])));
    EXPECT_TRUE(
        same_bits(N_VWrmsNorm_Serial(v.lib[0], v.lib[1]), N_VWrmsNorm(v.ours[0], v.ours[1])))
        << "wrmsnorm, trial " << trial;
    EXPECT_TRUE(same_bits(N_VWSqrSumLocal_Serial(v.lib[0], v.lib[1]),
                          N_VWSqrSumLocal(v.ours[0], v.ours[1])));
  }
}

TEST(CompiledDenseOps, CopyAndScaleAddIdentityMatchTheLibrary) {
  Context ctx;
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const auto& [rows, cols] : std::vector<std::pair<int, int>>{{18, 18}, {5, 7}, {7, 5}}) {
    SUNMatrix lib = SUNDenseMatrix(rows, cols, ctx), ours = SUNDenseMatrix(rows, cols, ctx);
    SUNMatrix lib_to = SUNDenseMatrix(rows, cols, ctx), ours_to = SUNDenseMatrix(rows, cols, ctx);
    use_compiled_dense_ops(ours);
    use_compiled_dense_ops(ours_to);
    const size_t bytes = sizeof(double) * static_cast<size_t>(rows * cols);
    for (int k = 0; k < rows * cols; ++k)
      SUNDenseMatrix_Data(lib)[k] = SUNDenseMatrix_Data(ours)[k] = u(rng) * 1e3;
    for (const double c : {-0.0123, 1.0, 0.0}) {
      EXPECT_EQ(SUNMatScaleAddI_Dense(c, lib), SUNMAT_SUCCESS);
      EXPECT_EQ(SUNMatScaleAddI(c, ours), SUNMAT_SUCCESS);
      EXPECT_EQ(std::memcmp(SUNDenseMatrix_Data(lib), SUNDenseMatrix_Data(ours), bytes), 0)
          << rows << " x " << cols << ", c = " << c;
    }
    EXPECT_EQ(SUNMatCopy_Dense(lib, lib_to), SUNMAT_SUCCESS);
    EXPECT_EQ(SUNMatCopy(ours, ours_to), SUNMAT_SUCCESS);
    EXPECT_EQ(std::memcmp(SUNDenseMatrix_Data(lib_to), SUNDenseMatrix_Data(ours_to), bytes), 0);
    EXPECT_EQ(std::memcmp(SUNDenseMatrix_Data(ours), SUNDenseMatrix_Data(ours_to), bytes), 0);
    // A matrix of another shape is refused with the library's code, and left untouched.
    SUNMatrix other = SUNDenseMatrix(rows + 1, cols, ctx);
    EXPECT_EQ(SUNMatCopy_Dense(lib, other), SUNMAT_ILL_INPUT);
    EXPECT_EQ(SUNMatCopy(ours, other), SUNMAT_ILL_INPUT);
    for (SUNMatrix m : {lib, ours, lib_to, ours_to, other}) SUNMatDestroy(m);
  }
}

// A stiff test problem, Robertson's chemical kinetics (Hairer & Wanner II, IV.1), whose BDF run
// exercises every vector and matrix operation CVODE uses, the fallbacks of the fused ones too.
int robertson(sunrealtype, N_Vector y, N_Vector ydot, void*) {
  const double* v = N_VGetArrayPointer(y);
  double* f = N_VGetArrayPointer(ydot);
  f[0] = -0.04 * v[0] + 1e4 * v[1] * v[2];
  f[2] = 3e7 * v[1] * v[1];
  f[1] = -f[0] - f[2];
  return 0;
}

struct CvodeRun {
  std::vector<double> states;  // y at the output times, concatenated
  long steps = 0, rhs_evaluations = 0, jacobian_evaluations = 0, error_test_failures = 0;
};

CvodeRun run_robertson(bool compiled) {
  Context ctx;
  N_Vector y = N_VNew_Serial(3, ctx);
  if (compiled) use_compiled_serial_ops(y);
  double* yd = N_VGetArrayPointer(y);
  yd[0] = 1.0;
  yd[1] = yd[2] = 0.0;
  void* cvode = CVodeCreate(CV_BDF, ctx);
  EXPECT_EQ(CVodeInit(cvode, robertson, 0.0, y), CV_SUCCESS);
  EXPECT_EQ(CVodeSStolerances(cvode, 1e-8, 1e-12), CV_SUCCESS);
  SUNMatrix jacobian = SUNDenseMatrix(3, 3, ctx);
  if (compiled) use_compiled_dense_ops(jacobian);
  SUNLinearSolver solver = SUNLinSol_Dense(y, jacobian, ctx);
  EXPECT_EQ(CVodeSetLinearSolver(cvode, solver, jacobian), CV_SUCCESS);  // difference quotients
  CvodeRun run;
  double t = 0.0;
  for (double tout = 0.4; tout < 4.1e6; tout *= 10.0) {
    EXPECT_EQ(CVode(cvode, tout, y, &t, CV_NORMAL), CV_SUCCESS);
    run.states.insert(run.states.end(), yd, yd + 3);
  }
  CVodeGetNumSteps(cvode, &run.steps);
  CVodeGetNumRhsEvals(cvode, &run.rhs_evaluations);
  CVodeGetNumErrTestFails(cvode, &run.error_test_failures);
  long jacobian_evaluations = 0;
  CVodeGetNumJacEvals(cvode, &jacobian_evaluations);
  run.jacobian_evaluations = jacobian_evaluations;
  CVodeFree(&cvode);
  SUNLinSolFree(solver);
  SUNMatDestroy(jacobian);
  N_VDestroy(y);
  return run;
}

TEST(CompiledSerialOps, CvodeTakesTheSameStepsToTheSameBits) {
  const CvodeRun lib = run_robertson(false), ours = run_robertson(true);
  EXPECT_GT(lib.steps, 300);  // a long stiff run, with rejections and Jacobian updates
  EXPECT_GT(lib.error_test_failures, 0);
  EXPECT_EQ(ours.steps, lib.steps);
  EXPECT_EQ(ours.rhs_evaluations, lib.rhs_evaluations);
  EXPECT_EQ(ours.jacobian_evaluations, lib.jacobian_evaluations);
  EXPECT_EQ(ours.error_test_failures, lib.error_test_failures);
  ASSERT_EQ(ours.states.size(), lib.states.size());
  EXPECT_EQ(std::memcmp(ours.states.data(), lib.states.data(), sizeof(double) * lib.states.size()),
            0);
  // And the run is right: mass is conserved, y1 + y2 + y3 = 1.
  for (size_t k = 0; k < lib.states.size(); k += 3)
    EXPECT_NEAR(lib.states[k] + lib.states[k + 1] + lib.states[k + 2], 1.0, 1e-7);
}

}  // namespace

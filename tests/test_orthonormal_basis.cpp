// The orthonormal Ritz basis (plant.basis = "orthonormal", ritz_basis.h): the thesis' sines
// orthonormalised in quadruple precision. What must hold: its matrices are the integrals of its
// own functions; it is orthonormal and nested; it spans the sines' subspace, so a crane built on
// it has the sines' dynamics in other coordinates; and it is well conditioned where the sines are
// not. Its Ritz frequencies' convergence to the fixed-mass bar up to N = 16 is in
// test_model_limits.cpp (AxialVibration.ManyModesConvergeToTheFixedMassBarFromAbove).
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>

#include "cranelab/crane_model.h"
#include "cranelab/ritz_basis.h"
#include "cranelab/simulator.h"
#include "test_params.h"

namespace cranelab {
namespace {

using Eigen::MatrixXd;
using Eigen::RowVectorXd;
using Eigen::VectorXd;
using test_params::section_34;

constexpr RitzBasisKind kOrtho = RitzBasisKind::kOrthonormal;

// Quadruple precision keeps cond(Lambda_22) x 2e-34 of each matrix: 2e-13 at N = 16
// (cond 1.1e21), less below. The double-precision quadrature of the checks adds ~1e-15.
constexpr double kMatrixTol = 1e-12;

// The Lambda definitions (ritz_basis.h) integrated in double precision from shape() and
// shape_derivative() alone, at 2N + 64 Gauss points.
struct Integrated {
  RowVectorXd l1, l2, l21;
  MatrixXd l11, l12, l22, l33;
};

Integrated integrate_shapes(const RitzBasis& b) {
  const int n = b.modes();
  VectorXd xs, ws;
  gauss_legendre_unit(2 * n + 64, xs, ws);
  Integrated r{RowVectorXd::Zero(n), RowVectorXd::Zero(n), RowVectorXd::Zero(n),
               MatrixXd::Zero(n, n), MatrixXd::Zero(n, n), MatrixXd::Zero(n, n),
               MatrixXd::Zero(n, n)};
  RowVectorXd psi(n), dpsi(n);
  for (int i = 0; i < xs.size(); ++i) {
    const double xi = xs(i), w = ws(i);
    b.shape(xi, psi);
    b.shape_derivative(xi, dpsi);
    const RowVectorXd phi = (1.0 - xi) * dpsi;
    r.l1 += w * phi;
    r.l2 += w * psi;
    r.l21 += w * xi * psi;
    r.l11 += w * phi.transpose() * phi;
    r.l12 += w * phi.transpose() * psi;
    r.l22 += w * psi.transpose() * psi;
    r.l33 += w * dpsi.transpose() * dpsi;
  }
  return r;
}

double max_abs(const MatrixXd& a) { return a.size() ? a.cwiseAbs().maxCoeff() : 0.0; }

TEST(OrthonormalBasis, MatricesAreTheIntegralsOfItsFunctions) {
  for (int n : {1, 2, 5, 8, 12, 16}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    const RitzBasis b(n, kOrtho);
    const Integrated r = integrate_shapes(b);
    // Lambda_33 grows like (N pi / 2)^2: compare relative to its largest entry.
    const double s33 = max_abs(b.lambda33());
    EXPECT_LT(max_abs(r.l1 - b.lambda1()), kMatrixTol);
    EXPECT_LT(max_abs(r.l2 - b.lambda2()), kMatrixTol);
    EXPECT_LT(max_abs(r.l21 - b.lambda21()), kMatrixTol);
    EXPECT_LT(max_abs(r.l11 - b.lambda11()), kMatrixTol * s33);
    EXPECT_LT(max_abs(r.l12 - b.lambda12()), kMatrixTol * std::sqrt(s33));
    EXPECT_LT(max_abs(r.l22 - b.lambda22()), kMatrixTol);
    EXPECT_LT(max_abs(r.l33 - b.lambda33()), kMatrixTol * s33);
    // The end values as the functions give them.
    RowVectorXd psi(n), dpsi(n);
    b.shape(1.0, psi);
    b.shape_derivative(0.0, dpsi);
    EXPECT_LT(max_abs(psi - b.psi_tip()), kMatrixTol * max_abs(b.psi_tip()));
    EXPECT_LT(max_abs(dpsi - b.dpsi_root()), kMatrixTol * max_abs(b.dpsi_root()));
    b.shape(0.0, psi);
    EXPECT_LT(max_abs(psi), kMatrixTol);  // fixed at the drum, like the sines
  }
}

TEST(OrthonormalBasis, IsOrthonormalNestedAndKeepsLambda1EqualToLambda2) {
  const RitzBasis big(16, kOrtho);
  EXPECT_LT(max_abs(big.lambda22() - MatrixXd::Identity(16, 16)), kMatrixTol);
  // Lambda_1 = Lambda_2 for the sines (integration by parts); a basis change keeps it.
  EXPECT_LT(max_abs(big.lambda1() - big.lambda2()), kMatrixTol);
  for (int m : {1, 5, 11}) {
    SCOPED_TRACE("m = " + std::to_string(m));
    const RitzBasis small(m, kOrtho);
    EXPECT_LT(max_abs(small.lambda11() - big.lambda11().topLeftCorner(m, m)),
              kMatrixTol * max_abs(small.lambda11()));
    EXPECT_LT(max_abs(small.lambda33() - big.lambda33().topLeftCorner(m, m)),
              kMatrixTol * max_abs(small.lambda33()));
    EXPECT_LT(max_abs(small.lambda12() - big.lambda12().topLeftCorner(m, m)), kMatrixTol * m);
    EXPECT_LT(max_abs(small.psi_tip() - big.psi_tip().head(m)), kMatrixTol);
  }
  // The check can fail: the sines are neither orthonormal nor is Lambda_22 the identity.
  EXPECT_GT(max_abs(RitzBasis(4).lambda22() - MatrixXd::Identity(4, 4)), 0.1);
}

// psi~ = psi T with T upper triangular: each orthonormal function is a combination of the first
// sines. Recover T from the functions by least squares on the sines (well posed for N <= 6, where
// the sines are still well conditioned) and check the residual vanishes.
TEST(OrthonormalBasis, SpansTheSinesSubspace) {
  for (int n : {1, 3, 6}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    const RitzBasis ortho(n, kOrtho), sines(n);
    constexpr int kSamples = 200;
    MatrixXd a(kSamples, n), y(kSamples, n);
    RowVectorXd psi(n);
    for (int i = 0; i < kSamples; ++i) {
      const double xi = (i + 0.5) / kSamples;
      sines.shape(xi, psi);
      a.row(i) = psi;
      ortho.shape(xi, psi);
      y.row(i) = psi;
    }
    const MatrixXd t = a.colPivHouseholderQr().solve(y);
    EXPECT_LT(max_abs(a * t - y), 1e-11);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < i; ++j)
        EXPECT_LT(std::abs(t(i, j)), 1e-8) << "T(" << i << "," << j << ")";
  }
}

// The same crane in both bases is one system in two coordinate systems: with q_e(sine) = T q_e~,
// the rigid coordinates' accelerations agree and qddot_e(sine) = T qddot_e~, at any state.
TEST(OrthonormalBasis, CraneHasTheSinesDynamicsInOtherCoordinates) {
  for (int n : {1, 2, 4, 6}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    CraneParams p = section_34(n);
    p.cable_damping_ratio = 0.05;
    const CraneModel sine_model(p);
    p.basis = kOrtho;
    const CraneModel ortho_model(p);
    // T from the basis functions (as in the test above).
    const RitzBasis ortho(n, kOrtho), sines(n);
    MatrixXd a(100, n), y(100, n);
    RowVectorXd psi(n);
    for (int i = 0; i < 100; ++i) {
      const double xi = (i + 0.5) / 100.0;
      sines.shape(xi, psi);
      a.row(i) = psi;
      ortho.shape(xi, psi);
      y.row(i) = psi;
    }
    const MatrixXd t = a.colPivHouseholderQr().solve(y);
    const int d = 3 + n;
    // Near the hanging equilibrium at l = 4 m, with sway, stretch and rates in every coordinate.
    const HangingEquilibrium eq = ortho_model.hanging_equilibrium(10.0);
    VectorXd q = eq.q, qd(d);
    q(2) = 0.3;
    for (int k = 0; k < n; ++k) q(3 + k) *= 1.0 + 0.01 * (k + 1);
    qd << 0.4, -2.0, 0.2, VectorXd::LinSpaced(n, 1e-3, -2e-3);
    VectorXd qs = q, qds = qd;
    qs.tail(n) = t * q.tail(n);
    qds.tail(n) = t * qd.tail(n);
    const Eigen::Vector2d u(300.0, 450.0);
    VectorXd acc_o(d), acc_s(d);
    auto wo = ortho_model.make_workspace();
    auto ws = sine_model.make_workspace();
    ortho_model.forward_dynamics(q, qd, u, acc_o, wo);
    sine_model.forward_dynamics(qs, qds, u, acc_s, ws);
    VectorXd mapped = acc_o;
    mapped.tail(n) = t * acc_o.tail(n);
    // The agreement is limited by the sines' conditioning: their qddot moves by more than
    // round-off when q and qdot move by one ulp (8e-4 m/s^2 per ulp at N = 6 near equilibrium,
    // docs/model.md), and the sines' damping matrix is built from their ill-conditioned M_ee.
    // Tolerance: 50 times the sum of the sine model's 1-ulp sensitivities to every coordinate
    // and rate (observed: the difference is 3-12 times that sum for N = 1..6), plus a few eps of
    // the largest acceleration. A matrix entry off by 1e-9 of itself moves qddot by ~1e-9 of the
    // scale, above this at N <= 4.
    double floor = 0.0;
    VectorXd acc_p(d);
    for (int k = 0; k < 2 * d; ++k) {
      VectorXd qp = qs, qdp = qds;
      double& v = k < d ? qp(k) : qdp(k - d);
      v = std::nextafter(v, std::numeric_limits<double>::infinity());
      sine_model.forward_dynamics(qp, qdp, u, acc_p, ws);
      floor += (acc_p - acc_s).cwiseAbs().maxCoeff();
    }
    const double scale = acc_s.cwiseAbs().maxCoeff();
    const double tol = 50.0 * floor + 10.0 * std::numeric_limits<double>::epsilon() * scale;
    std::printf("  [ortho] N %d: |qddot difference| %.2e of %.2e (sines' 1-ulp sensitivity %.1e)\n",
                n, max_abs(mapped - acc_s), scale, floor);
    EXPECT_LT(max_abs(mapped - acc_s), tol) << "orthonormal\n"
                                            << mapped.transpose() << "\nsines\n"
                                            << acc_s.transpose();
    EXPECT_NEAR(ortho_model.kinetic_energy(q, qd, wo), sine_model.kinetic_energy(qs, qds, ws),
                1e-10 * sine_model.kinetic_energy(qs, qds, ws));
    EXPECT_NEAR(ortho_model.potential_energy(q), sine_model.potential_energy(qs),
                1e-10 * std::abs(sine_model.potential_energy(qs)));
  }
}

// What the basis is for: the sines' M turns numerically singular at short free lengths from
// N = 10 and qddot becomes sensitive to the last bit of q_e from N = 7 (docs/model.md); in the
// orthonormal basis M stays positive definite to N = 16 and 1-ulp changes of q move qddot by
// round-off only.
TEST(OrthonormalBasis, IsWellConditionedWhereTheSinesAreNot) {
  for (int n : {8, 12, 16}) {
    SCOPED_TRACE("N = " + std::to_string(n));
    CraneParams p = section_34(n);
    p.basis = kOrtho;
    const CraneModel model(p);
    const int d = 3 + n;
    for (double phi : {10.0, 45.0}) {  // l = 4 m and the short 0.5 m
      const HangingEquilibrium eq = model.hanging_equilibrium(phi);
      VectorXd q = eq.q, qd = VectorXd::Zero(d);
      q(2) = 0.1;
      auto ws = model.make_workspace();
      MatrixXd m(d, d);
      model.mass_matrix(q, m, ws);
      const Eigen::SelfAdjointEigenSolver<MatrixXd> es(m, Eigen::EigenvaluesOnly);
      const double cond = es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff();
      const Eigen::Vector2d u(0.0, eq.holding_torque);
      VectorXd a0(d), a1(d);
      model.forward_dynamics(q, qd, u, a0, ws);
      double sensitivity = 0.0;
      for (int k = 3; k < d; ++k) {
        VectorXd qp = q;
        qp(k) = std::nextafter(qp(k), std::numeric_limits<double>::infinity());
        model.forward_dynamics(qp, qd, u, a1, ws);
        sensitivity = std::max(sensitivity, (a1 - a0).cwiseAbs().maxCoeff());
      }
      std::printf("  [ortho] N %2d phi %4.0f: cond(M) %.2e, |d qddot| for 1-ulp q_e %.2e m/s^2\n",
                  n, phi, cond, sensitivity);
      EXPECT_TRUE(a0.allFinite());
      EXPECT_LT(cond, 1e12);
      // The stiffest force EA/l Lambda_33 q_e changes by ~eps |K q_e| per ulp; divided by the
      // payload's mass that is ~1e-3 m/s^2 at l = 0.5 m and N = 16. 25 m/s^2 for the sines at
      // N = 8 and l = 5 m.
      EXPECT_LT(sensitivity, 1e-2);
    }
  }
  // The sines at their limit, N = 8, and l = 0.5 m: the comparison this test makes.
  CraneParams p = section_34(8);
  const CraneModel sines(p);
  const HangingEquilibrium eq = sines.hanging_equilibrium(45.0);
  MatrixXd m(11, 11);
  auto ws = sines.make_workspace();
  sines.mass_matrix(eq.q, m, ws);
  const Eigen::SelfAdjointEigenSolver<MatrixXd> es(m, Eigen::EigenvaluesOnly);
  EXPECT_GT(es.eigenvalues().maxCoeff() / es.eigenvalues().minCoeff(), 1e12);
}

// A free run from q at rest (the trolley free, the winch at the holding torque of the hanging
// equilibrium at phi = 10 rad), sampled every 0.01 s.
SimulationResult held_run(const CraneModel& model, const VectorXd& q, IntegratorKind kind,
                          double duration, double rtol, double atol) {
  OpenLoopInput input;
  SignalTerm hold;
  hold.value = model.hanging_equilibrium(10.0).holding_torque;
  input.tau.terms.push_back(hold);
  SimulationOptions o;
  o.integrator = kind;
  o.duration = duration;
  o.output_interval = 0.01;
  o.integrator_options.rtol = rtol;
  o.integrator_options.atol = atol;
  return Simulator(model, input, o).run(q, VectorXd::Zero(model.dof()));
}

// A run on 12 orthonormal modes, undamped, with the winch at the holding torque: T + V - W_in is
// constant to the integration tolerance (the model's power balance with the new matrices).
TEST(OrthonormalBasis, TwelveModeRunConservesEnergy) {
  CraneParams p = section_34(12);
  p.basis = kOrtho;
  p.sway_damping = 0.0;
  p.cable_youngs_modulus = 2e8;  // a soft cable: modes 10x slower, 10x fewer steps
  const CraneModel model(p);
  const HangingEquilibrium eq = model.hanging_equilibrium(10.0);
  VectorXd q = eq.q;
  q(2) = 0.1;
  q.tail(12) *= 1.05;  // 5 % over the static stretch: every axial mode rings
  const SimulationResult r = held_run(model, q, IntegratorKind::kDop853, 2.0, 1e-12, 1e-14);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  const TimeSeries& ts = r.series;
  const int ce = ts.column("energy"), cw = ts.column("work_in"), ck = ts.column("kinetic_energy");
  double drift = 0.0, max_kinetic = 0.0;
  const double e0 = ts.at(0, ce) - ts.at(0, cw);
  for (int i = 0; i < ts.rows(); ++i) {
    drift = std::max(drift, std::abs(ts.at(i, ce) - ts.at(i, cw) - e0));
    max_kinetic = std::max(max_kinetic, ts.at(i, ck));
  }
  std::printf("  [ortho] N 12 run: |T + V - W_in - E0| <= %.2e J, max T %.3g J, %ld steps\n", drift,
              max_kinetic, r.stats.steps);
  EXPECT_GT(max_kinetic, 1.0);  // the run moves
  EXPECT_LT(drift, 1e-9 * max_kinetic);
}

// The same run in both bases (N = 4, the held crane swinging, rodas4 at rtol 1e-8): the same
// payload trajectory, and in the sines' coordinates the integrator's error estimate sees their
// round-off noise (1-ulp changes of q move qddot by 3e-8 m/s^2 at N = 4): many more steps, 40 %
// of them rejected (2 s of it: 378,832 steps against 18,598).
TEST(OrthonormalBasis, RunMatchesTheSinesInFewerSteps) {
  SimulationResult runs[2];
  for (int b = 0; b < 2; ++b) {
    CraneParams p = section_34(4);
    p.cable_damping_ratio = 0.02;
    p.basis = b == 0 ? RitzBasisKind::kSine : kOrtho;
    const CraneModel model(p);
    const HangingEquilibrium eq = model.hanging_equilibrium(10.0);
    VectorXd q = eq.q;
    q(2) = 0.1;
    runs[b] = held_run(model, q, IntegratorKind::kRodas4, 0.3, 1e-8, 1e-10);
    ASSERT_EQ(runs[b].status, SimulationStatus::kFinished) << runs[b].reason;
  }
  const TimeSeries &a = runs[0].series, &b = runs[1].series;
  ASSERT_EQ(a.rows(), b.rows());
  double diff = 0.0;
  for (const char* c : {"payload_x", "payload_y"}) {
    for (int i = 0; i < a.rows(); ++i)
      diff = std::max(diff, std::abs(a.at(i, a.column(c)) - b.at(i, b.column(c))));
  }
  std::printf("  [ortho] N 4, 0.3 s: payload difference %.2e m; steps sines %ld, orthonormal %ld\n",
              diff, runs[0].stats.steps, runs[1].stats.steps);
  EXPECT_LT(diff, 1e-9);  // both runs' error at rtol 1e-8 on a ~4 m position is ~1e-10
  EXPECT_LT(5 * runs[1].stats.steps, runs[0].stats.steps);
}

TEST(OrthonormalBasis, ModeLimitsDependOnTheBasis) {
  CraneParams p = section_34(12);
  try {
    p.validate();
    FAIL() << "12 sines were accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("plant.modes = 12"), std::string::npos) << msg;
    EXPECT_NE(msg.find("0..8"), std::string::npos) << msg;
    EXPECT_NE(msg.find("orthonormal"), std::string::npos) << msg;
  }
  p.basis = kOrtho;
  EXPECT_NO_THROW(p.validate());
  p.modes = kMaxModes + 1;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  EXPECT_THROW(parse_ritz_basis_kind("legendre"), std::invalid_argument);
  EXPECT_EQ(parse_ritz_basis_kind(to_string(kOrtho)), kOrtho);
}

}  // namespace
}  // namespace cranelab

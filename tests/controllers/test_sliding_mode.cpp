// The adaptive sliding-mode-inspired laws of thesis Chapter 4 ((4.21), (4.43), (4.46)) and the
// experimental laws (5.1), (5.2), against the rigid crane they are designed on.
//
// Plant and design model: the Section 3.4 crane with a rigid cable (modes = 0, CraneParams defaults
// otherwise). The desired coordinates are recomputed here from the trajectory (x_a,d = rho_x,d,
// phi_d = (L - rho_y,d)/r), independently of DesiredMap; M_bar, B_bar, C_bar, G_bar come from
// rigid_reduction (tests/test_rigid_reduction.cpp checks it against the N = 0 model).
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <limits>
#include <string>
#include <thread>
#include <type_traits>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "cranelab/analysis/mass_bounds.h"
#include "cranelab/controllers/sliding_mode.h"
#include "cranelab/crane_model.h"
#include "cranelab/rigid_reduction.h"

namespace cranelab {
namespace {

using Eigen::Matrix2d;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;

constexpr unsigned kSeed = 4212026;

std::string sci(double v) {
  std::ostringstream os;
  os << std::setprecision(6) << std::scientific << v;
  return os.str();
}

// Identities that are algebra on the same numbers (the 3 x 3 solve of the forward dynamics, the
// 2 x 12 regressor): round-off relative to the largest term, cond(M) ~ 1e3 -> ~1e-13; margin 100.
constexpr double kAlgebraTol = 1e-11;

CraneParams section_3_4_rigid() {
  CraneParams p;
  p.modes = 0;
  return p;
}

// Table 4.1: nine 7 s rows through these points.
QuinticTrajectory table_4_1() {
  const Vector2d pts[10] = {{0, 5}, {0, 5}, {4, 1}, {4, 1}, {3, 5},
                            {3, 5}, {-3, 4}, {-3, 4}, {0, 5}, {0, 5}};
  std::vector<TrajectorySegment> segs;
  for (int i = 0; i < 9; ++i) segs.push_back({7.0 * i, 7.0 * (i + 1), pts[i], pts[i + 1]});
  return QuinticTrajectory(segs);
}

// Desired q_a, rates, accelerations for the rigid cable, from the quintic directly.
struct Desired {
  Vector2d qa, qa_dot, qa_ddot;
};
Desired desired_qa(const CraneParams& p, double t) {
  const TrajectoryPoint tp = table_4_1().evaluate(t);
  const double r = p.winch_radius;
  return {{tp.pos(0), (p.nominal_length - tp.pos(1)) / r},
          {tp.vel(0), -tp.vel(1) / r},
          {tp.acc(0), -tp.acc(1) / r}};
}

SlidingModeConfig thesis_config() {
  SlidingModeConfig c;  // lambda = diag(16, 4), alpha = 4, K_d = 1e5 I, Gamma = I (Section 4.5)
  c.delta_theta = 550.0;
  c.delta_phi = 1.5e-4;
  return c;
}

std::unique_ptr<Controller> make(const SlidingModeConfig& c, const CraneParams& p = section_3_4_rigid()) {
  return make_sliding_mode_controller(c, p, table_4_1(), StretchModel::kNone);
}

// A random rigid-crane state inside the range of Section 4.2.3, at a time inside a moving segment.
struct State {
  double t;
  Vector3d q, qd;
};
State random_state(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  return {7.5 + 6.0 * (0.5 + 0.5 * u(rng)), Vector3d(2.0 * u(rng), 25.0 + 20.0 * u(rng), 1.2 * u(rng)),
          Vector3d(u(rng), 3.0 * u(rng), 1.5 * u(rng))};
}

// J^-T X J^-1 with J = diag(1, -r).
Matrix2d to_rho(const Matrix2d& x, double r) {
  const Matrix2d pinv = Vector2d(1.0, -1.0 / r).asDiagonal();
  return pinv * x * pinv;
}

// The law's pieces computed here from the formulas, in q_a (jac = 1) or rho_a (jac = J_ra0).
struct Surface {
  Vector2d s, acc_r, vel;
};
Surface surface(const SlidingModeConfig& c, const CraneParams& p, const State& x) {
  const Desired d = desired_qa(p, x.t);
  const Matrix2d jac = c.coordinates == SlidingCoordinates::kRhoA
                           ? Matrix2d(Vector2d(1.0, -p.winch_radius).asDiagonal())
                           : Matrix2d::Identity();
  const Matrix2d lam = c.lambda.asDiagonal();
  const Vector2d alpha(c.alpha, 0.0);
  const Vector2d e = jac * (x.q.head<2>() - d.qa), ed = jac * (x.qd.head<2>() - d.qa_dot);
  Surface out;
  out.s = ed + lam * e + alpha * x.q(2);                                             // (4.6)
  out.acc_r = jac * d.qa_ddot - 2.0 * lam * ed - lam * lam * e - alpha * x.qd(2) -   // (4.9)
              lam * alpha * x.q(2);
  out.vel = jac * x.qd.head<2>();
  return out;
}

// The law's M (M_bar or M_bar_rhorho) at a state.
Matrix2d law_mass(const SlidingModeConfig& c, const CraneParams& p, double phi, double theta) {
  const Matrix2d m = rigid_reduction(p, phi, theta, Vector3d::Zero()).m_bar;
  return c.coordinates == SlidingCoordinates::kRhoA ? to_rho(m, p.winch_radius) : m;
}

ControlOutput run(const Controller& law, const State& x, const AdaptiveVector& z,
                  AdaptiveVector* zdot = nullptr) {
  ControlOutput out;
  VectorXd zd(law.state_size());
  const VectorXd zz = z.head(law.state_size());
  law.evaluate(x.t, x.q, x.qd, zz, zd, out);
  if (zdot) zdot->head(law.state_size()) = zd;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Regressor and parameters

// W a = M_bar qdd_a,r + B_bar qd_a + C_bar qd_u + G_bar (after (4.9)), and the rho_a analogue
// (Section 4.4.3) with M_bar_rhorho = J^-T M_bar J^-1 etc. (4.26), at random states and random
// reference accelerations.
TEST(SlidingModeRegressor, RegressorTimesParametersIsTheReducedDynamics) {
  const CraneParams p = section_3_4_rigid();
  const double r = p.winch_radius;
  std::mt19937 rng(kSeed);
  SCOPED_TRACE(::testing::Message() << "seed " << kSeed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 100; ++trial) {
    const State x = random_state(rng);
    const Vector2d acc(3.0 * u(rng), 30.0 * u(rng));
    const RigidReduction red = rigid_reduction(p, x.q(1), x.q(2), x.qd);
    const Vector2d expect = red.m_bar * acc + red.b_bar * x.qd.head<2>() + red.c_bar * x.qd(2) + red.g_bar;
    const Vector2d got = sliding_regressor(acc, x.qd.head<2>(), x.qd(2)) *
                         sliding_parameter_vector(p, SlidingCoordinates::kQa, x.q, x.qd);
    EXPECT_LE((got - expect).norm(), kAlgebraTol * (expect.norm() + red.g_bar.norm()));

    const Matrix2d pinv = Vector2d(1.0, -1.0 / r).asDiagonal();
    const Vector2d rho_acc = Vector2d(1.0, -r).asDiagonal() * acc;
    const Vector2d rho_vel = Vector2d(1.0, -r).asDiagonal() * x.qd.head<2>();
    const Vector2d expect_rho = to_rho(red.m_bar, r) * rho_acc + to_rho(red.b_bar, r) * rho_vel +
                                pinv * red.c_bar * x.qd(2) + pinv * red.g_bar;
    const Vector2d got_rho = sliding_regressor(rho_acc, rho_vel, x.qd(2)) *
                             sliding_parameter_vector(p, SlidingCoordinates::kRhoA, x.q, x.qd);
    EXPECT_LE((got_rho - expect_rho).norm(), kAlgebraTol * (expect_rho.norm() + red.g_bar.norm() / r));
    // The reduced dynamics in rho_a are J^-T times those in q_a.
    EXPECT_LE((expect_rho - pinv * expect).norm(), kAlgebraTol * expect_rho.norm());
  }
}

// a_rho = T a with T = diag of p_i p_j (blocks) and p_i (columns), p = [1, -1/r]; and
// W_rho = J^-T W T^-1 when W_rho is built from rho signals (J qdd_r, J qd_a).
TEST(SlidingModeRegressor, RhoParametersAreALinearMapOfTheQaParameters) {
  const CraneParams p = section_3_4_rigid();
  const double r = p.winch_radius;
  std::mt19937 rng(kSeed + 1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const AdaptiveVector t = rho_parameter_map(r);
  const Matrix2d jac = actuated_payload_jacobian(r);
  EXPECT_EQ(jac, Matrix2d(Vector2d(1.0, -r).asDiagonal()));
  for (int trial = 0; trial < 20; ++trial) {
    const State x = random_state(rng);
    const AdaptiveVector a = sliding_parameter_vector(p, SlidingCoordinates::kQa, x.q, x.qd);
    const AdaptiveVector a_rho = sliding_parameter_vector(p, SlidingCoordinates::kRhoA, x.q, x.qd);
    EXPECT_LE((a_rho - t.cwiseProduct(a)).norm(), kAlgebraTol * a_rho.norm());
    const Vector2d acc(u(rng), 10.0 * u(rng));
    const SlidingRegressor w = sliding_regressor(acc, x.qd.head<2>(), x.qd(2));
    const SlidingRegressor w_rho = sliding_regressor(jac * acc, jac * x.qd.head<2>(), x.qd(2));
    const SlidingRegressor mapped = jac.inverse() * w * t.cwiseInverse().asDiagonal();
    EXPECT_LE((w_rho - mapped).norm(), kAlgebraTol * w_rho.norm());
  }
}

// ---------------------------------------------------------------------------------------------
// Error dynamics (4.16) and (4.38), with the plant's accelerations

class SlidingModeCoordinatesTest : public ::testing::TestWithParam<SlidingCoordinates> {};

// At random (t, q, qdot, a_hat): U from the law, qdd from the N = 0 plant, sdot from (4.7)/(4.29);
// then M sdot = W a_tilde - 1/2 (delta_theta |thd| + delta_phi |phd|) s - M lambda s + u_bar
// to round-off, with a_tilde = a_hat - a(q, qdot).
TEST_P(SlidingModeCoordinatesTest, ErrorDynamicsHoldWithThePlant) {
  const CraneParams p = section_3_4_rigid();
  const CraneModel plant(p);
  auto ws = plant.make_workspace();
  SlidingModeConfig c = thesis_config();
  c.coordinates = GetParam();
  if (c.coordinates == SlidingCoordinates::kRhoA) {
    c.delta_theta = 750.0;
    c.delta_phi = 1.5e-3;
  }
  for (const double eps : {0.0, 0.05}) {
    c.epsilon = eps;
    const auto law = make(c, p);
    const Matrix2d jac = c.coordinates == SlidingCoordinates::kRhoA
                             ? actuated_payload_jacobian(p.winch_radius)
                             : Matrix2d::Identity();
    std::mt19937 rng(kSeed + 2);
    SCOPED_TRACE(::testing::Message() << "seed " << kSeed + 2 << " epsilon " << eps);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int trial = 0; trial < 100; ++trial) {
      const State x = random_state(rng);
      const AdaptiveVector a = sliding_parameter_vector(p, c.coordinates, x.q, x.qd);
      AdaptiveVector a_hat = a;
      for (int k = 0; k < 12; ++k) a_hat(k) += 0.2 * u(rng) * (std::abs(a(k)) + 1.0);
      const ControlOutput out = run(*law, x, a_hat);
      VectorXd qdd(3);
      plant.forward_dynamics(x.q, x.qd, out.u, qdd, ws);

      const Surface sf = surface(c, p, x);
      const Desired d = desired_qa(p, x.t);
      const Matrix2d lam = c.lambda.asDiagonal();
      const Vector2d sdot = jac * (qdd.head<2>() - d.qa_ddot) +
                            lam * jac * (x.qd.head<2>() - d.qa_dot) + Vector2d(c.alpha, 0) * x.qd(2);
      const Matrix2d m = law_mass(c, p, x.q(1), x.q(2));
      const Vector2d w_at = sliding_regressor(sf.acc_r, sf.vel, x.qd(2)) * (a_hat - a);
      const double rate = *c.delta_theta * std::abs(x.qd(2)) + *c.delta_phi * std::abs(x.qd(1));
      Vector2d sat = sf.s;
      if (eps > 0) sat = sf.s.unaryExpr([eps](double v) { return std::clamp(v / eps, -1.0, 1.0); });
      const Vector2d u_bar = -c.kd * sat;
      const Vector2d lhs = m * sdot;
      const Vector2d rhs = w_at - 0.5 * rate * sf.s - m * lam * sf.s + u_bar;
      const double scale = (m * sdot).norm() + w_at.norm() + u_bar.norm() + (m * lam * sf.s).norm();
      EXPECT_LE((lhs - rhs).norm(), kAlgebraTol * scale) << "trial " << trial;
      // The passive pair is (u_bar, s).
      EXPECT_LE((out.passive_output - sf.s).norm(), kAlgebraTol * sf.s.norm());
      EXPECT_LE((out.passive_input - u_bar).norm(), kAlgebraTol * u_bar.norm());
    }
  }
}

// Vdot = s' u_bar - s' M lambda s + 1/2 s'(Mdot - (delta_theta |thd| + delta_phi |phd|) 1) s
//        - a_tilde' Gamma^-1 adot
// along the closed loop, where adot is the rate of the TRUE a along the motion: what Theorem 5
// really gives. The printed (4.19) drops the last term ("a approximately constant"); here it is
// of the same order as the others and the identity fails without it.
TEST_P(SlidingModeCoordinatesTest, StorageDerivativeIdentity) {
  const CraneParams p = section_3_4_rigid();
  const CraneModel plant(p);
  auto ws = plant.make_workspace();
  SlidingModeConfig c = thesis_config();
  c.coordinates = GetParam();
  c.kd = Vector2d(2e3, 50.0).asDiagonal();  // smaller gains: s' u_bar does not swamp the rest
  c.gamma = Eigen::Matrix<double, 12, 1>::LinSpaced(0.5, 3.0).asDiagonal();
  const auto law = make(c, p);
  const AdaptiveGain gamma_inv = c.gamma.inverse();
  std::mt19937 rng(kSeed + 3);
  SCOPED_TRACE(::testing::Message() << "seed " << kSeed + 3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);

  struct X {
    double t;
    Vector3d q, qd;
    AdaptiveVector z;
  };
  // The closed-loop vector field.
  const auto field = [&](const X& x, Vector3d& qdd, AdaptiveVector& zdot) {
    const ControlOutput out = run(*law, {x.t, x.q, x.qd}, x.z, &zdot);
    VectorXd a(3);
    plant.forward_dynamics(x.q, x.qd, out.u, a, ws);
    qdd = a;
    return out;
  };
  // d/dtau g(x + tau xdot) at tau = 0 by the 4-point central stencil (error O(h^4)); h = 1e-4 s
  // keeps the round-off eps |g| / h ~ 1e-12 |g| and the truncation ~ h^4 g^(5) negligible.
  const double h = 1e-4;
  const auto along = [&](const X& x, const Vector3d& qdd, const AdaptiveVector& zdot, auto g) {
    const auto at = [&](double tau) {
      return g(X{x.t + tau, x.q + tau * x.qd, x.qd + tau * qdd, x.z + tau * zdot});
    };
    using R = std::decay_t<decltype(g(x))>;
    const R out = (-at(2 * h) + 8.0 * at(h) - 8.0 * at(-h) + at(-2 * h)) / (12.0 * h);
    return out;
  };

  double worst = 0.0, worst_without_adot = 0.0;
  for (int trial = 0; trial < 40; ++trial) {
    const State st = random_state(rng);
    X x{st.t, st.q, st.qd, sliding_parameter_vector(p, c.coordinates, st.q, st.qd)};
    for (int k = 0; k < 12; ++k) x.z(k) += 0.3 * u(rng) * (std::abs(x.z(k)) + 1.0);
    Vector3d qdd;
    AdaptiveVector zdot;
    const ControlOutput out = field(x, qdd, zdot);

    const double vdot = along(x, qdd, zdot, [&](const X& y) {
      Vector3d a;
      AdaptiveVector b;
      return field(y, a, b).storage;
    });
    const AdaptiveVector adot = along(x, qdd, zdot, [&](const X& y) -> AdaptiveVector {
      return sliding_parameter_vector(p, c.coordinates, y.q, y.qd);
    });
    const Matrix2d mdot = along(x, qdd, zdot, [&](const X& y) -> Matrix2d {
      return law_mass(c, p, y.q(1), y.q(2));
    });
    const Vector2d s = out.passive_output;
    const Matrix2d m = law_mass(c, p, x.q(1), x.q(2));
    const AdaptiveVector a_tilde = x.z - sliding_parameter_vector(p, c.coordinates, x.q, x.qd);
    const double rate = *c.delta_theta * std::abs(x.qd(2)) + *c.delta_phi * std::abs(x.qd(1));
    const double t_supply = s.dot(out.passive_input);
    const double t_lambda = -s.dot(m * c.lambda.asDiagonal() * s);
    const double t_mdot = 0.5 * s.dot((mdot - rate * Matrix2d::Identity()) * s);
    const double t_adot = -a_tilde.dot(gamma_inv * adot);
    const double scale = std::abs(t_supply) + std::abs(t_lambda) + std::abs(t_mdot) + std::abs(t_adot);
    worst = std::max(worst, std::abs(vdot - (t_supply + t_lambda + t_mdot + t_adot)) / scale);
    worst_without_adot =
        std::max(worst_without_adot, std::abs(vdot - (t_supply + t_lambda + t_mdot)) / scale);
  }
  // FD error ~1e-12 relative (above) times the conditioning of the sum: 1e-8 is generous.
  EXPECT_LE(worst, 1e-8);
  // Without the adot term the identity is off by a sizeable fraction of the terms.
  EXPECT_GT(worst_without_adot, 1e-2);
  RecordProperty("worst_relative_residual", sci(worst));
  RecordProperty("worst_relative_residual_without_adot", sci(worst_without_adot));
}

INSTANTIATE_TEST_SUITE_P(Coordinates, SlidingModeCoordinatesTest,
                         ::testing::Values(SlidingCoordinates::kQa, SlidingCoordinates::kRhoA),
                         [](const auto& info) {
                           return info.param == SlidingCoordinates::kQa ? "qa" : "rho_a";
                         });

// The printed storage (4.17), 1/2 s' M s + 1/2 a_hat' Gamma^-1 a_tilde, is not nonnegative: at
// s = 0, a_hat = a / 2 it is -|a|^2 / 8 (Gamma = 1). The corrected storage is >= 0 there.
TEST(SlidingModeStorage, PrintedStorageCanBeNegative) {
  const CraneParams p = section_3_4_rigid();
  const State x{10.0, Vector3d(1.0, 20.0, 0.3), Vector3d(0.2, 0.5, -0.4)};
  const AdaptiveVector a = sliding_parameter_vector(p, SlidingCoordinates::kQa, x.q, x.qd);
  const AdaptiveVector a_hat = 0.5 * a;
  EXPECT_LT(0.5 * a_hat.dot(a_hat - a), 0.0);
  const auto law = make(thesis_config(), p);
  EXPECT_GE(run(*law, x, a_hat).storage, 0.5 * (a_hat - a).squaredNorm() * (1.0 - 1e-12));
}

// ---------------------------------------------------------------------------------------------
// The claims the proofs rest on

// Theorem 5's proof uses "M_bar lambda = lambda' M_bar' > 0". M_bar lambda is not symmetric
// (M_bar_12 lambda_2 != M_bar_21 lambda_1), and its symmetric part is positive definite iff
//   M11 > 0  and  4 lambda_1 lambda_2 M11 M22 > (lambda_1 + lambda_2)^2 M12^2,
// which fails for lambda = diag(16, 4) once |theta| is moderate (at theta = 0.5 for every phi).
TEST(SlidingModeClaims, MbarLambdaIsNotPositiveDefiniteAtModerateSway) {
  const CraneParams p = section_3_4_rigid();
  const Vector2d l(16.0, 4.0);
  const auto min_eig_sym = [&](double phi, double theta) {
    const Matrix2d m = rigid_reduction(p, phi, theta, Vector3d::Zero()).m_bar;
    const Matrix2d ml = m * l.asDiagonal();
    return Eigen::SelfAdjointEigenSolver<Matrix2d>(0.5 * (ml + ml.transpose())).eigenvalues()(0);
  };
  for (double phi = 1.0; phi < 49.5; phi += 4.0) {
    EXPECT_GT(min_eig_sym(phi, 0.0), 0.0) << "phi " << phi;
    EXPECT_LT(min_eig_sym(phi, 0.5), 0.0) << "phi " << phi;
  }
  // The condition decides it everywhere on a grid.
  for (double phi = 1.0; phi < 49.5; phi += 6.0)
    for (double theta = -1.5; theta <= 1.5; theta += 0.05) {
      const Matrix2d m = rigid_reduction(p, phi, theta, Vector3d::Zero()).m_bar;
      const double cond = 4 * l(0) * l(1) * m(0, 0) * m(1, 1) - std::pow(l(0) + l(1), 2) * m(0, 1) * m(0, 1);
      const double e = min_eig_sym(phi, theta);
      if (std::abs(cond) > 1e-9 * m(0, 0) * m(1, 1) * l.prod())
        EXPECT_EQ(e > 0.0, cond > 0.0) << "phi " << phi << " theta " << theta;
    }
  // M_bar itself stays positive definite there (Section 4.2.3).
  EXPECT_GT(rigid_reduction(p, 25.0, 0.5, Vector3d::Zero()).m_bar.determinant(), 0.0);
}

// Bounds on the eigenvalues of dM_bar/dtheta, dM_bar/dphi by dense sampling (independent of
// compute_mass_bounds), derivatives by central differences.
struct SampledBounds {
  double max_abs_theta = 0.0, max_abs_phi = 0.0, max_theta = -1e300, min_theta = 1e300;
};
// 4-point central differences (truncation O(h^4)): h_theta = 1e-3 rad leaves round-off
// ~eps 500 kg / 1e-3 ~ 1e-10 of dM/dtheta ~ 500; phi enters through l = L - r phi on a length
// scale m2 / (rho_c A) ~ 4e4 m, so h_phi = 0.1 rad is fine and keeps the round-off of the
// ~8e-4 derivative at ~1e-9 relative (h = 1e-6 would make it ~1e-4).
Matrix2d dmbar(const CraneParams& p, double phi, double theta, int wrt) {
  const auto m = [&](double ph, double th) { return rigid_reduction(p, ph, th, Vector3d::Zero()).m_bar; };
  const double h = wrt == 0 ? 1e-3 : 0.1;
  const auto at = [&](double k) { return wrt == 0 ? m(phi, theta + k * h) : m(phi + k * h, theta); };
  return (-at(2) + 8.0 * at(1) - 8.0 * at(-1) + at(-2)) / (12.0 * h);
}
SampledBounds sample_bounds_uncached(const CraneParams& p, bool rho) {
  SampledBounds b;
  const double phi_max = p.nominal_length / p.winch_radius;
  const int nt = 721, np = 201;
  for (int i = 1; i <= nt; ++i) {
    const double theta = -std::numbers::pi / 2 + std::numbers::pi * i / (nt + 1);
    for (int j = 1; j <= np; ++j) {
      const double phi = phi_max * j / (np + 1);
      Matrix2d dt = dmbar(p, phi, theta, 0), dp = dmbar(p, phi, theta, 1);
      if (rho) {
        dt = to_rho(dt, p.winch_radius);
        dp = to_rho(dp, p.winch_radius);
      }
      const Vector2d et = Eigen::SelfAdjointEigenSolver<Matrix2d>(dt).eigenvalues();
      const Vector2d ep = Eigen::SelfAdjointEigenSolver<Matrix2d>(dp).eigenvalues();
      b.max_abs_theta = std::max(b.max_abs_theta, et.cwiseAbs().maxCoeff());
      b.max_abs_phi = std::max(b.max_abs_phi, ep.cwiseAbs().maxCoeff());
      b.max_theta = std::max(b.max_theta, et(1));
      b.min_theta = std::min(b.min_theta, et(0));
    }
  }
  return b;
}
// Every caller uses the Section 3.4 crane: sample once per coordinate system.
SampledBounds sample_bounds(const CraneParams& p, bool rho) {
  static const SampledBounds q = sample_bounds_uncached(section_3_4_rigid(), false);
  static const SampledBounds r = sample_bounds_uncached(section_3_4_rigid(), true);
  EXPECT_EQ(p.winch_radius, section_3_4_rigid().winch_radius);
  return rho ? r : q;
}
// The grid maximum of a smooth eigenvalue lies below the true one by <= |f''| h^2 / 8: with
// f ~ 500 sin(2 theta), h = pi/722: ~1e-5 relative. A margin of 1e-3 covers it.
constexpr double kGridMargin = 1e-3;

// With delta >= max |eig| (the kAbsolute default), 1/2 s'(Mdot - (delta_theta |thd| +
// delta_phi |phd|) 1) s <= 0 at every state; with the printed signed rates it fails for thd < 0.
TEST(SlidingModeClaims, AbsoluteRatesBoundMdotSignedRatesDoNot) {
  const CraneParams p = section_3_4_rigid();
  for (const bool rho : {false, true}) {
    SCOPED_TRACE(rho ? "rho_a" : "q_a");
    const SampledBounds b = sample_bounds(p, rho);
    // dM_bar/dtheta is odd in theta for its (1,1) entry and even in (1,2): its spectrum over the
    // symmetric theta range is symmetric, so max eig = max |eig| there. The printed bound is
    // tight only because of this symmetry; the sign problem is the signed rate.
    EXPECT_NEAR(b.max_theta, -b.min_theta, 1e-6 * b.max_theta);
    const double dt = b.max_abs_theta * (1 + kGridMargin), dp = b.max_abs_phi * (1 + kGridMargin);
    std::mt19937 rng(kSeed + 4);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    int signed_violations = 0, negative_rates = 0;
    for (int trial = 0; trial < 400; ++trial) {
      const double theta = 1.5 * u(rng), phi = 25.0 + 24.0 * u(rng);
      const double thd = 2.0 * u(rng), phd = 5.0 * u(rng);
      Matrix2d mt = dmbar(p, phi, theta, 0), mp = dmbar(p, phi, theta, 1);
      if (rho) {
        mt = to_rho(mt, p.winch_radius);
        mp = to_rho(mp, p.winch_radius);
      }
      const Matrix2d mdot = mt * thd + mp * phd;
      const Matrix2d abs_form = 0.5 * (mdot - (dt * std::abs(thd) + dp * std::abs(phd)) * Matrix2d::Identity());
      EXPECT_LE(Eigen::SelfAdjointEigenSolver<Matrix2d>(abs_form).eigenvalues()(1), 0.0)
          << "theta " << theta << " phi " << phi;
      const Matrix2d signed_form = 0.5 * (mdot - (dt * thd + dp * phd) * Matrix2d::Identity());
      if (thd < 0) ++negative_rates;
      if (Eigen::SelfAdjointEigenSolver<Matrix2d>(signed_form).eigenvalues()(1) > 0.0) {
        ++signed_violations;
        EXPECT_TRUE(thd < 0 || phd < 0);
      }
    }
    // Whenever thd < 0 dominates, some s makes the signed form positive: s along the eigenvector
    // of the smallest eigenvalue of dM/dtheta gives |thd| (delta_theta - lambda_min) / 2 > 0.
    EXPECT_GE(signed_violations, negative_rates / 2);
    EXPECT_GT(signed_violations, 0);
  }
}

// The default deltas come from compute_mass_bounds and bound |eig| as the proof needs.
TEST(SlidingModeClaims, DefaultDeltasBoundTheSampledEigenvalues) {
  const CraneParams p = section_3_4_rigid();
  SlidingModeConfig c;  // deltas unset
  const Vector2d dq = resolved_sliding_deltas(c, p);
  c.coordinates = SlidingCoordinates::kRhoA;
  const Vector2d dr = resolved_sliding_deltas(c, p);
  const MassBounds mb = compute_mass_bounds(p);
  EXPECT_EQ(dq, Vector2d(mb.delta_theta, mb.delta_phi));
  EXPECT_EQ(dr, Vector2d(mb.delta_theta_rho, mb.delta_phi_rho));
  const SampledBounds bq = sample_bounds(p, false), br = sample_bounds(p, true);
  // Sampled values carry the ~1e-9 relative difference error (dmbar).
  constexpr double kFdTol = 1e-7;
  EXPECT_GE(dq(0), bq.max_abs_theta * (1 - kFdTol));
  EXPECT_GE(dq(1), bq.max_abs_phi * (1 - kFdTol));
  EXPECT_GE(dr(0), br.max_abs_theta * (1 - kFdTol));
  EXPECT_GE(dr(1), br.max_abs_phi * (1 - kFdTol));
  // ... and are not loose by more than the grid margin.
  EXPECT_LE(dq(0), bq.max_abs_theta * (1 + kGridMargin));
  EXPECT_LE(dq(1), bq.max_abs_phi * (1 + kGridMargin));
  RecordProperty("delta_theta", sci(dq(0)));
  RecordProperty("delta_phi", sci(dq(1)));
  RecordProperty("delta_theta_rho", sci(dr(0)));
  RecordProperty("delta_phi_rho", sci(dr(1)));
  // Set deltas are used as given; kGravity/kNone have no delta term.
  c.delta_theta = 1.0;
  c.delta_phi = 2.0;
  EXPECT_EQ(resolved_sliding_deltas(c, p), Vector2d(1.0, 2.0));
  c.feedforward = SlidingFeedforward::kGravity;
  EXPECT_EQ(resolved_sliding_deltas(c, p), Vector2d::Zero());
}

// Section 4.5 prints delta_phi = 1.5e-4, below the largest eigenvalue of dM_bar/dphi (~8.4e-4,
// at theta = 0, l -> L: d/dphi of M_bar11 = r cos^2(theta) d/dl[(m2 + mu l/2)^2/(m2 + mu l/3)]):
// with it, 1/2 s'(Mdot - delta_phi |phid| 1) s > 0 at theta = thetadot = 0, s = e1, phid != 0.
// (1.5e-4 would bound the largest eigenvalue, |min eig| ~1.26e-4 here, if phi paid cable out.)
// delta_theta = 550, delta_theta_rho = 750, delta_phi_rho = 1.5e-3 do bound max |eig|.
TEST(SlidingModeClaims, ThesisDeltaPhiIsBelowTheBound) {
  const CraneParams p = section_3_4_rigid();
  const SampledBounds bq = sample_bounds(p, false), br = sample_bounds(p, true);
  EXPECT_LT(1.5e-4, bq.max_abs_phi);
  const Matrix2d dphi = dmbar(p, 0.5, 0.0, 1);
  const Vector2d e1(1.0, 0.0);
  EXPECT_GT(0.5 * e1.dot((dphi - 1.5e-4 * Matrix2d::Identity()) * e1), 0.0);  // phid = 1
  EXPECT_GT(550.0, bq.max_abs_theta);
  EXPECT_GT(750.0, br.max_abs_theta);
  EXPECT_GT(1.5e-3, br.max_abs_phi);
  RecordProperty("sampled_max_abs_eig_dmbar_dphi", sci(bq.max_abs_phi));
}

// ---------------------------------------------------------------------------------------------
// The delta term and the q_a / rho_a correspondence

TEST(SlidingModeLaw, DeltaTermUsesAbsoluteOrSignedRates) {
  const CraneParams p = section_3_4_rigid();
  SlidingModeConfig c = thesis_config();
  const State x{9.0, Vector3d(0.5, 30.0, 0.2), Vector3d(0.3, -2.0, -0.7)};
  const AdaptiveVector a = sliding_parameter_vector(p, SlidingCoordinates::kQa, x.q, x.qd);
  const Vector2d s = surface(c, p, x).s;
  for (const DeltaRate dr : {DeltaRate::kAbsolute, DeltaRate::kSigned}) {
    c.delta_rate = dr;
    const ControlOutput out = run(*make(c, p), x, a);
    const double rate = dr == DeltaRate::kAbsolute ? 550.0 * 0.7 + 1.5e-4 * 2.0
                                                   : 550.0 * -0.7 + 1.5e-4 * -2.0;
    const Vector2d expect = -0.5 * rate * s;
    EXPECT_LE((out.diagnostics.segment<2>(8) - expect).norm(), kAlgebraTol * expect.norm());
    // U = W a_hat + delta term + u_bar.
    const Vector2d w_a = sliding_regressor(surface(c, p, x).acc_r, x.qd.head<2>(), x.qd(2)) * a;
    EXPECT_LE((out.u - (w_a + expect - c.kd * s)).norm(), kAlgebraTol * (w_a.norm() + (c.kd * s).norm()));
  }
}

// With lambda_rho = lambda, alpha_rho = alpha (J diagonal commutes with lambda), K_d,rho =
// J^-T K_d J^-1, Gamma_rho = T Gamma T and a_hat_rho = T a_hat, (4.43) gives the same U as
// (4.21), s_rho = J s, a_hat_rho' = T a_hat', V_rho = V -- except for the delta term: the rho law's
// term in [f, tau] is -1/2 (delta_rho ...) J' J s, not a multiple of s, so no scalar delta_rho
// reproduces -1/2 (delta ...) s.
TEST(SlidingModeLaw, RhoLawEqualsQaLawUnderTheParameterMap) {
  const CraneParams p = section_3_4_rigid();
  const double r = p.winch_radius;
  const Matrix2d jac = actuated_payload_jacobian(r), jinv = jac.inverse();
  const AdaptiveVector t = rho_parameter_map(r);
  SlidingModeConfig cq = thesis_config();
  cq.kd << 1e5, 2e3, 2e3, 3e4;  // non-diagonal: the map is general
  cq.gamma = Eigen::Matrix<double, 12, 1>::LinSpaced(0.5, 6.0).asDiagonal();
  cq.gamma(0, 3) = cq.gamma(3, 0) = 0.2;
  SlidingModeConfig cr = cq;
  cr.coordinates = SlidingCoordinates::kRhoA;
  cr.kd = jinv.transpose() * cq.kd * jinv;
  cr.gamma = t.asDiagonal() * cq.gamma * t.asDiagonal();
  cr.delta_theta = 750.0;
  cr.delta_phi = 1.5e-3;
  const auto lq = make(cq, p), lr = make(cr, p);
  SlidingModeConfig cq0 = cq, cr0 = cr;
  cq0.delta_theta = cq0.delta_phi = cr0.delta_theta = cr0.delta_phi = 0.0;
  const auto lq0 = make(cq0, p), lr0 = make(cr0, p);

  std::mt19937 rng(kSeed + 5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const State x = random_state(rng);
    AdaptiveVector z = sliding_parameter_vector(p, SlidingCoordinates::kQa, x.q, x.qd);
    for (int k = 0; k < 12; ++k) z(k) += 0.2 * u(rng) * (std::abs(z(k)) + 1.0);
    const AdaptiveVector zr = t.cwiseProduct(z);
    AdaptiveVector zdq, zdr;
    const ControlOutput oq = run(*lq0, x, z, &zdq), orho = run(*lr0, x, zr, &zdr);
    const double us = oq.u.norm() + (cq.kd * oq.passive_output).norm();
    EXPECT_LE((orho.u - oq.u).norm(), kAlgebraTol * us);
    EXPECT_LE((orho.passive_output - jac * oq.passive_output).norm(), kAlgebraTol * orho.passive_output.norm());
    EXPECT_LE((zdr - t.cwiseProduct(zdq)).norm(), kAlgebraTol * zdr.norm());
    EXPECT_NEAR(orho.storage, oq.storage, kAlgebraTol * oq.storage);
    // Supply rates agree: s_rho' u_bar_rho = s' u_bar.
    EXPECT_NEAR(orho.passive_output.dot(orho.passive_input), oq.passive_output.dot(oq.passive_input),
                kAlgebraTol * us * oq.passive_output.norm());

    // With the deltas: the difference is exactly the two delta terms.
    const ControlOutput dq = run(*lq, x, z), dr = run(*lr, x, zr);
    const Vector2d s = oq.passive_output;
    const double rq = 550.0 * std::abs(x.qd(2)) + 1.5e-4 * std::abs(x.qd(1));
    const double rr = 750.0 * std::abs(x.qd(2)) + 1.5e-3 * std::abs(x.qd(1));
    const Vector2d diff = -0.5 * (rr * jac.transpose() * jac - rq * Matrix2d::Identity()) * s;
    EXPECT_LE(((dr.u - dq.u) - diff).norm(), kAlgebraTol * (us + rr * s.norm()));
  }
}

// Section 4.5's "equivalent" rho_a parameters against the map: K_d,rho = 1e5 diag(1, 1/r^2) IS
// J^-T K_d J^-1 for K_d = 1e5 1; Gamma_rho = diag(1, 1/r^2, 1, 1/r^2, ..., 1, 1, 1, 1) is not
// T Gamma T = diag(T^2) for Gamma = 1: it carries the column factor p_j^2 only, so every entry of
// the tau row (m21, m22, b21, b22, c2, g2) adapts r^2 = 1/100 times as fast as the equivalent.
TEST(SlidingModeLaw, ThesisRhoParametersAgainstTheMap) {
  const double r = section_3_4_rigid().winch_radius;
  const Matrix2d jinv = actuated_payload_jacobian(r).inverse();
  const Matrix2d kd_thesis = 1e5 * Vector2d(1.0, 1.0 / (r * r)).asDiagonal();
  EXPECT_LE((jinv.transpose() * (1e5 * Matrix2d::Identity()) * jinv - kd_thesis).norm(),
            1e-12 * kd_thesis.norm());
  AdaptiveVector g_thesis;
  g_thesis << 1, 1 / (r * r), 1, 1 / (r * r), 1, 1 / (r * r), 1, 1 / (r * r), 1, 1, 1, 1;
  const AdaptiveVector t = rho_parameter_map(r);
  const AdaptiveVector ratio = g_thesis.cwiseQuotient(t.cwiseProduct(t));
  const int row_of[12] = {0, 0, 1, 1, 0, 0, 1, 1, 0, 1, 0, 1};
  for (int k = 0; k < 12; ++k)
    EXPECT_NEAR(ratio(k), row_of[k] == 0 ? 1.0 : r * r, 1e-12) << "entry " << k;
}

// Closed-loop consequence, Table 4.1's first move and rest (7 s .. 14 s), fixed-step RK4 on the
// N = 0 plant, deltas 0 in all runs so only Gamma differs: the rho_a law with the mapped Gamma_rho
// follows the q_a law to integration round-off; with the thesis' Gamma_rho it departs, but with
// K_d = 1e5 and Gamma ~ 1 the estimates hardly move, so the departure is tiny (reported). From
// a_hat(0) = 0 the adaptation works harder and the difference is larger.
TEST(SlidingModeLaw, ClosedLoopRhoWithMappedGainsMatchesQaLaw) {
  const CraneParams p = section_3_4_rigid();
  const CraneModel plant(p);
  auto ws = plant.make_workspace();
  const double r = p.winch_radius;
  const AdaptiveVector t = rho_parameter_map(r);
  AdaptiveVector g_thesis;
  g_thesis << 1, 1 / (r * r), 1, 1 / (r * r), 1, 1 / (r * r), 1, 1 / (r * r), 1, 1, 1, 1;

  using S = Eigen::Matrix<double, 18, 1>;
  struct Run {
    std::vector<Vector2d> u;
    double adapt = 0.0;  // max |a_hat(t) - a_hat(7)| in q_a parameters
  };
  const auto simulate = [&](const SlidingModeConfig& c) {
    const auto law = make(c, p);
    S x = S::Zero();  // phi = 0: l = 5 m = rho_y,d at rest, theta = 0
    VectorXd z(12);
    law->initialize(7.0, x.head<3>(), x.segment<3>(3), z);
    x.tail<12>() = z;
    const AdaptiveVector z0 = z;
    const bool rho = c.coordinates == SlidingCoordinates::kRhoA;
    const auto f = [&](double tt, const S& y, Vector2d* u) {
      ControlOutput out;
      VectorXd zd(12), qdd(3);
      law->evaluate(tt, y.head<3>(), y.segment<3>(3), y.tail<12>(), zd, out);
      plant.forward_dynamics(y.head<3>(), y.segment<3>(3), out.u, qdd, ws);
      if (u) *u = out.u;
      S d;
      d << y.segment<3>(3), qdd, zd;
      return d;
    };
    const double h = 5e-5;  // stiffest closed-loop rate K_d2 / M_bar22 ~ 2e4 1/s: h * 2e4 = 1
    double tt = 7.0;
    Run out;
    for (int k = 0; k < 140000; ++k) {
      Vector2d u;
      const S k1 = f(tt, x, &u), k2 = f(tt + h / 2, x + h / 2 * k1, nullptr),
              k3 = f(tt + h / 2, x + h / 2 * k2, nullptr), k4 = f(tt + h, x + h * k3, nullptr);
      if (k % 200 == 0) {
        out.u.push_back(u);
        const AdaptiveVector da = x.tail<12>() - z0;
        out.adapt = std::max(out.adapt, (rho ? da.cwiseQuotient(t) : da).cwiseAbs().maxCoeff());
      }
      x += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      tt += h;
    }
    return out;
  };
  for (const AdaptiveInit init : {AdaptiveInit::kNominal, AdaptiveInit::kZero}) {
    SlidingModeConfig cq = thesis_config();
    cq.delta_theta = cq.delta_phi = 0.0;
    cq.initial_estimate = init;
    SlidingModeConfig cr = cq, ct = cq;
    cr.coordinates = ct.coordinates = SlidingCoordinates::kRhoA;
    cr.kd = ct.kd = 1e5 * Vector2d(1.0, 1.0 / (r * r)).asDiagonal();
    cr.gamma = t.cwiseProduct(t).asDiagonal();
    ct.gamma = g_thesis.asDiagonal();
    const Run rq = simulate(cq), rr = simulate(cr), rt = simulate(ct);
    double dmap = 0.0, dthesis = 0.0, umax = 0.0;
    for (std::size_t k = 0; k < rq.u.size(); ++k) {
      dmap = std::max(dmap, (rr.u[k] - rq.u[k]).cwiseAbs().maxCoeff());
      dthesis = std::max(dthesis, (rt.u[k] - rq.u[k]).cwiseAbs().maxCoeff());
      umax = std::max(umax, rq.u[k].cwiseAbs().maxCoeff());
    }
    const std::string tag = init == AdaptiveInit::kNominal ? "nominal" : "zero";
    SCOPED_TRACE(tag);
    // Same law in other coordinates: the runs differ by accumulated round-off only.
    EXPECT_LE(dmap, 1e-9 * umax);
    // The thesis' Gamma_rho is a different law: visibly above that round-off.
    EXPECT_GT(dthesis, 100.0 * dmap);
    RecordProperty("max_input_" + tag, sci(umax));
    RecordProperty("max_input_diff_mapped_" + tag, sci(dmap));
    RecordProperty("max_input_diff_thesis_gamma_" + tag, sci(dthesis));
    RecordProperty("max_adaptation_" + tag, sci(rq.adapt));
    std::cout << "closed loop 7..14 s, a_hat(0) " << tag << ": max |U| " << umax
              << ", mapped rho vs q_a " << dmap << ", thesis Gamma_rho vs q_a " << dthesis
              << ", max |a_hat - a_hat(0)| " << rq.adapt << "\n";
  }
}

// ---------------------------------------------------------------------------------------------
// Boundary layer (4.46) and the experimental laws

// sat(s/eps) -> s/eps for eps >> |s|: the law with (K_d, eps) is the linear law with K_d / eps.
TEST(SlidingModeLaw, HugeBoundaryLayerIsTheLinearLawWithScaledGain) {
  const CraneParams p = section_3_4_rigid();
  SlidingModeConfig cb = thesis_config(), cl = thesis_config();
  cb.epsilon = 1e6;
  cl.kd = cb.kd / cb.epsilon;
  const auto lb = make(cb, p), ll = make(cl, p);
  std::mt19937 rng(kSeed + 6);
  for (int trial = 0; trial < 20; ++trial) {
    const State x = random_state(rng);
    const AdaptiveVector a = sliding_parameter_vector(p, SlidingCoordinates::kQa, x.q, x.qd);
    const ControlOutput ob = run(*lb, x, a), ol = run(*ll, x, a);
    EXPECT_LE((ob.u - ol.u).norm(), kAlgebraTol * ol.u.norm());
    EXPECT_LE((ob.passive_input - ol.passive_input).norm(), kAlgebraTol * ol.passive_input.norm());
  }
  EXPECT_EQ(lb->equation(), "(4.46)");
  EXPECT_EQ(lb->diagnostic_names().size(), 14u);
}

// Elementwise: s_1 beyond the layer saturates to sign(s_1), s_2 inside stays s_2 / eps.
TEST(SlidingModeLaw, SaturationIsElementwise) {
  const CraneParams p = section_3_4_rigid();
  SlidingModeConfig c = thesis_config();
  c.epsilon = 0.01;
  c.kd = Vector2d(1e5, 3e4).asDiagonal();
  const auto law = make(c, p);
  const double t = 10.0;
  const Desired d = desired_qa(p, t);
  for (const double sign : {1.0, -1.0}) {
    // s_1 = sign * 0.5 (far outside), s_2 = 0.004 (inside the 0.01 layer).
    const Vector3d q(d.qa(0), d.qa(1) + 0.001, 0.0);
    const Vector3d qd(d.qa_dot(0) + sign * 0.5, d.qa_dot(1), 0.0);
    const State x{t, q, qd};
    const Vector2d s = surface(c, p, x).s;
    ASSERT_NEAR(s(1), 0.004, 1e-12);
    const ControlOutput out =
        run(*law, x, sliding_parameter_vector(p, SlidingCoordinates::kQa, q, qd));
    const Vector2d sat(sign, s(1) / c.epsilon);
    EXPECT_LE((out.diagnostics.segment<2>(2) - sat).norm(), 1e-12);
    EXPECT_LE((out.passive_input + c.kd * sat).norm(), 1e-12 * (c.kd * sat).norm());
  }
}

// Non-diagonal K_d with the elementwise saturation is not a passive feedback: s' K_d sat(s) < 0
// here, which is why epsilon > 0 requires a diagonal K_d.
TEST(SlidingModeLaw, NonDiagonalGainWithSaturationIsNotPassive) {
  Matrix2d k;
  k << 1, 2, 2, 5;  // symmetric positive definite (det 1)
  const Vector2d s(10.0, -1.5);
  const Vector2d sat = s.unaryExpr([](double v) { return std::clamp(v, -1.0, 1.0); });
  EXPECT_LT(s.dot(k * sat), 0.0);
  SlidingModeConfig c = thesis_config();
  c.epsilon = 0.01;
  c.kd = 1e4 * k;
  EXPECT_THROW(make(c), std::invalid_argument);
}

// (5.1): U = -K_d s; no state, no passivity theorem.
TEST(SlidingModeLaw, ExperimentalLawWithoutFeedforward) {
  const CraneParams p = section_3_4_rigid();
  SlidingModeConfig c;
  c.feedforward = SlidingFeedforward::kNone;
  c.lambda = Vector2d(7.0, 8.0);
  c.kd = Vector2d(3.0, 2.0).asDiagonal();
  c.alpha = 3.0;
  const auto law = make(c, p);
  EXPECT_EQ(law->state_size(), 0);
  EXPECT_FALSE(law->has_passivity_theorem());
  EXPECT_EQ(law->equation(), "(5.1)");
  std::mt19937 rng(kSeed + 7);
  for (int trial = 0; trial < 20; ++trial) {
    const State x = random_state(rng);
    const ControlOutput out = run(*law, x, AdaptiveVector::Zero());
    const Vector2d s = surface(c, p, x).s;
    EXPECT_LE((out.u + c.kd * s).norm(), kAlgebraTol * (c.kd * s).norm());
    EXPECT_EQ(out.storage, 0.0);
    EXPECT_EQ(out.passive_output, Vector2d::Zero());
  }
}

// (5.2): U = G_hat - K_d s, a_hat' = -Gamma W' s with Gamma = diag(0_10, 10, 10): G_hat' = -10 s.
TEST(SlidingModeLaw, ExperimentalLawWithGravityAdaptation) {
  const CraneParams p = section_3_4_rigid();
  SlidingModeConfig c;
  c.feedforward = SlidingFeedforward::kGravity;
  c.lambda = Vector2d(7.0, 8.0);
  c.kd = Vector2d(3.0, 2.0).asDiagonal();
  c.alpha = 3.0;
  c.gamma.setZero();
  c.gamma(10, 10) = c.gamma(11, 11) = 10.0;
  const auto law = make(c, p);
  EXPECT_EQ(law->state_size(), 12);
  EXPECT_FALSE(law->has_passivity_theorem());
  EXPECT_EQ(law->equation(), "(5.2)");
  std::mt19937 rng(kSeed + 8);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const State x = random_state(rng);
    AdaptiveVector z;
    for (int k = 0; k < 12; ++k) z(k) = 100.0 * u(rng);
    AdaptiveVector zdot;
    const ControlOutput out = run(*law, x, z, &zdot);
    const Vector2d s = surface(c, p, x).s;
    EXPECT_LE((out.u - (z.tail<2>() - c.kd * s)).norm(), kAlgebraTol * (z.tail<2>().norm() + (c.kd * s).norm()));
    EXPECT_EQ(zdot.head<10>(), (Eigen::Matrix<double, 10, 1>::Zero()));
    EXPECT_LE((zdot.tail<2>() + 10.0 * s).norm(), kAlgebraTol * s.norm());
  }
}

// The adaptation (4.21) / (4.43), a_hat_dot = -Gamma W' s, against the regressor formed here, for
// a diagonal Gamma (the law's elementwise path) and a full symmetric positive definite one.
TEST(SlidingModeLaw, AdaptationIsMinusGammaRegressorTransposeS) {
  const CraneParams p = section_3_4_rigid();
  std::mt19937 rng(kSeed + 9);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  AdaptiveGain full;
  for (int i = 0; i < 12; ++i)
    for (int j = 0; j < 12; ++j) full(i, j) = u(rng);
  full = full * full.transpose() + 0.5 * AdaptiveGain::Identity();
  AdaptiveGain diagonal = AdaptiveGain::Zero();
  for (int i = 0; i < 12; ++i) diagonal(i, i) = 0.5 + 3.0 * (1.0 + u(rng));
  for (const auto coords : {SlidingCoordinates::kQa, SlidingCoordinates::kRhoA}) {
    for (const AdaptiveGain* gamma : {&diagonal, &full}) {
      SlidingModeConfig c = thesis_config();
      c.coordinates = coords;
      c.gamma = *gamma;
      const auto law = make(c, p);
      for (int trial = 0; trial < 20; ++trial) {
        const State x = random_state(rng);
        AdaptiveVector z;
        for (int k = 0; k < 12; ++k) z(k) = 100.0 * u(rng);
        AdaptiveVector zdot;
        run(*law, x, z, &zdot);
        const Surface sf = surface(c, p, x);
        const AdaptiveVector expected =
            -*gamma * (sliding_regressor(sf.acc_r, sf.vel, x.qd(2)).transpose() * sf.s);
        EXPECT_LE((zdot - expected).norm(), kAlgebraTol * (gamma->norm() * expected.norm() + 1.0))
            << (gamma == &full ? "full" : "diagonal") << " Gamma, trial " << trial;
      }
    }
  }
}

// The law keeps the desired state of its last few times in a per-thread cache. Laws on cranes of
// other cable lengths (so other phi_d) evaluated in turn at the same times, more times than the
// cache holds, a law built where a destroyed one was, and two threads evaluating one law at once:
// every output is a fresh law's, to the bit.
TEST(SlidingModeLaw, DesiredStateCacheNeverMixesLawsOrThreads) {
  std::mt19937 rng(kSeed + 11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto crane = [](double length) {
    CraneParams p = section_3_4_rigid();
    p.nominal_length = length;
    return p;
  };
  const double lengths[3] = {5.5, 6.0, 7.0};
  std::vector<State> states;
  for (int i = 0; i < 6; ++i) states.push_back(random_state(rng));
  AdaptiveVector z;
  for (int k = 0; k < 12; ++k) z(k) = 100.0 * u(rng);
  // What a law that has seen nothing else gives: one fresh law per evaluation, on a thread of its
  // own (so with an empty cache).
  const auto fresh = [&](double length, const State& x) {
    Vector2d u;
    std::thread([&] { u = run(*make(thesis_config(), crane(length)), x, z).u; }).join();
    return u;
  };
  std::vector<std::unique_ptr<Controller>> laws;
  for (const double l : lengths) laws.push_back(make(thesis_config(), crane(l)));
  for (int pass = 0; pass < 3; ++pass)
    for (const State& x : states)
      for (int i = 0; i < 3; ++i)
        EXPECT_EQ(run(*laws[i], x, z).u, fresh(lengths[i], x)) << "L = " << lengths[i];
  // A law in the place of a destroyed one, at the times that one has just been evaluated at.
  for (const State& x : states) run(*laws[0], x, z);
  laws[0].reset();
  laws[0] = make(thesis_config(), crane(6.5));
  for (const State& x : states) EXPECT_EQ(run(*laws[0], x, z).u, fresh(6.5, x));
  // Two threads, one law, interleaved times.
  std::vector<Vector2d> serial;
  for (const State& x : states) serial.push_back(fresh(lengths[1], x));
  const auto worker = [&](int offset, std::vector<Vector2d>& out) {
    for (int rep = 0; rep < 200; ++rep)
      for (std::size_t k = 0; k < states.size(); ++k)
        out[(k + offset) % states.size()] = run(*laws[1], states[(k + offset) % states.size()], z).u;
  };
  std::vector<Vector2d> a(states.size()), b(states.size());
  std::thread ta(worker, 0, std::ref(a)), tb(worker, 3, std::ref(b));
  ta.join();
  tb.join();
  for (std::size_t k = 0; k < states.size(); ++k) {
    EXPECT_EQ(a[k], serial[k]);
    EXPECT_EQ(b[k], serial[k]);
  }
}

// input_state_slope: u is affine in z with slope du/dz, and neither zdot nor the passive pair
// reads z, for every adaptive variant (q_a, rho_a, their boundary layers, (5.2)); the law without
// a state (5.1) offers none. Checked against u at a second, random z: exact for an affine map up
// to round-off.
TEST(SlidingModeLaw, InputIsAffineInTheStateWithTheOfferedSlope) {
  const CraneParams p = section_3_4_rigid();
  std::mt19937 rng(kSeed + 12);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::pair<std::string, SlidingModeConfig>> configs;
  for (const auto coords : {SlidingCoordinates::kQa, SlidingCoordinates::kRhoA}) {
    for (const double epsilon : {0.0, 0.01}) {
      SlidingModeConfig c = thesis_config();
      c.coordinates = coords;
      c.epsilon = epsilon;
      configs.emplace_back(std::string(coords == SlidingCoordinates::kQa ? "q_a" : "rho_a") +
                               (epsilon > 0.0 ? " boundary" : ""),
                           c);
    }
  }
  SlidingModeConfig gravity;
  gravity.feedforward = SlidingFeedforward::kGravity;
  gravity.gamma.setZero();
  gravity.gamma(10, 10) = gravity.gamma(11, 11) = 10.0;
  configs.emplace_back("(5.2)", gravity);
  for (const auto& [name, c] : configs) {
    const auto law = make(c, p);
    Eigen::MatrixXd slope(2, 12);
    for (int trial = 0; trial < 20; ++trial) {
      const State x = random_state(rng);
      AdaptiveVector z, z2;
      for (int k = 0; k < 12; ++k) {
        z(k) = 100.0 * u(rng);
        z2(k) = 100.0 * u(rng);
      }
      ASSERT_TRUE(law->input_state_slope(x.t, x.q, x.qd, z, slope)) << name;
      AdaptiveVector zdot, zdot2;
      const ControlOutput a = run(*law, x, z, &zdot), b = run(*law, x, z2, &zdot2);
      const Vector2d predicted = a.u + slope * (z2 - z);
      const double scale = a.u.norm() + b.u.norm() + (slope * (z2 - z)).norm();
      EXPECT_LE((b.u - predicted).norm(), kAlgebraTol * scale) << name << ", trial " << trial;
      EXPECT_EQ(zdot, zdot2) << name;
      EXPECT_EQ(a.passive_output, b.passive_output) << name;
      EXPECT_EQ(a.passive_input, b.passive_input) << name;
    }
  }
  SlidingModeConfig none;
  none.feedforward = SlidingFeedforward::kNone;
  Eigen::MatrixXd empty(2, 0);
  const State x = random_state(rng);
  EXPECT_FALSE(make(none, p)->input_state_slope(x.t, x.q, x.qd, VectorXd(0), empty));
}

// ---------------------------------------------------------------------------------------------
// States, initial estimate, plant size, validation, allocation

TEST(SlidingModeLaw, StatesAndInitialEstimate) {
  const CraneParams p = section_3_4_rigid();
  SlidingModeConfig c = thesis_config();
  const Vector3d q(0.1, 3.0, 0.2), qd(0.5, -1.0, 0.3);
  for (const auto coords : {SlidingCoordinates::kQa, SlidingCoordinates::kRhoA}) {
    c.coordinates = coords;
    c.initial_estimate = AdaptiveInit::kNominal;
    const auto law = make(c, p);
    ASSERT_EQ(law->state_size(), 12);
    const auto names = law->state_names();
    ASSERT_EQ(names.size(), 12u);
    EXPECT_EQ(names[0].name, coords == SlidingCoordinates::kQa ? "a_hat_m11" : "a_hat_rho_m11");
    EXPECT_EQ(names[11].unit, coords == SlidingCoordinates::kQa ? "N m" : "N");
    VectorXd z(12);
    law->initialize(0.0, q, qd, z);
    EXPECT_EQ(AdaptiveVector(z), sliding_parameter_vector(p, coords, q, qd));
    c.initial_estimate = AdaptiveInit::kZero;
    make(c, p)->initialize(0.0, q, qd, z);
    EXPECT_EQ(z, VectorXd::Zero(12));
  }
  // Diagnostics match their names.
  const auto law = make(thesis_config(), p);
  ControlOutput out;
  VectorXd zd(12);
  law->evaluate(1.0, q, qd, VectorXd::Zero(12), zd, out);
  EXPECT_EQ(static_cast<std::size_t>(out.diagnostics.size()), law->diagnostic_names().size());
  EXPECT_LE(law->diagnostic_names().size(), static_cast<std::size_t>(kMaxDiagnostics));
  std::vector<double> bp;
  law->append_breakpoints(bp);
  EXPECT_EQ(bp.size(), 10u);
}

// The law reads q(0..2), qdot(0..2) of a plant with any number of axial modes.
TEST(SlidingModeLaw, ReadsOnlyTheRigidCoordinatesOfAFlexiblePlant) {
  const CraneParams p = section_3_4_rigid();
  const auto law = make(thesis_config(), p);
  EXPECT_NO_THROW(law->check_plant(3));
  EXPECT_NO_THROW(law->check_plant(3 + 4));
  EXPECT_THROW(law->check_plant(2), std::invalid_argument);
  EXPECT_THROW(law->check_plant(4 + kMaxModes), std::invalid_argument);
  VectorXd q5(5), qd5(5);
  q5 << 0.3, 10.0, 0.1, 1e-3, -2e-4;
  qd5 << 0.1, 0.2, 0.3, 0.5, 0.7;
  const VectorXd z = sliding_parameter_vector(p, SlidingCoordinates::kQa, q5.head<3>(), qd5.head<3>());
  ControlOutput o5, o3;
  VectorXd zd5(12), zd3(12);
  law->evaluate(8.0, q5, qd5, z, zd5, o5);
  law->evaluate(8.0, q5.head(3), qd5.head(3), z, zd3, o3);
  EXPECT_EQ(o5.u, o3.u);
  EXPECT_EQ(zd5, zd3);
}

// kStatic desired coordinates need a flexible design model.
TEST(SlidingModeLaw, StaticStretchNeedsModes) {
  CraneParams p = section_3_4_rigid();
  EXPECT_THROW(make_sliding_mode_controller(thesis_config(), p, table_4_1(), StretchModel::kStatic),
               std::invalid_argument);
  p.modes = 2;
  const auto law = make_sliding_mode_controller(thesis_config(), p, table_4_1(), StretchModel::kStatic);
  ControlOutput out;
  VectorXd zd(12), q(5), qd(5);
  q << 0, 0, 0, 0, 0;
  qd.setZero();
  law->evaluate(1.0, q, qd, VectorXd::Zero(12), zd, out);
  EXPECT_TRUE(out.u.allFinite());
  // At rest at phi = 0 the static stretch makes phi_d > 0 (less unstretched cable is paid out).
  EXPECT_LT(out.diagnostics(3), 0.0);  // qtilde_phi = 0 - phi_d
}

void expect_throw_naming(const SlidingModeConfig& c, const std::string& key, const std::string& value) {
  try {
    make(c);
    ADD_FAILURE() << "no exception for " << key;
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find(key), std::string::npos) << msg;
    EXPECT_NE(msg.find(value), std::string::npos) << msg;
  }
}

TEST(SlidingModeLaw, InvalidConfigsThrowNamingTheKey) {
  SlidingModeConfig c = thesis_config();
  c.lambda = Vector2d(16.0, -2.0);
  expect_throw_naming(c, "lambda", "-2");
  c = thesis_config();
  c.lambda(0) = 0.0;
  expect_throw_naming(c, "lambda", "0");
  c = thesis_config();
  c.alpha = std::nan("");
  expect_throw_naming(c, "alpha", "nan");
  c = thesis_config();
  c.kd(0, 1) = 5.0;
  expect_throw_naming(c, "kd", "5");
  c = thesis_config();
  c.kd(1, 1) = -3.0;
  expect_throw_naming(c, "kd", "-3");
  c = thesis_config();
  c.gamma(2, 5) = 0.5;
  expect_throw_naming(c, "gamma", "0.5");
  c = thesis_config();
  c.gamma(4, 4) = 0.0;  // PSD: fine for (5.2), not for the full law
  expect_throw_naming(c, "gamma", "positive definite");
  c.feedforward = SlidingFeedforward::kGravity;
  EXPECT_NO_THROW(make(c));
  c.gamma(4, 4) = -1.0;
  expect_throw_naming(c, "gamma", "-1");
  c = thesis_config();
  c.epsilon = -0.01;
  expect_throw_naming(c, "epsilon", "-0.01");
  c = thesis_config();
  c.delta_theta = -1.0;
  expect_throw_naming(c, "delta_theta", "-1");
  c = thesis_config();
  c.delta_phi = std::numeric_limits<double>::infinity();
  expect_throw_naming(c, "delta_phi", "inf");
  c = thesis_config();
  c.epsilon = 0.01;
  c.kd(0, 1) = c.kd(1, 0) = 10.0;
  expect_throw_naming(c, "kd", "diagonal");
  // The design model is validated too.
  CraneParams bad = section_3_4_rigid();
  bad.winch_radius = -1.0;
  EXPECT_THROW(make(thesis_config(), bad), std::invalid_argument);
}

TEST(SlidingModeLaw, EvaluateDoesNotAllocate) {
  const CraneParams p = section_3_4_rigid();
  std::vector<SlidingModeConfig> configs;
  SlidingModeConfig c = thesis_config();
  configs.push_back(c);
  c.epsilon = 0.01;
  configs.push_back(c);
  c.coordinates = SlidingCoordinates::kRhoA;
  configs.push_back(c);
  c.feedforward = SlidingFeedforward::kGravity;
  configs.push_back(c);
  c.feedforward = SlidingFeedforward::kNone;
  configs.push_back(c);
  for (const auto& cfg : configs) {
    const auto law = make(cfg, p);
    VectorXd q(5), qd(5), z(law->state_size()), zd(law->state_size());
    q << 0.3, 10.0, 0.1, 0.0, 0.0;
    qd << 0.1, 0.2, 0.3, 0.0, 0.0;
    law->initialize(0.0, q, qd, z);
    ControlOutput out;
    AllocationCount count;
    for (double t = 0.0; t < 63.0; t += 0.7) law->evaluate(t, q, qd, z, zd, out);
    EXPECT_EQ(count.stop(), 0) << law->equation();
  }
}

}  // namespace
}  // namespace cranelab

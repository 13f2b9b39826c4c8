// The rigid-cable reduction (4.4) against the N = 0 model it is derived from.
#include <cmath>
#include <bit>
#include <cstdint>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include <Eigen/LU>
#include <gtest/gtest.h>

#include "cranelab/crane_model.h"
#include "cranelab/rigid_reduction.h"
#include "sin_cos.h"

namespace cranelab {
namespace {

// The reduction is algebra on the same numbers: round-off of sums of terms up to ~m2 g r l.
constexpr double kRelTol = 1e-11;

CraneParams rigid_params(double density) {
  CraneParams p;
  p.modes = 0;
  p.cable_density = density;
  p.sway_damping = 0.3;  // non-zero so the c_theta term of C_bar is exercised
  return p;
}

class RigidReductionTest : public ::testing::TestWithParam<double> {};

TEST_P(RigidReductionTest, ReproducesTheRigidDynamics) {
  const CraneParams p = rigid_params(GetParam());
  const CraneModel model(p);
  auto ws = model.make_workspace();
  const unsigned seed = 20261214;
  SCOPED_TRACE(::testing::Message() << "seed " << seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::Vector3d q(uni(rng), 20.0 + 19.0 * uni(rng), 1.4 * uni(rng));
    Eigen::Vector3d qd(uni(rng), 5.0 * uni(rng), 2.0 * uni(rng));
    const Eigen::Vector2d u(1000.0 * uni(rng), 500.0 * uni(rng));
    Eigen::VectorXd qdd(3);
    model.forward_dynamics(q, qd, u, qdd, ws);
    const RigidReduction red = rigid_reduction(p, q(1), q(2), qd);

    Eigen::MatrixXd m(3, 3);
    model.mass_matrix(q, m, ws);
    EXPECT_LE((red.mass - m).norm(), kRelTol * m.norm());

    Eigen::VectorXd f_non(3);
    model.nonlinear_forces(q, qd, f_non, ws);
    const Eigen::Vector3d f_red = red.c_non * qd + red.g_non;
    EXPECT_LE((f_red - f_non).norm(), kRelTol * (f_non.norm() + m.norm()));

    // (4.4): M_bar qdd_a + B_bar qd_a + C_bar qd_u + G_bar = U.
    const Eigen::Vector2d lhs = red.m_bar * qdd.head<2>() + red.b_bar * qd.head<2>() +
                                red.c_bar * qd(2) + red.g_bar;
    const double scale = u.norm() + red.g_bar.norm() + (red.m_bar * qdd.head<2>()).norm();
    EXPECT_LE((lhs - u).norm(), kRelTol * scale) << "trial " << trial;
    EXPECT_GT(red.m_bar.determinant(), 0.0);
  }
}

// Massless cable (Chapter 5) and the Section 3.4 cable.
INSTANTIATE_TEST_SUITE_P(Densities, RigidReductionTest, ::testing::Values(0.0, 1000.0, 5e6));

// The sign of G_bar: with the payload hanging still at theta > 0 the printed (4.4) form
// -M_13/M_33 G_n3 - G_n1 gives the wrong trolley force to hold the state.
TEST(RigidReduction, GravityTermSignMatchesTheDynamics) {
  const CraneParams p = rigid_params(1000.0);
  const CraneModel model(p);
  auto ws = model.make_workspace();
  const Eigen::Vector3d q(0.0, 5.0, 0.3), qd = Eigen::Vector3d::Zero();
  const RigidReduction red = rigid_reduction(p, q(1), q(2), qd);
  // U = G_bar makes qdd_a = 0 at rest.
  Eigen::VectorXd qdd(3);
  model.forward_dynamics(q, qd, red.g_bar, qdd, ws);
  EXPECT_NEAR(qdd(0), 0.0, 1e-12);
  EXPECT_NEAR(qdd(1), 0.0, 1e-12);
  // The printed sign gives a non-zero trolley acceleration of order g.
  const double printed_g1 = -red.mass(0, 2) / red.mass(2, 2) * red.g_non(2) - red.g_non(0);
  model.forward_dynamics(q, qd, Eigen::Vector2d(printed_g1, red.g_bar(1)), qdd, ws);
  EXPECT_GT(std::abs(qdd(0)), 0.1 * p.gravity * std::sin(q(2)));
}

// The sway angle's sin and cos, remembered for the last angle per thread (src/sin_cos.h): the
// library's own values for every angle in any order, repeats, -0 and +0, and non-finite angles;
// and two threads asking at once get their own angles' values.
TEST(SinCos, EqualsTheLibrarysValuesWhateverWasAskedBefore) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  std::vector<double> angles = {0.0, -0.0, 0.0, 1.0, 1.0, -1.0, -0.0, -0.0, 3.0,
                                std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::quiet_NaN(), 0.5};
  for (int i = 0; i < 50; ++i) {
    const double a = u(rng);
    angles.insert(angles.end(), {a, a, -a});
  }
  const auto same = [](double x, double y) {
    return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y) ||
           (std::isnan(x) && std::isnan(y));
  };
  for (const double a : angles) {
    double s = 0.0, c = 0.0;
    detail::sin_cos(a, s, c);
    EXPECT_TRUE(same(s, std::sin(a))) << a;
    EXPECT_TRUE(same(c, std::cos(a))) << a;
  }
  bool ok[2] = {true, true};
  const auto worker = [&](int k) {
    for (int rep = 0; rep < 2000; ++rep) {
      const double a = k == 0 ? 0.25 + 1e-3 * (rep % 3) : -1.5 - 1e-3 * (rep % 5);
      double s = 0.0, c = 0.0;
      detail::sin_cos(a, s, c);
      ok[k] = ok[k] && same(s, std::sin(a)) && same(c, std::cos(a));
    }
  };
  std::thread t0(worker, 0), t1(worker, 1);
  t0.join();
  t1.join();
  EXPECT_TRUE(ok[0]);
  EXPECT_TRUE(ok[1]);
}

}  // namespace
}  // namespace cranelab

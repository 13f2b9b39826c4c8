// Theorem 5 along a closed-loop run (thesis Section 4.3.3): the adaptive sliding-mode law (4.21) on
// its nominal rigid plant, with the thesis' gains, through the Simulator. Along the run the storage
// V = 1/2 s' M_bar s + 1/2 a_tilde' Gamma^-1 a_tilde obeys, exactly,
//
//   V(T) - V(0) = int s'u_bar - int s' M_bar lambda s + 1/2 int s'(Mdot_bar - delta(|rates|) 1) s
//                 - int a_tilde' Gamma^-1 adot,
//
// the last term being what "a approximately constant" drops from (4.19). The test integrates every
// term from the rows (trapezoidal rule), checks the balance closes, and measures by how much
// Theorem 5's inequality int s'u_bar >= -V(0) is violated and which term violates it, instead of
// asserting an inequality the run does not satisfy.
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <gtest/gtest.h>

#include "cranelab/analysis/mass_bounds.h"
#include "cranelab/controllers/sliding_mode.h"
#include "cranelab/scenario.h"
#include "cranelab/simulator.h"

namespace cranelab {
namespace {

constexpr const char* kScenario = R"(
[plant]
modes = 0
nominal_length = 5.5
[initial]
type = "trajectory_start"
[trajectory]
table = [[0, 0.5, 0, 5, 0, 5], [0.5, 3.5, 0, 5, 1.5, 3.5], [3.5, 4, 1.5, 3.5, 1.5, 3.5]]
[controller]
law = "asmc_qa"
lambda = [16, 4]
alpha = 4
kd = [1e5, 1e5]
gamma = 1.0
[simulation]
duration = 4
integrator = "cvode"
rtol = 1e-11
atol = 1e-12
[output]
interval = 1e-4
)";

TEST(PassivityAlongRuns, Theorem5BalanceClosesAndTheDroppedTermIsTheViolation) {
  const Scenario sc = parse_scenario(kScenario, "theorem5.toml");
  const SimulationResult r = simulate_scenario(sc);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  const TimeSeries& ts = r.series;
  const CraneParams& design = sc.controller.design;
  const SlidingModeConfig& cfg = sc.controller.sliding;
  const Eigen::Vector2d delta = resolved_sliding_deltas(cfg, design);
  const int rows = ts.rows();
  auto col = [&](const std::string& name) {
    const int c = ts.column(name);
    EXPECT_GE(c, 0) << name;
    return c;
  };
  const int ct = col("t"), cx = col("x_a"), cp = col("phi"), cth = col("theta"), cxd = col("xdot_a"),
            cpd = col("phidot"), ctd = col("thetadot"), cs1 = col("s_1"), cs2 = col("s_2"),
            cu1 = col("u_bar_f"), cu2 = col("u_bar_tau"), cv = col("storage"), csup = col("supply");
  const int ca = ts.column(std::string("a_hat_m11"));  // the 12 estimates, in a's order
  ASSERT_GE(ca, 0);

  // Per row: the true a, the integrands.
  std::vector<AdaptiveVector> a(rows), a_hat(rows);
  std::vector<double> supply(rows), lam(rows), dlt(rows), t(rows);
  for (int i = 0; i < rows; ++i) {
    t[i] = ts.at(i, ct);
    const Eigen::Vector3d q(ts.at(i, cx), ts.at(i, cp), ts.at(i, cth));
    const Eigen::Vector3d qd(ts.at(i, cxd), ts.at(i, cpd), ts.at(i, ctd));
    a[i] = sliding_parameter_vector(design, SlidingCoordinates::kQa, q, qd);
    for (int k = 0; k < 12; ++k) a_hat[i](k) = ts.at(i, ca + k);
    const Eigen::Vector2d s(ts.at(i, cs1), ts.at(i, cs2)), ub(ts.at(i, cu1), ts.at(i, cu2));
    const MassMatrixDerivatives m = mass_matrix_derivatives(design, q(1), q(2));
    const Eigen::Matrix2d mdot = m.d_theta * qd(2) + m.d_phi * qd(1);
    supply[i] = s.dot(ub);
    lam[i] = s.dot(m.m_bar * cfg.lambda.asDiagonal() * s);
    dlt[i] = 0.5 * (s.dot(mdot * s) - (delta(0) * std::abs(qd(2)) + delta(1) * std::abs(qd(1))) * s.squaredNorm());
  }
  // a_tilde' Gamma^-1 adot, adot by central differences of the rows (one-sided at the ends).
  std::vector<double> drift(rows);
  for (int i = 0; i < rows; ++i) {
    const int lo = std::max(0, i - 1), hi = std::min(rows - 1, i + 1);
    const AdaptiveVector adot = (a[hi] - a[lo]) / (t[hi] - t[lo]);
    drift[i] = (a_hat[i] - a[i]).dot(cfg.gamma.llt().solve(adot));
  }
  auto integral = [&](const std::vector<double>& f) {
    double acc = 0.0;
    for (int i = 1; i < rows; ++i) acc += 0.5 * (t[i] - t[i - 1]) * (f[i] + f[i - 1]);
    return acc;
  };
  auto integral_abs = [&](const std::vector<double>& f) {
    double acc = 0.0;
    for (int i = 1; i < rows; ++i) acc += 0.5 * (t[i] - t[i - 1]) * (std::abs(f[i]) + std::abs(f[i - 1]));
    return acc;
  };
  const double dv = ts.at(rows - 1, cv) - ts.at(0, cv);
  const double i_supply = integral(supply), i_lam = integral(lam), i_dlt = integral(dlt),
               i_drift = integral(drift);
  const double residual = dv - (i_supply - i_lam + i_dlt - i_drift);
  const double scale = integral_abs(supply) + integral_abs(lam) + integral_abs(dlt) + integral_abs(drift) + std::abs(dv);
  std::printf("[ theorem 5 ] V(T) - V(0) = %.6g J; int s'u_bar = %.6g, int s'M lambda s = %.6g, "
              "1/2 int s'(Mdot - delta)s = %.6g, int a_tilde' Gamma^-1 adot = %.6g; residual %.3g "
              "(scale %.3g)\n",
              dv, i_supply, i_lam, i_dlt, i_drift, residual, scale);
  // The supply column is the simulator's own quadrature of s'u_bar: the rows' trapezoid agrees.
  EXPECT_NEAR(ts.at(rows - 1, csup), i_supply, 1e-3 * integral_abs(supply) + 1e-12);
  // The balance closes: rows every 1e-4 s on a loop whose fastest pole is ~2e4 1/s; the trapezoid
  // and the differenced adot err at O(dt^2 f'') -- 1e-3 of the terms' total is a generous bound.
  EXPECT_LE(std::abs(residual), 1e-3 * scale);
  // Without the dropped term it does not: the term is not small, it is the budget.
  EXPECT_GT(std::abs(residual - i_drift), 10.0 * std::abs(residual));
  // Theorem 5's inequality int s'u_bar >= -V(0) is violated along this run (V(0) = 0 at the
  // nominal initial estimate), and the storage grows although the feedback only dissipates: the
  // growth is the a_tilde' Gamma^-1 adot term.
  const double v0 = ts.at(0, cv);
  std::printf("[ theorem 5 ] passivity margin int s'u_bar + V(0) = %.6g J (violated if < 0)\n",
              i_supply + v0);
  EXPECT_LT(i_supply + v0, 0.0);
  EXPECT_GT(dv, 0.0);
  // -int a_tilde' Gamma^-1 adot is what feeds the storage: (nearly) all of its growth.
  EXPECT_GT(-i_drift, 0.99 * dv);
}

}  // namespace
}  // namespace cranelab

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
// asserting an inequality the run does not satisfy. The Theorem 3 tests below do the same for the
// mu-tip law (3.18) and its storage nu (3.13).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "cranelab/analysis/mass_bounds.h"
#include "cranelab/controllers/massive_payload.h"
#include "cranelab/controllers/mu_tip.h"
#include "cranelab/controllers/payload_jacobians.h"
#include "cranelab/controllers/sliding_mode.h"
#include "cranelab/crane_model.h"
#include "cranelab/scenario.h"
#include "cranelab/simulator.h"
#include "cranelab/trajectory.h"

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

// ---------------------------------------------------------------------------------------------
// Theorem 3 along closed-loop runs (thesis Section 3.3.2): the mu-tip law (3.18) on its nominal
// plant (design model = plant, N = 2, the Section 3.4 crane with L = 5.5 m and the axial modes
// damped at 5 % modal, a symmetric positive definite D_ee: not the thesis' indefinite one), thesis
// gains (mu = 0.95, Lambda = I, K_d = 1e4 I), the desired payload at rest at [0, 5] m and the crane
// started off it, so that nu(0) > 0. With w = tau_hat_c - tau_hat_r = -K_d s_mu (the law's input),
//
//   nu(T) - nu(0) = int s_mu'w - (1 - mu) int qtilde_e_dot' D_hat_ee qtilde_e_dot + R,
//
// D_hat_ee = diag(c_theta, D_ee), qtilde_e = [theta - 0, q_e - q_e,d], q_e,d the static stretch at
// the desired length and its rate (DesiredMap, as the law uses them). (3.16) says R = 0; R is what
// the theorem's approximations drop. It splits exactly along the proof's two halves, nu = nu_rho +
// nu_e with nu_rho = 1/2 e'M_rhorho e, e = rhodot - rhodot_r (so nu_e = (1 - mu)(T_e + V_e)):
//
//   R_rho = nu_rho(T) - nu_rho(0) - int e'w                          ((3.11), from (3.4))
//   R_e   = nu_e(T) - nu_e(0) + (1 - mu) int qtilde_e_dot'J_flex'w + (the damping term)   ((3.12))
//   R_s   = int (e - (1 - mu) J_flex qtilde_e_dot - s_mu)'w        ((3.15), J_flex,d ~ J_flex)
//
// R_s = 0 for a desired payload at rest (qbar_e,d_dot = 0). R_rho is recomputed from the plant:
// it is int e'r_rho + e'(C_rho + Mdot_rhorho / 2)e, r_rho = M_rhorho rhoddot - C_rho rhodot - G_rho
// - tau_hat_c the residual of the massive-payload equation (3.4) on the plant (2.6). R_e contains
// R_J = -(1 - mu) int qtilde_e_dot'(J_flex - J_flex,d)' tau_hat_r, which (3.12) drops by writing
// J_flex'(tau_c - tau_r) for J_flex' tau_c - J_flex,d' tau_r; at theta_d = 0 it is about
// -(1 - mu) times the change of the sway's gravity potential m2 g P_l (1 - cos theta), which nu
// (K_hat_ee = diag(0, K_ee)) does not contain. Integrals: trapezoid over rows 1e-4 s apart; the
// error is estimated by Richardson (rows 2e-4 s apart) and checked against the simulator's own
// quadratures of s'w and of qdot'D qdot, which it integrates with the state.

// The trapezoid's error next to the Richardson estimate: the estimate is the leading h^2 term for
// an integrand smooth on the grid (the fastest transient, the trolley or drum yanked by K_d, has a
// time constant of ~1 ms = 10 rows); twice it covers the next order. The simulator's quadratures
// are integrated with the state at rtol 1e-10 on terms of at most ~30 J: 1e-8 J covers them.
constexpr double kRichardsonFactor = 2.0;
constexpr double kSimulatorQuadrature = 1e-8;  // [J]
// Central difference of M_rhorho(q) along qdot, step 1e-6 s: round-off 1e-16 * 525 kg / 1e-6 s ~
// 5e-8 kg/s on |e|^2 <= 0.1 m^2/s^2, integrated over <= 16 s.
constexpr double kMassRateDifference = 1e-7;  // [J]
// (3.15) with qbar_e,d_dot = 0 holds to round-off on O(1) m/s terms.
constexpr double kRoundOffVelocity = 1e-12;  // [m/s]

struct Theorem3Run {
  std::string label;
  double theta_max = 0.0;
  double nu0 = 0.0, nu_end = 0.0, nu_max = 0.0, t_nu_max = 0.0;  // [J], [s]
  double supply = 0.0, supply_sim = 0.0;    // int s_mu'w [J]: rows, simulator
  // (1 - mu) int qtilde'D_hat qtilde [J]: rows, and (1 - mu) times the simulator's W_diss
  double damping = 0.0, damping_sim = 0.0;
  double residual = 0.0, residual_max = 0.0;  // R at T and max |R(t)| [J]
  double rigid = 0.0, flexible = 0.0, filtered = 0.0, dropped_jflex = 0.0;  // R_rho, R_e, R_s, R_J
  double rigid_max = 0.0, flexible_max = 0.0, jflex_max = 0.0;  // max_t |R_rho|, |R_e|, |R_J|
  // Means over the second half of the run (several sway periods), where R(t) oscillates with it.
  double mean_residual = 0.0, mean_rigid = 0.0, mean_flexible = 0.0, mean_jflex = 0.0;
  // The sway's gravity potential V_s = V_g(q) - V_g(q at theta = 0), which nu does not contain:
  // max over t of (1 - mu) V_s and of |R_J(t) + (1 - mu)(V_s(t) - V_s(0))| [J].
  double sway_potential_max = 0.0, sway_potential_gap = 0.0;
  double rigid_plant = 0.0;  // R_rho from the plant's (3.4) residual [J]
  double r_rho_max = 0.0;    // max |r_rho| [N]
  double quadrature = 0.0;   // estimated trapezoid error of R [J]
  double quadrature_supply = 0.0, quadrature_damping = 0.0, quadrature_rigid = 0.0;
  double identity_315 = 0.0;  // max over rows of the (3.15) gap minus its expected value [m/s]
  double passivity_margin() const { return supply + nu0; }  // (3.17) holds iff >= 0
  // The theorem's terms: int s'w, the damping term and nu(T) - nu(0), in magnitude.
  double scale() const { return std::abs(supply) + std::abs(damping) + std::abs(nu_end - nu0); }
};

// Section 3.4 crane (every value written out: a changed CraneParams default cannot move the test)
// with the given winch mass, started at q = (the desired start) + q_offset, q = [x_a, phi, theta,
// q_e1, q_e2]; phi = -1 rad pays out 0.1 m of cable.
std::string theorem3_scenario(const std::string& q_offset, double winch_mass, double duration) {
  return fmt::format(R"(
[plant]
trolley_mass = 5
payload_mass = 500
winch_mass = {}
winch_radius = 0.1
cable_youngs_modulus = 20e9
cable_density = 1000
cable_radius = 0.002
nominal_length = 5.5
gravity = 9.81
sway_damping = 1e-12
modes = 2
cable_damping_ratio = 0.05
[initial]
type = "trajectory_start"
q_offset = [{}]
[trajectory]
table = [[0, {}, 0, 5, 0, 5]]
stretch = "static"
[controller]
law = "mu_tip"
mu = 0.95
lambda = [1.0, 1.0]
kd = [1e4, 1e4]
[simulation]
duration = {}
integrator = "dopri5"
rtol = 1e-10
atol = 1e-12
[output]
interval = 1e-4
)",
                     winch_mass, q_offset, duration, duration);
}

Theorem3Run measure_theorem3(const std::string& label, const std::string& scenario_text) {
  const Scenario sc = parse_scenario(scenario_text, label + ".toml");
  const SimulationResult r = simulate_scenario(sc);
  EXPECT_EQ(r.status, SimulationStatus::kFinished) << label << ": " << r.reason;
  const TimeSeries& ts = r.series;
  const CraneParams& design = sc.controller.design;
  const MuTipConfig& cfg = sc.controller.mu_tip;
  const double mu = cfg.mu;
  const int n = design.modes, dof = 3 + n, rows = ts.rows();
  const CraneModel model(design);
  const MassivePayload massive(design);
  const PayloadJacobians jacobians(design);
  const QuinticTrajectory trajectory(sc.trajectory);
  const DesiredMap desired(design, sc.stretch);
  const Eigen::MatrixXd d_hat = model.damping_matrix().bottomRightCorner(1 + n, 1 + n);
  auto col = [&](const std::string& name) {
    const int c = ts.column(name);
    EXPECT_GE(c, 0) << name;
    return c;
  };
  std::vector<int> cq, cqd;
  for (const char* name : {"x_a", "phi", "theta"}) cq.push_back(col(name));
  for (const char* name : {"xdot_a", "phidot", "thetadot"}) cqd.push_back(col(name));
  for (int k = 1; k <= n; ++k) cq.push_back(col(fmt::format("q_e{}", k)));
  for (int k = 1; k <= n; ++k) cqd.push_back(col(fmt::format("qdot_e{}", k)));
  const int ct = col("t"), cz1 = col("rho_tilde_mu_x"), cz2 = col("rho_tilde_mu_y"),
            cs1 = col("s_mu_x"), cs2 = col("s_mu_y"), cw1 = col("passive_input_1"),
            cw2 = col("passive_input_2"), ctr1 = col("tau_hat_r_x"), ctr2 = col("tau_hat_r_y"),
            ctc1 = col("tau_hat_c_x"), ctc2 = col("tau_hat_c_y"), cf = col("f"), ctau = col("tau"),
            cv = col("storage"), csup = col("supply"), cdiss = col("dissipated");

  Theorem3Run out;
  out.label = label;
  std::vector<double> t(rows), nu(rows), nu_rho(rows), supply(rows), damping(rows), rigid(rows),
      flexible(rows), filtered(rows), jflex(rows), rigid_plant(rows), sway_potential(rows);
  Eigen::VectorXd q(dof), qdot(dof), qddot(dof), q_d(dof), qbar_d_dot(1 + n);
  CraneModel::Workspace ws = model.make_workspace();
  for (int i = 0; i < rows; ++i) {
    t[i] = ts.at(i, ct);
    for (int k = 0; k < dof; ++k) q(k) = ts.at(i, cq[k]), qdot(k) = ts.at(i, cqd[k]);
    const Eigen::Vector2d z(ts.at(i, cz1), ts.at(i, cz2)), s(ts.at(i, cs1), ts.at(i, cs2)),
        w(ts.at(i, cw1), ts.at(i, cw2)), tau_r(ts.at(i, ctr1), ts.at(i, ctr2)),
        tau_c(ts.at(i, ctc1), ts.at(i, ctc2));
    DesiredState d;
    desired.evaluate(trajectory.evaluate(t[i]), d);
    q_d << d.qa, 0.0, d.qe;  // theta_d = 0
    qbar_d_dot << 0.0, d.qe_dot;
    const Eigen::VectorXd qtilde_dot = qdot.tail(1 + n) - qbar_d_dot;
    const Eigen::Vector2d rhodot = model.payload_velocity(q, qdot);
    const Eigen::Vector2d e = rhodot - (d.rho.vel - cfg.lambda * z);
    PayloadTerms pt;
    massive.payload_terms(q, qdot, pt);
    FlexJacobian jf, jf_d, jf_rate;
    jacobians.scaled_flex(q, 1.0, FlexJacobianForm::kConsistent, jf);
    jacobians.scaled_flex(q_d, 1.0, FlexJacobianForm::kConsistent, jf_d);
    const Eigen::Vector2d gap = e - (1.0 - mu) * jf * qtilde_dot - s;
    out.identity_315 = std::max(out.identity_315,
                                (gap - (1.0 - mu) * (jf - jf_d) * qbar_d_dot).norm());
    nu[i] = ts.at(i, cv);
    nu_rho[i] = 0.5 * e.dot(pt.mass * e);
    supply[i] = s.dot(w);
    damping[i] = (1.0 - mu) * qtilde_dot.dot(d_hat * qtilde_dot);
    rigid[i] = e.dot(w);
    flexible[i] = (1.0 - mu) * (jf * qtilde_dot).dot(w);
    filtered[i] = gap.dot(w);
    jflex[i] = -(1.0 - mu) * qtilde_dot.dot((jf - jf_d).transpose() * tau_r);
    // The rigid half on the plant: d/dt nu_rho - e'w = e'r_rho + e'(C_rho + Mdot_rhorho / 2)e with
    // rhoddot the plant's payload acceleration and Mdot_rhorho along all rates (C_rho, as the law
    // has it, leaves out qdot_e, so the second term is not exactly zero).
    model.forward_dynamics(q, qdot, Eigen::Vector2d(ts.at(i, cf), ts.at(i, ctau)), qddot, ws);
    jacobians.scaled_flex_rate(q, qdot, 1.0, FlexJacobianForm::kConsistent, jf_rate);
    const Eigen::Vector2d rhoddot = jacobians.rigid(q) * qddot.head<2>() +
                                    jacobians.rigid_rate(q, qdot) * qdot.head<2>() +
                                    jf * qddot.tail(1 + n) + jf_rate * qdot.tail(1 + n);
    const Eigen::Vector2d r_rho = pt.mass * rhoddot - pt.coriolis * rhodot - pt.gravity - tau_c;
    constexpr double kStep = 1e-6;  // [s]
    PayloadTerms ahead, behind;
    massive.payload_terms(q + kStep * qdot, qdot, ahead);
    massive.payload_terms(q - kStep * qdot, qdot, behind);
    const Eigen::Matrix2d m_rate = (ahead.mass - behind.mass) / (2.0 * kStep);
    rigid_plant[i] = e.dot(r_rho) + e.dot((pt.coriolis + 0.5 * m_rate) * e);
    out.r_rho_max = std::max(out.r_rho_max, r_rho.norm());
    out.theta_max = std::max(out.theta_max, std::abs(q(2)));
    Eigen::VectorXd q_hanging = q;
    q_hanging(2) = 0.0;
    sway_potential[i] = (1.0 - mu) * (model.gravity_energy(q) - model.gravity_energy(q_hanging));
    if (nu[i] > out.nu_max) out.nu_max = nu[i], out.t_nu_max = t[i];
  }
  // Running trapezoid sums (step h) and, on the even rows, sums of step 2h for Richardson.
  auto cumulative = [&](const std::vector<double>& f) {
    std::vector<double> c(rows, 0.0);
    for (int i = 1; i < rows; ++i) c[i] = c[i - 1] + 0.5 * (t[i] - t[i - 1]) * (f[i] + f[i - 1]);
    return c;
  };
  const int last = rows - 1, even = last - last % 2;
  auto error = [&](const std::vector<double>& f) {
    double coarse = 0.0;
    for (int i = 2; i <= even; i += 2) coarse += 0.5 * (t[i] - t[i - 2]) * (f[i] + f[i - 2]);
    return std::abs(cumulative(f)[even] - coarse) / 3.0;
  };
  const std::vector<double> i_supply = cumulative(supply), i_damping = cumulative(damping),
                            i_rigid = cumulative(rigid), i_jflex = cumulative(jflex);
  out.nu0 = nu.front();
  out.nu_end = nu.back();
  out.supply = i_supply.back();
  out.supply_sim = ts.at(last, csup);
  out.damping = i_damping.back();
  out.damping_sim = (1.0 - mu) * ts.at(last, cdiss);
  out.residual = out.nu_end - out.nu0 - out.supply + out.damping;
  out.rigid = nu_rho.back() - nu_rho.front() - i_rigid.back();
  out.flexible = (out.nu_end - nu_rho.back()) - (out.nu0 - nu_rho.front()) +
                 cumulative(flexible).back() + out.damping;
  out.filtered = cumulative(filtered).back();
  out.dropped_jflex = i_jflex.back();
  out.rigid_plant = cumulative(rigid_plant).back();
  out.quadrature_supply = error(supply);
  out.quadrature_damping = error(damping);
  out.quadrature_rigid = error(rigid) + error(rigid_plant);
  out.quadrature = out.quadrature_supply + out.quadrature_damping;
  int second_half = 0;
  for (int i = 0; i < rows; ++i) {
    const double r_all = nu[i] - out.nu0 - i_supply[i] + i_damping[i];
    const double r_rho = nu_rho[i] - nu_rho[0] - i_rigid[i];
    if (t[i] >= 0.5 * t.back()) {
      out.mean_residual += r_all, out.mean_rigid += r_rho, out.mean_jflex += i_jflex[i];
      ++second_half;
    }
    out.sway_potential_max = std::max(out.sway_potential_max, sway_potential[i]);
    out.sway_potential_gap = std::max(
        out.sway_potential_gap, std::abs(i_jflex[i] + sway_potential[i] - sway_potential[0]));
    out.residual_max = std::max(out.residual_max, std::abs(r_all));
    out.rigid_max = std::max(out.rigid_max, std::abs(r_rho));
    out.flexible_max = std::max(out.flexible_max, std::abs(r_all - r_rho));
    out.jflex_max = std::max(out.jflex_max, std::abs(i_jflex[i]));
  }
  out.mean_residual /= second_half;
  out.mean_rigid /= second_half;
  out.mean_jflex /= second_half;
  out.mean_flexible = out.mean_residual - out.mean_rigid;  // R_s = 0 at rest
  std::printf(
      "[ theorem 3 ] %s, T = %.3g s: max|theta| %.3g rad; nu(0) = %.5g J, nu(T) = %.4g J, max nu "
      "= %.5g J at %.3g s\n"
      "    int s'w = %.6g J (simulator %+.2g), (1 - mu) int qdot'D_hat qdot = %.4g J (simulator "
      "%+.2g); quadrature of R %.2g J\n"
      "    R = %.4g J = %.3g |int s'w| = %.3g scale (max over t %.4g J): R_rho %.4g (from the "
      "plant %.4g, max |r_rho| %.3g N), R_e %.4g (R_J %.4g), R_s %.1g; (3.15) gap %.1g m/s\n"
      "    max over t: |R_rho| %.4g, |R_e| %.4g, |R_J| %.4g J; mean over t >= T/2: R %.4g, R_rho "
      "%.4g, R_e %.4g, R_J %.4g J\n"
      "    (1 - mu) V_sway: max %.4g J, max |R_J + (1 - mu) (V_sway - V_sway(0))| %.2g J\n"
      "    (3.17) margin int s'w + nu(0) = %.4g J = %.3g nu(0) (violated if < 0)\n",
      label.c_str(), t.back(), out.theta_max, out.nu0, out.nu_end, out.nu_max, out.t_nu_max,
      out.supply, out.supply - out.supply_sim, out.damping, out.damping - out.damping_sim,
      out.quadrature, out.residual, out.residual / std::abs(out.supply),
      out.residual / out.scale(), out.residual_max, out.rigid, out.rigid_plant, out.r_rho_max,
      out.flexible, out.dropped_jflex, out.filtered, out.identity_315, out.rigid_max,
      out.flexible_max, out.jflex_max, out.mean_residual, out.mean_rigid, out.mean_flexible,
      out.mean_jflex, out.sway_potential_max, out.sway_potential_gap, out.passivity_margin(),
      out.passivity_margin() / out.nu0);

  // Bookkeeping that holds whatever the theorem does.
  EXPECT_GT(out.nu0, 0.0) << label << ": the run must start off the trajectory";
  EXPECT_LE(std::abs(out.supply - out.supply_sim),
            kRichardsonFactor * out.quadrature_supply + kSimulatorQuadrature)
      << label;
  // qbar_e,d_dot = 0 at rest, so the damping term is (1 - mu) times the plant's dissipated work.
  EXPECT_LE(std::abs(out.damping - out.damping_sim),
            kRichardsonFactor * out.quadrature_damping + kSimulatorQuadrature)
      << label;
  EXPECT_LE(out.identity_315, kRoundOffVelocity) << label;
  EXPECT_LE(std::abs(out.residual - (out.rigid + out.flexible + out.filtered)),
            1e-12 * out.scale()) << label;
  // R_rho is the (3.4) residual of the plant: the storage's rigid half and the plant agree.
  EXPECT_LE(std::abs(out.rigid - out.rigid_plant),
            kRichardsonFactor * out.quadrature_rigid + kMassRateDifference)
      << label;
  return out;
}

// Hoisting only: 0.1 m of cable paid out past the desired length, trolley and sway untouched, so
// theta = 0 along the whole run (the small-sway assumption holds exactly; R_J = 0, as thetadot = 0
// and the q_e columns of J_flex and J_flex,d agree at theta = 0). What is left is the massive
// payload: the law's (3.4) lumps drum and payload into one rigid body, the plant has a cable spring
// between the drum's equivalent mass mw/2 = 10 kg and m2 = 500 kg, epsilon = (mw/2)/m2 = 0.02.
TEST(PassivityAlongRuns, Theorem3HoldsOnAHoistingRunWhereItsAssumptionsNearlyHold) {
  const double epsilon = 10.0 / 500.0;
  const Theorem3Run run =
      measure_theorem3("hoist offset, mw = 20 kg", theorem3_scenario("0, -1, 0, 0, 0", 20.0, 1.0));
  EXPECT_EQ(run.theta_max, 0.0);
  EXPECT_EQ(run.dropped_jflex, 0.0);
  // (3.17) holds, by a margin far beyond the quadrature's error.
  EXPECT_GT(run.passivity_margin(), 1e3 * run.quadrature);
  // The balance with R: the massive-payload error is first order in epsilon (the next test measures
  // R / scale = 1.1 to 1.5 epsilon for epsilon <= 0.05); 5 epsilon = 10 % of the theorem's terms
  // leaves the O(1) coefficient room without letting a broken balance through.
  EXPECT_LE(std::abs(run.residual), 5.0 * epsilon * run.scale());
  EXPECT_GT(std::abs(run.residual), 1e3 * run.quadrature);  // R is measured, not noise
  // And it is the rigid half's: R_rho carries most of it.
  EXPECT_GT(run.rigid, 0.5 * run.residual);
  // Theorem 4's proof: nu(T) <= nu(0) (here nu has decayed by four orders in 1 s) ...
  EXPECT_LT(run.nu_end, 1e-3 * run.nu0);
  // ... but not nu_dot <= 0 at every instant: while the feedback yanks the drum (the first ms), R
  // grows faster than int s'w falls and nu rises above nu(0) (by 1.1 %; nu is evaluated from the
  // state, whose error at rtol 1e-10 is far below the 0.1 % asserted).
  EXPECT_GT(run.nu_max - run.nu0, 1e-3 * run.nu0);
}

// The same hoisting run with the drum made heavier, epsilon = (mw/2)/m2 = 0.005, 0.02, 0.05, 0.1:
// the massive-payload approximation gets worse, and so must the balance. Measured: R / scale grows
// with epsilon (and R / |int s'w| with it), its growth is R_rho's, and at epsilon = 0.1 (m2 only
// ten times the drum's equivalent mass) (3.17) fails.
TEST(PassivityAlongRuns, Theorem3ResidualGrowsAsThePayloadIsLessMassive) {
  const std::vector<double> winch_masses = {5.0, 20.0, 50.0, 100.0};  // [kg]
  std::vector<Theorem3Run> runs;
  for (double mw : winch_masses)
    runs.push_back(measure_theorem3(fmt::format("hoist offset, mw = {} kg", mw),
                                    theorem3_scenario("0, -1, 0, 0, 0", mw, 1.0)));
  for (size_t k = 0; k < runs.size(); ++k) {
    const double epsilon = winch_masses[k] / 2.0 / 500.0;
    std::printf("[ theorem 3 ] epsilon %.3g: R / scale = %.3g = %.3g epsilon, R / |int s'w| = "
                "%.3g, R_rho / R = %.3g, (3.17) margin / nu(0) = %.3g\n",
                epsilon, runs[k].residual / runs[k].scale(),
                runs[k].residual / runs[k].scale() / epsilon,
                runs[k].residual / std::abs(runs[k].supply), runs[k].rigid / runs[k].residual,
                runs[k].passivity_margin() / runs[k].nu0);
    if (k == 0) continue;
    EXPECT_GT(runs[k].residual / runs[k].scale(), runs[k - 1].residual / runs[k - 1].scale());
    EXPECT_GT(runs[k].residual / std::abs(runs[k].supply),
              runs[k - 1].residual / std::abs(runs[k - 1].supply));
    EXPECT_GT(runs[k].rigid, runs[k - 1].rigid);
    EXPECT_LT(runs[k].passivity_margin(), runs[k - 1].passivity_margin());
  }
  for (size_t k = 0; k + 1 < runs.size(); ++k)
    EXPECT_GT(runs[k].passivity_margin(), 1e3 * runs[k].quadrature) << runs[k].label;
  // epsilon = 0.1: (3.17) is violated, and R_rho, the (3.4) residual, is why: the margin is
  // nu(T) + damping - R, and R_rho alone is larger than nu(T) + damping, the rest of R is not.
  const Theorem3Run& heavy = runs.back();
  std::printf("[ theorem 3 ] epsilon 0.1: (3.17) violated by %.4g J = %.3g nu(0); nu(T) + damping "
              "= %.4g J against R_rho = %.4g J and R - R_rho = %.4g J\n",
              -heavy.passivity_margin(), -heavy.passivity_margin() / heavy.nu0,
              heavy.nu_end + heavy.damping, heavy.rigid, heavy.residual - heavy.rigid);
  EXPECT_LT(heavy.passivity_margin(), -1e3 * heavy.quadrature);
  EXPECT_GT(heavy.rigid, heavy.nu_end + heavy.damping);
  EXPECT_LT(heavy.residual - heavy.rigid, heavy.nu_end + heavy.damping);
}

// Sway: the trolley started 0.1 m and 0.3 m off (payload with it, theta = 0). K_d s_mu(0) = 1e3 N
// (3e3 N) accelerates the 25 kg trolley, not the 525 kg the law's (3.4) expects, and the sway
// mode (mostly trolley, ~6.3 rad/s, damped by the loop at only ~0.05 1/s) takes up energy that nu
// only partly contains. The assumption violated is the massive-payload decoupling (3.3), which
// takes qbar_e_dot = [thetadot, qdot_e] ~ 0 when the payload moves: here the sway's rate is what
// moves. The sway angle stays small (0.063 rad) or moderate (0.19 rad).
TEST(PassivityAlongRuns, Theorem3FailsAlongSwayRunsAndTheMassivePayloadHalfIsWhy) {
  const Theorem3Run small =
      measure_theorem3("trolley offset 0.1 m", theorem3_scenario("0.1, 0, 0, 0, 0", 20.0, 4.0));
  const Theorem3Run large =
      measure_theorem3("trolley offset 0.3 m", theorem3_scenario("0.3, 0, 0, 0, 0", 20.0, 4.0));
  const Theorem3Run longer = measure_theorem3("trolley offset 0.1 m, longer",
                                              theorem3_scenario("0.1, 0, 0, 0, 0", 20.0, 16.0));
  for (const Theorem3Run* run : {&small, &large}) {
    // The balance fails outright: R is larger than the whole supply, and nu rises above nu(0)
    // (by 63 %) although the feedback only takes energy out of it.
    EXPECT_GT(run->residual, std::abs(run->supply)) << run->label;
    EXPECT_GT(run->nu_max, 1.5 * run->nu0) << run->label;
    // The flexible half: R_J is -(1 - mu) times the sway's gravity potential (the pendulum's
    // restoring torque m2 g P_l sin(theta) is what J_flex - J_flex,d times the weight in tau_hat_r
    // gives; tau_hat_r is the weight to within M_rhorho Lambda |zdot| ~ 1 %, measured gap 0.3 to
    // 0.9 % of the range, 5 % asserted). So R_e < 0 on average: nu lacks a storage term, it does
    // not leak through it.
    EXPECT_LE(run->sway_potential_gap, 0.05 * run->sway_potential_max) << run->label;
    EXPECT_LT(run->mean_flexible, 0.0) << run->label;
    // The rigid half is the positive part, larger than all of R on average.
    EXPECT_GT(run->mean_rigid, run->mean_residual) << run->label;
  }
  // Not the size of the sway: every term scales with the offset squared, so R / int s'w is the same
  // at 0.1 and 0.3 m up to O(theta_max^2) = 0.036 (10 % allows a coefficient of ~3).
  const double ratio_small = small.residual / std::abs(small.supply),
               ratio_large = large.residual / std::abs(large.supply);
  std::printf("[ theorem 3 ] R / |int s'w|: %.4g at 0.1 m, %.4g at 0.3 m\n", ratio_small,
              ratio_large);
  EXPECT_NEAR(ratio_large, ratio_small, 0.1 * ratio_small);
  // (3.17) at T = 4 s: holds at 0.1 m (by 2 % of nu(0)), fails at 0.3 m. The margin int s'w + nu(0)
  // can only fall with T (s'w = -s'K_d s <= 0), and the sway keeps s_mu alive: at 0.1 m it is
  // violated too by 16 s. R_rho alone exceeds nu(T) + damping where it fails; without R_rho the
  // rest of R would not break it.
  EXPECT_GT(small.passivity_margin(), 1e3 * small.quadrature);
  for (const Theorem3Run* run : {&large, &longer}) {
    std::printf("[ theorem 3 ] %s: (3.17) violated by %.4g J = %.3g nu(0); nu(T) + damping = %.4g "
                "J against R_rho = %.4g J and R - R_rho = %.4g J\n",
                run->label.c_str(), -run->passivity_margin(), -run->passivity_margin() / run->nu0,
                run->nu_end + run->damping, run->rigid, run->residual - run->rigid);
    EXPECT_LT(run->passivity_margin(), -1e3 * run->quadrature) << run->label;
    EXPECT_GT(run->rigid, run->nu_end + run->damping) << run->label;
    EXPECT_LT(run->residual - run->rigid, run->nu_end + run->damping) << run->label;
  }
}

}  // namespace
}  // namespace cranelab

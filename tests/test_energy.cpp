// Energy and power of the crane (thesis Ch. 2, Section 2.5): the model's energies and powers are
// checked against each other along simulated runs and, without any integrator, along the forward
// dynamics at random states.
//
//   1. No damping, a constant (conservative) winch torque: T + V - W_in is conserved over >= 20
//      periods of the slowest mode, for N = 0, 2, 4 and all three integrators.
//   2. Sway and cable damping, sinusoidal f and tau: E(t) - E(0) = W_in - W_diss along a run,
//      W_diss never decreases, and dE/dt = f xdot_a + tau phidot - qdot' D qdot pointwise.
//   3. The thesis' D_ee (Section 3.4) is indefinite: along its negative direction the "dissipation"
//      power is negative and the cable gains energy (erratum).
//   4. The integrators on the crane: agreement at tight tolerance, RK4's measured order 4, DOPRI5's
//      error falling with rtol.
//
// The conservation runs use a softer, heavier cable than Section 3.4 (E = 5e8 Pa, rho_c = 3e4
// kg/m^3, so rho_c A = 0.38 kg/m) so that the highest axial mode is a few hundred rad/s and many
// periods of every mode are affordable. Linearised about the hanging equilibrium at l = 5 m with
// trolley and winch free, the modes are (rad/s): N = 0: 5.5 (sway); N = 2: 4.1, 13.8, 84;
// N = 4: 4.1, 13.7, 84, 164, 267; the slowest, the sway-like one, has a period of ~1.5 s.
// (Section 3.4's cable has 2812 and 9230 rad/s for N = 2 and 4.) A heavier cable still is no
// option: with a constant torque the free winch is unstable by the weight of the cable it pays
// out (growth rate sqrt(rho_c A g / (m2 + mw / 2 + rho_c A L))), and at rho_c A ~ 1 kg/m the
// run leaves the drum within 30 s.
//
// Tolerances are named with their reasons. Random states come from a seeded std::mt19937 whose
// seed is printed (override with CRANELAB_TEST_SEED).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <ostream>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "cranelab/crane_model.h"
#include "cranelab/input_signal.h"
#include "cranelab/integrator.h"
#include "cranelab/simulator.h"

namespace cranelab {

// Readable parameter names in test listings (found by argument-dependent lookup).
[[maybe_unused]] static void PrintTo(IntegratorKind kind, std::ostream* os) {
  *os << to_string(kind);
}

namespace {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::VectorXd;

// ---------------------------------------------------------------------------------------------
// Tolerances
// ---------------------------------------------------------------------------------------------

// Energy balance along a run, relative to the energy scale of the run (energy_scale() below).
// Each integrator's local error perturbs the energy by <~ rtol x scale per step and the
// perturbations of an oscillation largely cancel; measured at rtol 1e-12 over 36 s: DOPRI5
// <= 1.2e-13, DOP853 <= 4.4e-14, RK4 (h = 1e-4 s) <= 8e-13, CVODE <= 1e-11. 1e-10 keeps a margin
// of 10 over the loosest and still fails a model whose power is off by 1e-10 x 4e4 J / 36 s ~
// 1e-7 W.
constexpr double kEnergyRelTol = 1e-10;
constexpr double kTightRtol = 1e-12;
constexpr double kTightAtol = 1e-14;
// RODAS4 is of order 4 with a 3rd-order error estimate: at rtol 1e-12 its steps would number in
// the millions. It runs at rtol 1e-10, where its energy error is measured at <= 2.6e-13 (N = 0, 2;
// N = 4 holds 5e-12 but takes 1e7 steps: the undamped 4th axial mode, excited by the displaced
// start, must be resolved, an implicit method gains nothing on it, so it is not in CTest).
constexpr double kRodas4Rtol = 1e-10;
constexpr double kRodas4Atol = 1e-12;
// RADAU5's error test reads radau5.f's transformed tolerance 0.1 rtol^(2/3): 2.2e-10 at rtol 1e-13.
constexpr double kRadau5Rtol = 1e-13;
constexpr double kRadau5Atol = 1e-15;
double run_rtol(IntegratorKind kind, double tight) {
  return kind == IntegratorKind::kRodas4 ? kRodas4Rtol
         : kind == IntegratorKind::kRadau5 ? kRadau5Rtol
                                           : tight;
}
double run_atol(IntegratorKind kind, double tight) {
  return kind == IntegratorKind::kRodas4 ? kRodas4Atol
         : kind == IntegratorKind::kRadau5 ? kRadau5Atol
                                           : tight;
}
// RK4 step for the conservation runs: omega_max h = 267 x 1e-4 = 0.027, energy error per period
// ~(omega h)^6 / 72 ~ 5e-12 of the mode's energy, which is a small part of the scale.
constexpr double kRk4ConservationStep = 1e-4;
// The conservation runs must cover at least this many periods of the slowest mode (checked by
// counting sign changes of theta).
constexpr int kMinSwayPeriods = 20;
// Round-off allowance for "W_diss is non-decreasing": W_diss integrates a non-negative power, but
// DOPRI5's weights include a negative one (-2187/6784), so a step may lower it by round-off-level
// amounts; allow 1e-14 of its size.
constexpr double kMonotoneRoundoff = 1e-14;
// The damped, driven run must exchange energy through both W_in and W_diss: each at least this
// fraction of the scale (7 orders above kEnergyRelTol), so the balance is not met by both ~0.
constexpr double kMinExchangedFraction = 1e-3;
// qdot_e' D_ee qdot_e against the eigenvalue it equals along the unit eigenvector: round-off of a
// 2 x 2 quadratic form with entries ~10.
constexpr double kQuadraticFormTol = 1e-12;
// Pointwise dE/dt with a finite-difference step kFdStep [s] (energy_rate_fd): the configuration
// part's truncation is ~h^4 / 30 x d^5E/ds^5, where E depends on s through sin/cos(theta +
// s thetadot) and 1/(l - s r phidot) with rates <= ~5 1/s: <~ 1e-16 / 30 x 5^5 x 3e4 J ~ 3e-10 W.
// Round-off ~eps |E| / h = 2e-16 x 3e4 / 1e-4 ~ 7e-8 W. Relative to the magnitude of the terms
// the identity balances (>~ 1e2 W here), 1e-8 covers both with a margin of >= 10; a wrong
// Coriolis or length-variation term shows at O(1).
constexpr double kFdStep = 1e-4;
constexpr double kPowerRelTol = 1e-8;
// Round-off floor of the difference: ~eps |T + V| / h per evaluation, 10 of them.
constexpr double kFdRoundoffUlps = 10.0;
// For N >= 5 the basis sin(k pi xi / 2) is nearly linearly dependent (cond(Lambda_22) = 1e5 at
// N = 5, 2e9 at N = 8), so M is ill-conditioned (cond ~3e13 at N = 8 for this cable) and qddot
// can be huge along M's near-null direction. The Cholesky solve is backward stable: its residual
// M qddot - rhs is <~ c d eps |M| |qddot| (d = dof), which enters the identity as qdot' residual;
// the allowance adds that a-posteriori bound with c = kSolveUlps.
constexpr double kSolveUlps = 10.0;
// The three integrators on one N = 2 run against DOPRI5 at rtol 1e-13, errors per component
// relative to 1 + |x_i| (so phi ~ 250 rad does not hide the others). DOPRI5 at rtol 1e-11 stays
// within ~100 rtol (measured 1.3e-9); RK4 at h = 1e-4 s on omega_max = 84 rad/s errs by
// ~(omega h)^4 x omega t ~ 1e-8 in the fast coordinates (measured 3.4e-9).
constexpr double kAdaptiveAgreement = 1e-8;
constexpr double kRk4Agreement = 1e-7;
// CVODE's BDF is looser: measured 1.1e-7 at rtol 1e-11 (~1e4 rtol: its error test is per step and
// the 84 rad/s mode runs through 40 periods; cf. 130 rtol over 5 pendulum periods in
// test_integrators.cpp). 1e-6 keeps a margin of ~10.
constexpr double kCvodeAgreement = 1e-6;
// Measured convergence order of RK4: 4 within the usual +-0.3 of a least-squares slope over a
// halving sequence.
constexpr double kSlopeTolerance = 0.3;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

unsigned test_seed() {
  if (const char* s = std::getenv("CRANELAB_TEST_SEED"))
    return static_cast<unsigned>(std::stoul(s));
  return 20240611u;
}

SignalTerm constant(double value) {
  SignalTerm term;
  term.kind = SignalTerm::Kind::kConstant;
  term.value = value;
  return term;
}

SignalTerm sine(double amplitude, double frequency, double phase, double offset = 0.0) {
  SignalTerm term;
  term.kind = SignalTerm::Kind::kSine;
  term.amplitude = amplitude;
  term.frequency = frequency;
  term.phase = phase;
  term.offset = offset;
  return term;
}

// The soft cable of the conservation runs, undamped, 25 m of cable on the drum at l = 5 m.
CraneParams soft_params(int modes) {
  CraneParams p;
  p.modes = modes;
  p.nominal_length = 30.0;
  p.cable_youngs_modulus = 5e8;
  p.cable_density = 3e4;
  p.sway_damping = 0.0;
  return p;
}

constexpr double kL0 = 5.0;  // initial free length [m]

struct Start {
  VectorXd q, qdot;
  double holding_torque;
};

// Hanging equilibrium at l = kL0, then displaced: sway theta0, axial offsets 0.02 m / k, a trolley
// velocity, so every mode is excited.
Start displaced_start(const CraneModel& model) {
  const double phi0 = (model.params().nominal_length - kL0) / model.params().winch_radius;
  const HangingEquilibrium eq = model.hanging_equilibrium(phi0);
  Start s{eq.q, VectorXd::Zero(model.dof()), eq.holding_torque};
  s.q(coord::kTheta) = 0.05;
  for (int k = 0; k < model.modes(); ++k) s.q(coord::kQe + k) += 0.02 / (k + 1);
  s.qdot(coord::kXa) = 0.2;
  return s;
}

SimulationOptions sim_options(IntegratorKind kind, double duration, double rtol, double atol,
                              double rk4_step, double output_interval = 0.01) {
  SimulationOptions o;
  o.integrator = kind;
  o.duration = duration;
  o.output_interval = output_interval;
  o.integrator_options.rtol = rtol;
  o.integrator_options.atol = atol;
  o.integrator_options.fixed_step = rk4_step;
  return o;
}

VectorXd row_q(const TimeSeries& ts, int row, int dof) {
  VectorXd q(dof);
  for (int i = 0; i < dof; ++i) q(i) = ts.at(row, 1 + i);
  return q;
}

VectorXd row_qdot(const TimeSeries& ts, int row, int dof) {
  VectorXd qd(dof);
  for (int i = 0; i < dof; ++i) qd(i) = ts.at(row, 1 + dof + i);
  return qd;
}

// The energy scale of a run: max over its rows of T + V_e + |V_g - V_g(0)|, i.e. the largest
// amount of energy that is kinetic, stored in the cable or moved in the gravity field at any
// time. The constant part of V_g (-m2 g l0 ~ -2.5e4 J) is excluded: it never changes and would
// only make the test easier. For the conservation runs the scale is 3.3e4 to 4.4e4 J: the free
// winch pays out 3 to 7 m (m2 g x 3 m ~ 1.5e4 J moved between V_g and W_in, which must cancel)
// and the 3.9 m static stretch holds ~1e4 J; the kinetic energy peaks at ~1e2 J (printed too).
double energy_scale(const CraneModel& model, const TimeSeries& ts, bool with_work) {
  const int d = model.dof();
  auto ws = model.make_workspace();
  const double vg0 = model.gravity_energy(row_q(ts, 0, d));
  const int cw = ts.column("work_in"), cd = ts.column("dissipated");
  double scale = 0.0;
  for (int i = 0; i < ts.rows(); ++i) {
    const VectorXd q = row_q(ts, i, d), qd = row_qdot(ts, i, d);
    double s = model.kinetic_energy(q, qd, ws) + model.elastic_energy(q) +
               std::abs(model.gravity_energy(q) - vg0);
    if (with_work) s += std::abs(ts.at(i, cw)) + std::abs(ts.at(i, cd));
    scale = std::max(scale, s);
  }
  return scale;
}

// max over rows of |E(t) - E(0) - (W_in(t) - W_diss(t))|.
double balance_error(const TimeSeries& ts) {
  const int ce = ts.column("energy"), cw = ts.column("work_in"), cd = ts.column("dissipated");
  double worst = 0.0;
  for (int i = 0; i < ts.rows(); ++i)
    worst = std::max(worst, std::abs(ts.at(i, ce) - ts.at(0, ce) - (ts.at(i, cw) - ts.at(i, cd))));
  return worst;
}

int sign_changes(const TimeSeries& ts, const char* name) {
  const int c = ts.column(name);
  int changes = 0;
  for (int i = 1; i < ts.rows(); ++i)
    if ((ts.at(i, c) > 0) != (ts.at(i - 1, c) > 0)) ++changes;
  return changes;
}

// dE/dt along the forward dynamics in two parts, dE/dt = dE/dq qdot + dT/dqdot qddot:
//   configuration part d/ds [T + V](q + s qdot, qdot) at s = 0, a fourth-order central difference
//   of the model's energy functions;
//   velocity part qdot' M qddot (T = qdot' M qdot / 2 is quadratic in qdot; test_lagrangian
//   checks kinetic_energy() against M).
// Differencing T along qddot instead would add round-off ~eps |M| |h qddot|^2 / h, large where a
// high mode's acceleration is large. Also returns the magnitudes of the two parts, the size of
// the terms the power identity balances.
struct EnergyRate {
  double rate;       // dE/dt [W]
  double magnitude;  // |configuration part| + |velocity part| [W]
};

EnergyRate energy_rate_fd(const CraneModel& model, const VectorXd& q, const VectorXd& qd,
                          const VectorXd& qdd, double h) {
  auto ws = model.make_workspace();
  auto along_q = [&](double s) {
    const VectorXd qs = q + s * qd;
    return model.kinetic_energy(qs, qd, ws) + model.potential_energy(qs);
  };
  const double config =
      (8.0 * (along_q(h) - along_q(-h)) - (along_q(2 * h) - along_q(-2 * h))) / (12.0 * h);
  MatrixXd m(model.dof(), model.dof());
  model.mass_matrix(q, m, ws);
  const double velocity = qd.dot(m * qdd);
  return {config + velocity, std::abs(config) + std::abs(velocity)};
}

constexpr double kEps = std::numeric_limits<double>::epsilon();

// Round-off of energy_rate_fd: kFdRoundoffUlps eps |T + V| / h.
double fd_roundoff(const CraneModel& model, const VectorXd& q, const VectorXd& qd, double h) {
  auto ws = model.make_workspace();
  return kFdRoundoffUlps * kEps *
         (model.kinetic_energy(q, qd, ws) + std::abs(model.potential_energy(q))) / h;
}

// Bound on |qdot' (M qddot - rhs)| for a backward-stable solve: kSolveUlps d eps |qdot| |M|
// |qddot|.
double solve_residual_bound(const CraneModel& model, const VectorXd& q, const VectorXd& qd,
                            const VectorXd& qdd) {
  auto ws = model.make_workspace();
  MatrixXd m(model.dof(), model.dof());
  model.mass_matrix(q, m, ws);
  const Eigen::SelfAdjointEigenSolver<MatrixXd> es(m, Eigen::EigenvaluesOnly);
  return kSolveUlps * model.dof() * kEps * qd.norm() * es.eigenvalues().cwiseAbs().maxCoeff() *
         qdd.norm();
}

std::string name_of(IntegratorKind kind) { return std::string(to_string(kind)); }

// ---------------------------------------------------------------------------------------------
// 1. Conservation
// ---------------------------------------------------------------------------------------------

class Conservation : public ::testing::TestWithParam<std::tuple<int, IntegratorKind>> {};

// No damping and f = 0; the winch torque is the constant holding torque of the initial
// equilibrium, whose work tau (phi - phi0) is what work_in integrates, so T + V - W_in is a
// constant of the motion. The run is long enough for >= 20 periods of the slowest mode.
TEST_P(Conservation, EnergyMinusInputWorkIsConstant) {
  const auto [modes, kind] = GetParam();
  const CraneModel model(soft_params(modes));
  const Start s = displaced_start(model);
  OpenLoopInput input;
  input.tau.terms.push_back(constant(s.holding_torque));
  constexpr double kDuration = 36.0;
  const SimulationOptions opt =
      sim_options(kind, kDuration, run_rtol(kind, kTightRtol), run_atol(kind, kTightAtol),
                  kRk4ConservationStep);
  const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  const TimeSeries& ts = r.series;
  const int periods = sign_changes(ts, "theta") / 2;
  const double scale = energy_scale(model, ts, false);
  const double drift = balance_error(ts);
  const int cl = ts.column("hoist_length");
  const int ck = ts.column("kinetic_energy");
  double l_min = 1e300, l_max = 0.0, max_kinetic = 0.0;
  for (int i = 0; i < ts.rows(); ++i) {
    l_min = std::min(l_min, ts.at(i, cl));
    l_max = std::max(l_max, ts.at(i, cl));
    max_kinetic = std::max(max_kinetic, ts.at(i, ck));
  }
  std::printf(
      "[ conserve ] N = %d %-6s: |T + V - W_in - E0| <= %.3e J, scale %.4e J, relative "
      "%.2e (%.1e of max T = %.3g J); %d sway periods, l in [%.2f, %.2f] m, %ld steps\n",
      modes, name_of(kind).c_str(), drift, scale, drift / scale, drift / max_kinetic, max_kinetic,
      periods, l_min, l_max, r.stats.steps);
  EXPECT_GE(periods, kMinSwayPeriods);
  EXPECT_EQ(ts.at(ts.rows() - 1, ts.column("dissipated")), 0.0);  // D = 0 exactly
  EXPECT_LT(drift / scale, kEnergyRelTol)
      << "N = " << modes << ", " << name_of(kind) << ": energy drift " << drift
      << " J = " << drift / scale << " of the energy scale " << scale << " J";
}

INSTANTIATE_TEST_SUITE_P(ModesAndIntegrators, Conservation,
                         ::testing::Combine(::testing::Values(0, 2, 4),
                                            ::testing::Values(IntegratorKind::kDopri5,
                                                              IntegratorKind::kCvodeBdf,
                                                              IntegratorKind::kRk4,
                                                              IntegratorKind::kDop853)),
                         [](const auto& info) {
                           return "N" + std::to_string(std::get<0>(info.param)) + "_" +
                                  name_of(std::get<1>(info.param));
                         });
INSTANTIATE_TEST_SUITE_P(ModesOneStepImplicit, Conservation,
                         ::testing::Combine(::testing::Values(0, 2),
                                            ::testing::Values(IntegratorKind::kRodas4,
                                                              IntegratorKind::kRadau5)),
                         [](const auto& info) {
                           return "N" + std::to_string(std::get<0>(info.param)) + "_" +
                                  name_of(std::get<1>(info.param));
                         });

// ---------------------------------------------------------------------------------------------
// 2. Power balance with damping and inputs
// ---------------------------------------------------------------------------------------------

// A random symmetric positive definite N x N matrix with entries ~scale.
MatrixXd random_spd(int n, double scale, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  MatrixXd b(n, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) b(i, j) = u(rng);
  return scale * (b * b.transpose() + 0.1 * MatrixXd::Identity(n, n));
}

CraneParams damped_params(int modes, std::mt19937& rng) {
  CraneParams p = soft_params(modes);
  p.sway_damping = 200.0;  // N m s/rad: ~10 W at the sway rates of the run
  if (modes > 0) p.cable_damping = random_spd(modes, 20.0, rng);
  return p;
}

OpenLoopInput sine_inputs(double holding_torque) {
  OpenLoopInput input;
  input.f.terms.push_back(sine(300.0, 0.4, 0.0));
  input.tau.terms.push_back(sine(30.0, 0.7, 0.5, holding_torque));
  return input;
}

TEST(PowerBalance, EnergyChangeIsInputWorkMinusDissipation) {
  const unsigned seed = test_seed();
  std::printf("[ seed     ] %u (set CRANELAB_TEST_SEED to replay)\n", seed);
  std::mt19937 rng(seed);
  const CraneModel model(damped_params(2, rng));
  const Start s = displaced_start(model);
  const OpenLoopInput input = sine_inputs(s.holding_torque);
  for (IntegratorKind kind :
       {IntegratorKind::kDopri5, IntegratorKind::kCvodeBdf, IntegratorKind::kRodas4,
        IntegratorKind::kDop853, IntegratorKind::kRadau5}) {
    const SimulationOptions opt = sim_options(kind, 10.0, run_rtol(kind, kTightRtol),
                                              run_atol(kind, kTightAtol), 1e-4);
    const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
    ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    const TimeSeries& ts = r.series;
    const double scale = energy_scale(model, ts, true);
    const double error = balance_error(ts);
    const int cw = ts.column("work_in"), cd = ts.column("dissipated");
    const int last = ts.rows() - 1;
    std::printf(
        "[ balance  ] %-6s: W_in = %.4g J, W_diss = %.4g J, |dE - W_in + W_diss| <= "
        "%.3e J = %.2e of %.4e J\n",
        name_of(kind).c_str(), ts.at(last, cw), ts.at(last, cd), error, error / scale, scale);
    // The run must move energy both ways for the check to mean something.
    EXPECT_GT(ts.at(last, cd), kMinExchangedFraction * scale);
    EXPECT_GT(std::abs(ts.at(last, cw)), kMinExchangedFraction * scale);
    EXPECT_LT(error / scale, kEnergyRelTol) << name_of(kind) << ": balance error " << error
                                            << " J = " << error / scale << " of " << scale << " J";
    double worst_decrease = 0.0;
    for (int i = 1; i < ts.rows(); ++i)
      worst_decrease = std::max(worst_decrease, ts.at(i - 1, cd) - ts.at(i, cd));
    EXPECT_LE(worst_decrease, kMonotoneRoundoff * ts.at(last, cd))
        << "W_diss decreased by " << worst_decrease << " J";
  }
}

// No integrator: at random states and inputs, the rate of change of T + V along the forward
// dynamics equals the input power minus the dissipation power. This is the skew-symmetry /
// passivity identity of Section 2.5: the Coriolis, centrifugal and length-variation terms of
// f_non do no work.
TEST(PowerBalance, EnergyRateEqualsInputMinusDissipationPowerPointwise) {
  const unsigned seed = test_seed();
  std::printf("[ seed     ] %u (set CRANELAB_TEST_SEED to replay)\n", seed);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  constexpr int kStates = 20;
  for (int modes : {0, 1, 2, 4, 8}) {
    const CraneModel model(damped_params(modes, rng));
    auto ws = model.make_workspace();
    const int d = model.dof();
    double worst = 0.0, worst_allowed = 0.0;
    for (int k = 0; k < kStates; ++k) {
      const double phi = (model.params().nominal_length - 5.0 * (1.0 + 0.5 * u(rng))) /
                         model.params().winch_radius;
      VectorXd q = model.hanging_equilibrium(phi).q;
      q(coord::kXa) = u(rng);
      q(coord::kTheta) = 0.5 * u(rng);
      for (int i = 0; i < modes; ++i) q(coord::kQe + i) *= 1.0 + 0.2 * u(rng);
      VectorXd qd(d);
      qd(coord::kXa) = u(rng);
      qd(coord::kPhi) = 5.0 * u(rng);
      qd(coord::kTheta) = u(rng);
      for (int i = 0; i < modes; ++i) qd(coord::kQe + i) = 0.1 * u(rng) / (i + 1);
      const Vector2d input(500.0 * u(rng), 600.0 * (1.0 + u(rng)));
      VectorXd qdd(d);
      model.forward_dynamics(q, qd, input, qdd, ws);
      const double p_in = model.input_power(qd, input);
      const double p_diss = model.dissipation_power(qd);
      const EnergyRate fd = energy_rate_fd(model, q, qd, qdd, kFdStep);
      const double rate = fd.rate;
      const double scale = fd.magnitude + std::abs(input(0) * qd(coord::kXa)) +
                           std::abs(input(1) * qd(coord::kPhi)) + std::abs(p_diss);
      const double error = std::abs(rate - (p_in - p_diss)) / scale;
      const double allowed =
          kPowerRelTol +
          (solve_residual_bound(model, q, qd, qdd) + fd_roundoff(model, q, qd, kFdStep)) / scale;
      worst = std::max(worst, error);
      worst_allowed = std::max(worst_allowed, allowed);
      EXPECT_LT(error, allowed) << "N = " << modes << ", state " << k << ": dE/dt = " << rate
                                << " W, P_in - P_diss = " << p_in - p_diss << " W";
      EXPECT_GE(p_diss, 0.0);  // D symmetric positive semidefinite
    }
    std::printf(
        "[ power    ] N = %d: worst |dE/dt - (P_in - P_diss)| / scale = %.2e over %d "
        "states (allowed up to %.1e)\n",
        modes, worst, kStates, worst_allowed);
  }
}

// ---------------------------------------------------------------------------------------------
// 3. The thesis' indefinite D_ee
// ---------------------------------------------------------------------------------------------

// Section 3.4 gives D_ee = [[12.4842, 11.5019], [0.5751, 1.2484]] "which corresponds to a damping
// ratio of less than 5 %". Its symmetric part has a negative eigenvalue (-1.3814), so along the
// corresponding cable velocity the "dissipation" qdot' D qdot is negative: the cable gains energy
// with no input doing work. Section 2.5 needs D_ee symmetric positive semidefinite.
TEST(ThesisDamping, IndefiniteDeeCreatesEnergy) {
  CraneParams p;  // Section 3.4
  p.modes = 2;
  p.nominal_length = 30.0;
  Eigen::Matrix2d dee;
  dee << 12.4842, 11.5019, 0.5751, 1.2484;
  p.cable_damping = dee;
  p.allow_indefinite_damping = true;
  const CraneModel model(p);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(0.5 * (dee + dee.transpose()));
  const double lambda_min = es.eigenvalues()(0);
  const Eigen::Vector2d v = es.eigenvectors().col(0);
  std::printf(
      "[ D_ee     ] symmetric part eigenvalues %.4f, %.4f; negative direction (%.4f, "
      "%.4f)\n",
      es.eigenvalues()(0), es.eigenvalues()(1), v(0), v(1));
  ASSERT_LT(lambda_min, 0.0);

  // Hanging equilibrium at l = 5 m, cable velocity 1 m/s along v, everything else at rest.
  const Start s = [&] {
    const HangingEquilibrium eq = model.hanging_equilibrium(250.0);
    Start st{eq.q, VectorXd::Zero(model.dof()), eq.holding_torque};
    st.qdot.tail(2) = v;
    return st;
  }();
  const double p_diss = model.dissipation_power(s.qdot);
  EXPECT_NEAR(p_diss, lambda_min, kQuadraticFormTol);  // qdot_e' D_ee qdot_e = lambda_min |v|^2
  EXPECT_LT(p_diss, 0.0);
  // No integrator: dE/dt = P_in - P_diss = -P_diss > 0 (the inputs do no work at rest).
  auto ws = model.make_workspace();
  VectorXd qdd(model.dof());
  const Vector2d u(0.0, s.holding_torque);
  model.forward_dynamics(s.q, s.qdot, u, qdd, ws);
  EXPECT_EQ(model.input_power(s.qdot, u), 0.0);
  const EnergyRate fd = energy_rate_fd(model, s.q, s.qdot, qdd, kFdStep);
  std::printf("[ D_ee     ] at qdot_e = v: P_diss = %.6f W, dE/dt = %.6f W\n", p_diss, fd.rate);
  EXPECT_GT(fd.rate, 0.0);
  EXPECT_NEAR(
      fd.rate, -p_diss,
      kPowerRelTol * (fd.magnitude + std::abs(p_diss)) + fd_roundoff(model, s.q, s.qdot, kFdStep));

  // And along a simulated run: over the first 0.1 ms (a quarter turn of the fastest mode, so
  // the velocity stays near v) W_diss < 0 and the energy rises above the input's work.
  const SimulationOptions opt =
      sim_options(IntegratorKind::kDopri5, 1e-4, kTightRtol, kTightAtol, 1e-6, 1e-5);
  OpenLoopInput input;
  input.tau.terms.push_back(constant(s.holding_torque));
  const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  const TimeSeries& ts = r.series;
  const int last = ts.rows() - 1;
  const double w_diss = ts.at(last, ts.column("dissipated"));
  const double gained = ts.at(last, ts.column("energy")) - ts.at(0, ts.column("energy")) -
                        ts.at(last, ts.column("work_in"));
  const double scale = energy_scale(model, ts, true);
  std::printf(
      "[ D_ee     ] after 0.1 ms: W_diss = %.3e J, E - E0 - W_in = %.3e J (energy scale "
      "%.3e J)\n",
      w_diss, gained, scale);
  EXPECT_LT(w_diss, 0.0);
  // The created energy is resolved: far above the balance tolerance, and equal to -W_diss.
  EXPECT_GT(gained, 100.0 * kEnergyRelTol * scale);
  EXPECT_NEAR(gained, -w_diss, kEnergyRelTol * scale);
}

// ---------------------------------------------------------------------------------------------
// 4. Integrators on the crane
// ---------------------------------------------------------------------------------------------

// max_i |a_i - b_i| / (1 + |b_i|): a phi of 250 rad does not hide errors in the small coordinates.
double weighted_error(const VectorXd& a, const VectorXd& b) {
  return ((a - b).array().abs() / (1.0 + b.array().abs())).maxCoeff();
}

TEST(IntegratorsOnTheCrane, AgreeAtTightTolerance) {
  const CraneModel model(soft_params(2));
  const Start s = displaced_start(model);
  const OpenLoopInput input = sine_inputs(s.holding_torque);
  constexpr double kDuration = 3.0;
  auto run = [&](IntegratorKind kind, double rtol, double atol) {
    const SimulationResult r =
        Simulator(model, input, sim_options(kind, kDuration, rtol, atol, 1e-4)).run(s.q, s.qdot);
    EXPECT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    return r.final_state;
  };
  const VectorXd reference = run(IntegratorKind::kDopri5, 1e-13, 1e-15);
  const double e_dopri5 = weighted_error(run(IntegratorKind::kDopri5, 1e-11, 1e-13), reference);
  const double e_cvode = weighted_error(run(IntegratorKind::kCvodeBdf, 1e-11, 1e-13), reference);
  const double e_rk4 = weighted_error(run(IntegratorKind::kRk4, 1e-11, 1e-13), reference);
  std::printf(
      "[ agree    ] N = 2, 3 s vs dopri5(1e-13): dopri5(1e-11) %.2e, cvode(1e-11) %.2e, "
      "rk4(h = 1e-4) %.2e\n",
      e_dopri5, e_cvode, e_rk4);
  EXPECT_LT(e_dopri5, kAdaptiveAgreement);
  EXPECT_LT(e_cvode, kCvodeAgreement);
  EXPECT_LT(e_rk4, kRk4Agreement);
}

double log_log_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mx = 0.0, my = 0.0;
  const double n = static_cast<double>(x.size());
  for (size_t i = 0; i < x.size(); ++i) {
    mx += std::log(x[i]) / n;
    my += std::log(y[i]) / n;
  }
  double sxy = 0.0, sxx = 0.0;
  for (size_t i = 0; i < x.size(); ++i) {
    sxy += (std::log(x[i]) - mx) * (std::log(y[i]) - my);
    sxx += (std::log(x[i]) - mx) * (std::log(x[i]) - mx);
  }
  return sxy / sxx;
}

// The rigid crane (N = 0) with a large sway and sinusoidal inputs: nonlinear, smooth, no
// breakpoints. Errors at h = 0.04 .. 0.005 s (omega h = 0.2 .. 0.03) against DOPRI5 at rtol 1e-13
// (error ~1e-12, below the smallest RK4 error ~1e-9).
TEST(IntegratorsOnTheCrane, Rk4ConvergesAtOrderFour) {
  const CraneModel model(soft_params(0));
  Start s = displaced_start(model);
  s.q(coord::kTheta) = 0.4;
  const OpenLoopInput input = sine_inputs(s.holding_torque);
  constexpr double kDuration = 4.0;
  const SimulationResult ref =
      Simulator(model, input, sim_options(IntegratorKind::kDopri5, kDuration, 1e-13, 1e-15, 1e-3))
          .run(s.q, s.qdot);
  ASSERT_EQ(ref.status, SimulationStatus::kFinished) << ref.reason;
  std::vector<double> steps, errors;
  for (double h : {0.04, 0.02, 0.01, 0.005}) {
    const SimulationResult r =
        Simulator(model, input, sim_options(IntegratorKind::kRk4, kDuration, 1e-8, 1e-10, h))
            .run(s.q, s.qdot);
    ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    EXPECT_EQ(r.stats.steps, std::lround(kDuration / h));
    steps.push_back(h);
    errors.push_back(weighted_error(r.final_state, ref.final_state));
  }
  const double slope = log_log_slope(steps, errors);
  std::printf("[ order    ] rk4 on the N = 0 crane: slope %.3f (errors %.2e .. %.2e)\n", slope,
              errors.front(), errors.back());
  EXPECT_NEAR(slope, 4.0, kSlopeTolerance);
}

TEST(IntegratorsOnTheCrane, Dopri5ErrorFallsWithTolerance) {
  const CraneModel model(soft_params(2));
  const Start s = displaced_start(model);
  const OpenLoopInput input = sine_inputs(s.holding_torque);
  constexpr double kDuration = 3.0;
  auto run = [&](double rtol) {
    const SimulationResult r =
        Simulator(model, input,
                  sim_options(IntegratorKind::kDopri5, kDuration, rtol, rtol * 1e-2, 1e-3))
            .run(s.q, s.qdot);
    EXPECT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    return r;
  };
  const VectorXd reference = run(1e-13).final_state;
  double previous = std::numeric_limits<double>::infinity();
  std::vector<double> tolerances, errors;
  for (double rtol : {1e-5, 1e-7, 1e-9, 1e-11}) {
    const SimulationResult r = run(rtol);
    const double error = weighted_error(r.final_state, reference);
    std::printf("[ order    ] dopri5 rtol %.0e: error %.2e in %ld steps\n", rtol, error,
                r.stats.steps);
    // Each hundredfold tightening gains at least a factor 10 (tolerance proportionality would
    // give 100; the controller bounds local, not global, errors).
    EXPECT_LT(error, previous / 10.0);
    previous = error;
    tolerances.push_back(rtol);
    errors.push_back(error);
  }
  std::printf("[ order    ] dopri5 error vs rtol: slope %.3f\n", log_log_slope(tolerances, errors));
}

}  // namespace
}  // namespace cranelab

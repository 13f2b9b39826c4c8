// How a simulation ends: every SimulationStatus is provoked through the public inputs and its time
// and reason are checked, together with what every run must leave behind (a time series with rows
// at multiples of the output interval, a last row that is still inside the model's range) and how
// the simulator treats the breakpoints of step and table inputs.
//
// Scenarios use the Section 3.4 plant (CraneParams defaults) unless a test needs an analytic
// answer (the massless rigid cable in free fall) or a softer cable that RK4 can take with a coarse
// fixed step. Every tolerance is a named constant with the reason for its value. Nothing here is
// random.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "cranelab/crane_model.h"
#include "cranelab/input_signal.h"
#include "cranelab/integrator.h"
#include "cranelab/simulator.h"

namespace cranelab {
namespace {

using Eigen::VectorXd;

// ---------------------------------------------------------------------------------------------
// Tolerances
// ---------------------------------------------------------------------------------------------

// Sample times are i * output_interval, or that clipped to a step end lying within 1e-14
// relative of it; 1e-12 relative admits the clipping, while a shifted, missing or doubled sample
// is off by a whole interval.
constexpr double kSampleTimeRelTol = 1e-12;
// The event locator bisects the last step's dense output to |t_hi - t_lo| <= 1e-13 max(1, t).
// At the located time the monitored quantity is therefore within |rate| * 1e-13 s of its
// threshold; the rates here are <= ~1e2 m/s and <= ~1e7 N/s, so 1e-9 m and 1e-4 N bound it with a
// margin of >= 10 (the dense output's own error moves the crossing, not the value at it).
constexpr double kLocatedLengthTol = 1e-9;   // [m]
constexpr double kLocatedTensionTol = 1e-4;  // [N]
constexpr double kLocatedAngleTol = 1e-9;    // [rad], |thetadot| <~ 1e2 rad/s
// The simulator tolerates tensions down to -1e-9 g (m2 + mu L) as round-off (Probe::slack_roundoff_
// in src/simulator.cpp); a valid row may sit that far below zero, and no further.
constexpr double kSlackRoundoffRel = 1e-9;
// The drum monitor allows phi down to -1e-12 rad (Validity::kDrumTolerance).
constexpr double kDrumTolerance = 1e-12;
// The last row of a run that ends at its final time holds final_state: both are the same state,
// written once through the dense output (at a step end the interpolant reproduces the step's
// state up to a few ulps of |x| ~ 250 rad).
constexpr double kFinalRowRelTol = 1e-12;
// In free fall theta and x_a stay at exactly 0 up to round-off in M's off-diagonal terms.
constexpr double kFreeFallAtRestTol = 1e-12;
// RK4's clock is grid_origin + i h: ten steps of 1e-4 s land on 1e-3 s to the last bit or two.
constexpr double kRk4ClockTol = 1e-15;
// The written input column is the input evaluated at the row's time (round-off of the table
// interpolation, values ~300 N).
constexpr double kInputColumnTol = 1e-9;  // [N]
// The slack event follows the torque step within a quarter of the 72 rad/s winch-payload period
// (~0.02 s) as the cable unloads; 0.05 s bounds it.
constexpr double kSlackDelayBound = 0.05;  // [s]
// Rerunning to just past the located slack time: the same trajectory up to the integrator's
// error (rtol 1e-10), which moves a crossing at dT/dt ~ 1e6 N/s by ~rtol |T| / (dT/dt) ~ 1e-12 s;
// 1e-9 s allows for a changed step sequence.
constexpr double kRerunEventTimeTol = 1e-9;  // [s]
constexpr double kRerunOffset = 1e-4;        // [s] before / after the located time
// Free fall of the massless rigid cable is l(t) = l0 + a t^2 / 2, a polynomial of degree 2 that
// DOPRI5 integrates exactly up to round-off; the end time is located to 1e-13 s by bisection and
// phi's -1e-12 rad allowance shifts it by 1e-13 / (r phidot) < 1e-12 s. 1e-9 s is round-off with
// a wide margin; a locator that stopped at the step end instead would miss by ~the step (~0.1 s).
constexpr double kFreeFallTimeTol = 1e-9;  // [s]
// The RK4 trajectory of the simulator and the one split by hand at the breakpoints take the same
// steps; only the time arguments differ (t vs t - t_break), which changes step lengths and table
// weights in the last bits: round-off of ~1e-16 per step over ~200 steps, relative to |x|.
constexpr double kSplitRunRelTol = 1e-11;
// What stepping through the knots costs instead (relative to max |x| ~ phi = 250 rad): one RK4
// step of 0.01 s straddling the 500 N jump errs at first order, ~1e-2 * 500 / 525 ~ 1e-2 in xdot_a
// and more in phidot, i.e. >~ 1e-5 relative; across the table's slope kinks (Delta slope ~ 2e3 N/s)
// the error is second order, ~h^2 * 2e3 / 525 ~ 4e-4 at most, of which a fraction survives: the
// bounds below (measured 1e-4 and 1e-6 (see output)) show the split comparison is sharp.
constexpr double kStepStraddleEffect = 1e-6;
constexpr double kTableStraddleEffect = 1e-9;
// DOPRI5 at rtol 1e-10 against its split run: both runs carry global errors of ~10 rtol |x|.
constexpr double kDopri5SplitRelTol = 1e-8;

// ---------------------------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------------------------

SignalTerm constant(double value) {
  SignalTerm term;
  term.kind = SignalTerm::Kind::kConstant;
  term.value = value;
  return term;
}

SignalTerm step(double time, double before, double after) {
  SignalTerm term;
  term.kind = SignalTerm::Kind::kStep;
  term.time = time;
  term.before = before;
  term.after = after;
  return term;
}

SignalTerm table(std::vector<double> times, std::vector<double> values) {
  SignalTerm term;
  term.kind = SignalTerm::Kind::kTable;
  term.times = std::move(times);
  term.values = std::move(values);
  return term;
}

SignalTerm holding(double scale = 1.0) {
  SignalTerm term;
  term.kind = SignalTerm::Kind::kHolding;
  term.scale = scale;
  return term;
}

// Section 3.4 plant with a longer drum (so the free winch has cable to pay out).
CraneParams section34(int modes, double nominal_length) {
  CraneParams p;
  p.modes = modes;
  p.nominal_length = nominal_length;
  return p;
}

struct Start {
  VectorXd q, qdot;
};

// Hanging equilibrium with free length l0, at rest, optionally with an initial sway.
Start hanging(const CraneModel& model, double l0, double theta0 = 0.0) {
  const double phi0 = (model.params().nominal_length - l0) / model.params().winch_radius;
  Start s{model.hanging_equilibrium(phi0).q, VectorXd::Zero(model.dof())};
  s.q(coord::kTheta) = theta0;
  return s;
}

SimulationOptions options(IntegratorKind kind, double duration, double output_interval,
                          double rtol = 1e-10, double atol = 1e-12) {
  SimulationOptions o;
  o.integrator = kind;
  o.duration = duration;
  o.output_interval = output_interval;
  o.integrator_options.rtol = rtol;
  o.integrator_options.atol = atol;
  return o;
}

double column(const TimeSeries& ts, int row, const char* name) {
  const int c = ts.column(name);
  EXPECT_GE(c, 0) << "no column " << name;
  return c < 0 ? std::numeric_limits<double>::quiet_NaN() : ts.at(row, c);
}

double last(const TimeSeries& ts, const char* name) { return column(ts, ts.rows() - 1, name); }

VectorXd row_state(const TimeSeries& ts, int row, int dof) {
  VectorXd x(2 * dof);
  for (int i = 0; i < 2 * dof; ++i) x(i) = ts.at(row, 1 + i);  // column 0 is t
  return x;
}

bool contains(const std::string& text, const char* word) {
  return text.find(word) != std::string::npos;
}

void print(const char* label, const SimulationResult& r) {
  std::printf("[ %-10s] %s at t = %.12g s, %d rows, %ld steps: %s\n", label,
              std::string(to_string(r.status)).c_str(), r.final_time, r.series.rows(),
              r.stats.steps, r.reason.c_str());
}

// Whether the run ended at an event the validity monitor located (as opposed to the end time or
// an integrator failure, which stop at the integrator's time).
bool located(SimulationStatus s) {
  return s == SimulationStatus::kCableSlack || s == SimulationStatus::kHoistLengthOutOfRange ||
         s == SimulationStatus::kSwayOutOfRange;
}

// The simulator's ODE (src/simulator.cpp, CraneOde, internal there): [q, qdot, W_in, W_diss]
// driven by open-loop inputs. Used only to step through knots the way the simulator must not.
class CraneOdeReplica final : public OdeSystem {
 public:
  CraneOdeReplica(const CraneModel& model, const OpenLoopInput& input)
      : model_(model), input_(input), ws_(model.make_workspace()), qdd_(model.dof()) {}
  int dimension() const override { return model_.state_size() + 2; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    const int d = model_.dof();
    const Eigen::Vector2d u(input_.f.evaluate(t), input_.tau.evaluate(t));
    model_.forward_dynamics(x.head(d), x.segment(d, d), u, qdd_, ws_);
    xdot.head(d) = x.segment(d, d);
    xdot.segment(d, d) = qdd_;
    xdot(2 * d) = model_.input_power(x.segment(d, d), u);
    xdot(2 * d + 1) = model_.dissipation_power(x.segment(d, d));
  }

 private:
  const CraneModel& model_;
  const OpenLoopInput& input_;
  CraneModel::Workspace ws_;
  VectorXd qdd_;
};

// What every run must leave behind, whatever its status.
void check_series(const CraneModel& model, const SimulationOptions& opt,
                  const SimulationResult& r) {
  const TimeSeries& ts = r.series;
  const int d = model.dof();
  ASSERT_GE(ts.rows(), 1);
  ASSERT_EQ(ts.column("t"), 0);
  EXPECT_EQ(ts.data.size(), static_cast<size_t>(ts.rows()) * ts.columns());
  EXPECT_EQ(ts.at(0, 0), 0.0);
  // Rows at multiples of output_interval; only the very last row may sit off the grid (an end
  // time or a located event).
  for (int i = 0; i + 1 < ts.rows(); ++i) {
    const double expected = i * opt.output_interval;
    ASSERT_NEAR(ts.at(i, 0), expected, kSampleTimeRelTol * std::max(1.0, expected)) << "row " << i;
  }
  for (int i = 1; i < ts.rows(); ++i) ASSERT_GT(ts.at(i, 0), ts.at(i - 1, 0)) << "row " << i;
  const int lr = ts.rows() - 1;
  const double t_last = ts.at(lr, 0);
  const bool on_grid =
      std::abs(t_last - lr * opt.output_interval) <= kSampleTimeRelTol * std::max(1.0, t_last);
  if (r.status == SimulationStatus::kFinished || located(r.status)) {
    // The run's last valid time is written, so nothing after the last sample is lost.
    EXPECT_EQ(t_last, r.final_time);
    EXPECT_LT((row_state(ts, lr, d) - r.final_state).cwiseAbs().maxCoeff(),
              kFinalRowRelTol * (1.0 + r.final_state.cwiseAbs().maxCoeff()));
  } else {
    // Integrator failures stop at the integrator's time; the last sample is at or before it.
    EXPECT_TRUE(on_grid) << "t_last = " << t_last;
    EXPECT_LE(t_last, r.final_time * (1.0 + kSampleTimeRelTol));
  }
  // The last row is inside the model's range.
  for (int c = 0; c < ts.columns(); ++c)
    EXPECT_TRUE(std::isfinite(ts.at(lr, c))) << ts.names[c] << " = " << ts.at(lr, c);
  const CraneParams& p = model.params();
  const double l_min = opt.min_hoist_length > 0 ? opt.min_hoist_length : 0.01 * p.nominal_length;
  const double slack_roundoff =
      kSlackRoundoffRel * p.gravity * (p.payload_mass + model.mass_per_length() * p.nominal_length);
  EXPECT_LT(std::abs(last(ts, "theta")), std::numbers::pi / 2);
  EXPECT_GT(last(ts, "hoist_length"), l_min);
  EXPECT_GE(last(ts, "phi"), -kDrumTolerance);
  EXPECT_GE(last(ts, "tension_winch"), opt.slack_tension - slack_roundoff);
  EXPECT_GE(last(ts, "tension_payload"), opt.slack_tension - slack_roundoff);
  EXPECT_TRUE(r.final_state.allFinite());
  EXPECT_EQ(r.final_state.size(), model.state_size());
  EXPECT_LE(r.final_time, opt.duration);
  EXPECT_FALSE(r.reason.empty());
}

// ---------------------------------------------------------------------------------------------
// kFinished
// ---------------------------------------------------------------------------------------------

TEST(SimulatorStatus, FinishedEndsExactlyAtTheDuration) {
  const CraneModel model(section34(2, 30.0));
  const Start s = hanging(model, 5.0, 0.05);
  OpenLoopInput input;
  input.tau.terms.push_back(holding());
  // 1.0 is a multiple of the interval; 0.7355 is not, so the end row is off the sample grid.
  for (double duration : {1.0, 0.7355}) {
    for (IntegratorKind kind : {IntegratorKind::kDopri5, IntegratorKind::kCvodeBdf}) {
      const SimulationOptions opt = options(kind, duration, 0.01);
      const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
      print("finished", r);
      ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
      EXPECT_EQ(r.final_time, duration);
      EXPECT_EQ(r.series.at(r.series.rows() - 1, 0), duration);
      EXPECT_EQ(r.series.rows(), static_cast<int>(std::floor(duration / 0.01 + 1e-9)) + 1 +
                                     (duration == 1.0 ? 0 : 1));
      EXPECT_TRUE(contains(r.reason, "end time")) << r.reason;
      check_series(model, opt, r);
    }
  }
  // RK4 with a step that does not divide the duration lands on it exactly as well.
  SimulationOptions opt = options(IntegratorKind::kRk4, 0.7355, 0.01);
  opt.integrator_options.fixed_step = 1e-4;
  const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  EXPECT_EQ(r.final_time, 0.7355);
  check_series(model, opt, r);
}

// ---------------------------------------------------------------------------------------------
// kCableSlack
// ---------------------------------------------------------------------------------------------

// The brake is turned into a motor paying out cable: at t = 0.2 s the torque steps from holding
// to minus holding. The light drum (mw r^2 / 2 = 0.1 kg m^2) then accelerates its rim at ~1000
// m/s^2, far faster than the payload can fall, and the elastic cable unloads within a fraction of
// the 72 rad/s winch-payload period: the tension crosses zero continuously, some time after the
// step.
TEST(SimulatorStatus, CableSlackIsLocatedWhereTheTensionCrossesZero) {
  const CraneModel model(section34(2, 30.0));
  const Start s = hanging(model, 5.0);
  const double tau_hold = model.hanging_equilibrium(s.q(coord::kPhi)).holding_torque;
  constexpr double kStepTime = 0.2;
  OpenLoopInput input;
  input.tau.terms.push_back(step(kStepTime, tau_hold, -tau_hold));
  for (IntegratorKind kind : {IntegratorKind::kDopri5, IntegratorKind::kCvodeBdf}) {
    const SimulationOptions opt = options(kind, 2.0, 0.001);
    const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
    print("slack", r);
    ASSERT_EQ(r.status, SimulationStatus::kCableSlack) << r.reason;
    EXPECT_TRUE(contains(r.reason, "slack")) << r.reason;
    EXPECT_TRUE(contains(r.reason, "tension")) << r.reason;
    EXPECT_GT(r.final_time, kStepTime);
    EXPECT_LT(r.final_time, kStepTime + kSlackDelayBound);
    EXPECT_GT(r.series.rows(), 200);  // the 0.2 s before the step are kept
    check_series(model, opt, r);
    // At the located time the smaller tension is at zero: >= -round-off (checked above) and not
    // above zero by more than the locator's resolution.
    const double t_min =
        std::min(last(r.series, "tension_winch"), last(r.series, "tension_payload"));
    std::printf("[ slack     ] min tension at the located time: %.3e N\n", t_min);
    EXPECT_LT(t_min, kLocatedTensionTol);
    // Independent check of the crossing: rerun to just before and just after the located time
    // (same tolerances, so the same trajectory up to the integrator's step choice): the first
    // finishes with a taut cable, the second ends slack.
    const double t_event = r.final_time;
    for (double dt : {-kRerunOffset, kRerunOffset}) {
      const SimulationOptions o2 = options(kind, t_event + dt, 0.001);
      const SimulationResult r2 = Simulator(model, input, o2).run(s.q, s.qdot);
      EXPECT_EQ(r2.status, dt < 0 ? SimulationStatus::kFinished : SimulationStatus::kCableSlack)
          << r2.reason;
      if (dt > 0) {
        std::printf("[ slack     ] rerun to t_event + %.0e s: located at t_event %+.2e s\n", dt,
                    r2.final_time - t_event);
        EXPECT_NEAR(r2.final_time, t_event, kRerunEventTimeTol);
      } else {
        const double taut =
            std::min(last(r2.series, "tension_winch"), last(r2.series, "tension_payload"));
        EXPECT_GT(taut, 0.0);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// kHoistLengthOutOfRange
// ---------------------------------------------------------------------------------------------

// 1.5 times the holding torque reels the payload in until l = min_hoist_length. The axial modes
// are damped at 5 % so that the tension oscillation the torque step starts (between ~m2 g and
// ~2 m2 g) dies out rather than growing as the cable shortens; undamped, three times the holding
// torque made the cable go slack before l_min was reached.
TEST(SimulatorStatus, ReelingInStopsAtMinHoistLength) {
  CraneParams p = section34(2, 30.0);
  p.cable_damping_ratio = 0.05;
  const CraneModel model(p);
  const Start s = hanging(model, 5.0, 0.02);
  OpenLoopInput input;
  input.tau.terms.push_back(holding(1.5));
  SimulationOptions opt = options(IntegratorKind::kDopri5, 5.0, 0.01);
  opt.min_hoist_length = 1.0;
  const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
  print("reel in", r);
  ASSERT_EQ(r.status, SimulationStatus::kHoistLengthOutOfRange) << r.reason;
  EXPECT_TRUE(contains(r.reason, "reeled in")) << r.reason;
  EXPECT_TRUE(contains(r.reason, "min_hoist_length")) << r.reason;
  EXPECT_GT(r.series.rows(), 10);
  check_series(model, opt, r);
  const double l_end = last(r.series, "hoist_length");
  std::printf("[ reel in   ] hoist length at the located time: %.15g m (min 1 m)\n", l_end);
  EXPECT_NEAR(l_end, opt.min_hoist_length, kLocatedLengthTol);
}

// No torque and a massless rigid cable (rho_c = 0, N = 0): at theta = 0 the winch equation is
// M22 phidd = -g r m2 with M22 = r^2 (mw / 2 + m2), so l = L - r phi accelerates uniformly at
// a = g m2 / (mw / 2 + m2), l(t) = l0 + a t^2 / 2, and the drum is empty (phi = 0, l = L) at
// t* = sqrt(2 (L - l0) / a). Nothing else moves: M12 and the theta forces vanish at theta = 0 with
// the trolley at rest.
TEST(SimulatorStatus, FreeFallUnwindsPastTheDrumAtTheAnalyticTime) {
  CraneParams p = section34(0, 5.0);
  p.cable_density = 0.0;
  const CraneModel model(p);
  constexpr double kL0 = 1.0;
  const Start s = hanging(model, kL0);
  const double a = p.gravity * p.payload_mass / (0.5 * p.winch_mass + p.payload_mass);
  const double t_star = std::sqrt(2.0 * (p.nominal_length - kL0) / a);
  for (IntegratorKind kind : {IntegratorKind::kDopri5, IntegratorKind::kRk4}) {
    const SimulationOptions opt = options(kind, 10.0, 0.01, 1e-12, 1e-14);
    const SimulationResult r = Simulator(model, OpenLoopInput{}, opt).run(s.q, s.qdot);
    print("free fall", r);
    ASSERT_EQ(r.status, SimulationStatus::kHoistLengthOutOfRange) << r.reason;
    EXPECT_TRUE(contains(r.reason, "unwound past the drum")) << r.reason;
    std::printf("[ free fall ] %s: t_end - t* = %.3e s (t* = %.12f s)\n",
                std::string(to_string(kind)).c_str(), r.final_time - t_star, t_star);
    // RK4 is exact for this quadratic too (it integrates polynomials of degree <= 3 exactly) and
    // its Hermite dense output is cubic, so the same tolerance applies.
    EXPECT_NEAR(r.final_time, t_star, kFreeFallTimeTol);
    EXPECT_NEAR(last(r.series, "hoist_length"), p.nominal_length, kLocatedLengthTol);
    EXPECT_NEAR(last(r.series, "theta"), 0.0, kFreeFallAtRestTol);
    EXPECT_NEAR(last(r.series, "x_a"), 0.0, kFreeFallAtRestTol);
    check_series(model, opt, r);
  }
}

// ---------------------------------------------------------------------------------------------
// kSwayOutOfRange
// ---------------------------------------------------------------------------------------------

// A 1e5 N push on the trolley leaves the payload behind: the trolley-and-winch (2005 kg here)
// accelerates at ~5 g, and in its frame the payload swings about an angle atan(5) ~ 79 deg, i.e.
// up to ~2 x 79 deg, through pi / 2 within a second. The drum is made heavy (mw = 2000 kg, 10 kg
// m^2) because with the Section 3.4 drum (0.1 kg m^2) the tension of ~5 m2 g reels the whole 25 m
// off the free winch first (hoist_length_out_of_range at 0.24 s).
TEST(SimulatorStatus, HugeTrolleyForceDrivesTheSwayOutOfRange) {
  for (int modes : {0, 2}) {
    CraneParams p = section34(modes, 30.0);
    p.winch_mass = 2000.0;
    const CraneModel model(p);
    const Start s = hanging(model, 5.0);
    OpenLoopInput input;
    input.f.terms.push_back(step(0.1, 0.0, 1e5));
    input.tau.terms.push_back(holding());
    const SimulationOptions opt = options(IntegratorKind::kDopri5, 5.0, 0.001);
    const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
    print("sway", r);
    ASSERT_EQ(r.status, SimulationStatus::kSwayOutOfRange) << r.reason;
    EXPECT_TRUE(contains(r.reason, "theta")) << r.reason;
    EXPECT_GT(r.series.rows(), 100);
    check_series(model, opt, r);
    const double theta_end = last(r.series, "theta");
    std::printf("[ sway      ] theta at the located time: pi/2 - %.3e rad\n",
                std::numbers::pi / 2 - std::abs(theta_end));
    // Rate |thetadot| <~ 1e2 rad/s, resolution 1e-13 s.
    EXPECT_NEAR(std::abs(theta_end), std::numbers::pi / 2, kLocatedAngleTol);
  }
}

// ---------------------------------------------------------------------------------------------
// kNonFiniteState
// ---------------------------------------------------------------------------------------------

// A table input ramping from 0 at t = 0.5 s to 1e300 N at 0.6 s: f(0.5 + s) = 1e301 s, so after
// s seconds xdot_a ~ 1e301 s^2 / 50 and the input power f xdot_a ~ 2e600 s^3 overflows for any
// s > 1e-100 s, far below the smallest step allowed: every step after the knot is non-finite. All
// three integrators report it as a non-finite state at the knot, after which nothing was integrated
// (CVODE retries the recoverable non-finite evaluations with smaller steps, then gives up; the
// integrator remembers why and reports kNonFinite).
TEST(SimulatorStatus, OverflowingInputIsANonFiniteState) {
  const CraneModel model(section34(2, 30.0));
  const Start s = hanging(model, 5.0, 0.05);
  OpenLoopInput input;
  input.f.terms.push_back(table({0.5, 0.6}, {0.0, 1e300}));
  input.tau.terms.push_back(holding());
  for (IntegratorKind kind :
       {IntegratorKind::kDopri5, IntegratorKind::kRk4, IntegratorKind::kCvodeBdf}) {
    SimulationOptions opt = options(kind, 2.0, 0.01);
    opt.integrator_options.fixed_step = 1e-4;  // omega h = 0.28 on the 2812 rad/s axial mode
    const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
    print("non-finite", r);
    ASSERT_EQ(r.status, SimulationStatus::kNonFiniteState) << r.reason;
    EXPECT_TRUE(contains(r.reason, "non-finite")) << r.reason;
    EXPECT_GE(r.final_time, 0.5);
    EXPECT_EQ(r.final_time, 0.5);
    EXPECT_GE(r.series.rows(), 50);
    check_series(model, opt, r);
  }
}

// ---------------------------------------------------------------------------------------------
// kStepSizeCollapse, kTooManySteps
// ---------------------------------------------------------------------------------------------

// At rest in the hanging equilibrium DOPRI5 takes long steps; a trolley force ramping from 0 at
// t = 0.5 s to 1 kN at 0.6 s (a table: continuous, so the knot is a restart and nothing else)
// excites the sway (~6 rad/s), which rtol = atol = 1e-10 cannot follow with steps above
// min_step = 0.05 (1 + t) s: omega h >~ 0.45 gives local errors ~1e-4. (With atol = 1e-14 the
// round-off accelerations ~1e-13 of the resting state already fail the error test at such steps.
// A force *step* at 0.5 s collapses earlier, at 0.23 s: the step landing on the knot sees the
// post-step force in its last stages -- the breakpoint bug of StepInputRk4TrajectoryEquals...)
TEST(SimulatorStatus, MinStepTooLargeIsAStepSizeCollapse) {
  const CraneModel model(section34(0, 30.0));
  const Start s = hanging(model, 5.0);
  OpenLoopInput input;
  input.f.terms.push_back(table({0.5, 0.6}, {0.0, 1e3}));
  input.tau.terms.push_back(holding());
  SimulationOptions opt = options(IntegratorKind::kDopri5, 5.0, 0.01, 1e-10, 1e-10);
  opt.integrator_options.min_step = 0.05;
  const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
  print("collapse", r);
  ASSERT_EQ(r.status, SimulationStatus::kStepSizeCollapse) << r.reason;
  EXPECT_TRUE(contains(r.reason, "step size collapsed")) << r.reason;
  EXPECT_EQ(r.final_time, 0.5);  // the first step after the knot fails
  EXPECT_EQ(r.series.rows(), 51);
  check_series(model, opt, r);
}

TEST(SimulatorStatus, MaxStepsExhaustedIsTooManySteps) {
  const CraneModel model(section34(2, 30.0));
  const Start s = hanging(model, 5.0, 0.05);
  OpenLoopInput input;
  input.tau.terms.push_back(holding());
  for (IntegratorKind kind :
       {IntegratorKind::kRk4, IntegratorKind::kDopri5, IntegratorKind::kCvodeBdf}) {
    SimulationOptions opt = options(kind, 1.0, 1e-4);
    opt.integrator_options.fixed_step = 1e-4;
    opt.integrator_options.max_steps = 10;
    const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
    print("max steps", r);
    ASSERT_EQ(r.status, SimulationStatus::kTooManySteps) << r.reason;
    EXPECT_TRUE(contains(r.reason, "too many steps")) << r.reason;
    EXPECT_EQ(r.stats.steps, 10);
    EXPECT_GT(r.final_time, 0.0);
    if (kind == IntegratorKind::kRk4) {
      EXPECT_NEAR(r.final_time, 10 * 1e-4, kRk4ClockTol);
      EXPECT_EQ(r.series.rows(), 11);
    }
    check_series(model, opt, r);
  }
}

// ---------------------------------------------------------------------------------------------
// Breakpoints
// ---------------------------------------------------------------------------------------------

// A softer, heavier cable (highest axial mode ~84 rad/s) so that RK4 at h = 0.01 s is stable.
CraneParams soft_cable(int modes) {
  CraneParams p = section34(modes, 30.0);
  p.cable_youngs_modulus = 5e8;
  p.cable_density = 3e4;
  return p;
}

struct Segment {
  double t0, t1;
  OpenLoopInput input;  // in the segment's own time, t - t0
};

struct SplitRun {
  VectorXd x;  // [q, qdot] at the end of the last segment
  long steps = 0;
};

// Runs the segments one after the other, each from the previous one's final state.
SplitRun run_split(const CraneModel& model, const Start& s, const std::vector<Segment>& segments,
                   const std::function<SimulationOptions(double)>& make_options) {
  const int d = model.dof();
  VectorXd q = s.q, qd = s.qdot;
  SplitRun out;
  for (const Segment& seg : segments) {
    const SimulationResult r =
        Simulator(model, seg.input, make_options(seg.t1 - seg.t0)).run(q, qd);
    EXPECT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    q = r.final_state.head(d);
    qd = r.final_state.tail(d);
    out.steps += r.stats.steps;
  }
  out.x.resize(2 * d);
  out.x << q, qd;
  return out;
}

// The crane ODE stepped by RK4 straight through every knot, as if there were no breakpoints.
VectorXd rk4_through_knots(const CraneModel& model, const OpenLoopInput& input, const Start& s,
                           double h, double t_end) {
  CraneOdeReplica ode(model, input);
  IntegratorOptions o;
  o.fixed_step = h;
  const std::unique_ptr<Integrator> rk4 = make_integrator(IntegratorKind::kRk4, o);
  VectorXd x0(ode.dimension());
  x0 << s.q, s.qdot, 0.0, 0.0;
  rk4->initialize(ode, 0.0, x0);
  while (rk4->time() < t_end) EXPECT_EQ(rk4->step(t_end), StepStatus::kOk);
  return rk4->state().head(model.state_size());
}

double max_rel_difference(const VectorXd& a, const VectorXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}

constexpr double kKnotA = 0.5, kKnotB = 0.77, kKnotC = 1.2345, kSplitEnd = 2.0, kSplitH = 0.01;

SimulationOptions rk4_options(double duration) {
  SimulationOptions o = options(IntegratorKind::kRk4, duration, 0.01);
  o.integrator_options.fixed_step = kSplitH;
  return o;
}

// A continuous piecewise-linear table f with knots at 0.5, 0.77 and 1.2345 s (0 -> 300 -> -200 N).
// With RK4 at a fixed step of 0.01 s the simulator must stop at each knot and restart the step
// grid there, so its trajectory equals four runs split by hand at the knots, each started from the
// previous one's final state with its input shifted in time.
TEST(SimulatorBreakpoints, TableKnotsRk4TrajectoryEqualsARunSplitByHand) {
  const CraneModel model(soft_cable(2));
  const Start s = hanging(model, 5.0, 0.05);
  const double tau = model.hanging_equilibrium(s.q(coord::kPhi)).holding_torque;
  OpenLoopInput whole;
  whole.f.terms.push_back(table({kKnotA, kKnotB, kKnotC}, {0.0, 300.0, -200.0}));
  whole.tau.terms.push_back(constant(tau));
  const SimulationOptions opt = rk4_options(kSplitEnd);
  const SimulationResult full = Simulator(model, whole, opt).run(s.q, s.qdot);
  ASSERT_EQ(full.status, SimulationStatus::kFinished) << full.reason;
  check_series(model, opt, full);

  std::vector<Segment> segments = {
      {0.0, kKnotA, {}}, {kKnotA, kKnotB, {}}, {kKnotB, kKnotC, {}}, {kKnotC, kSplitEnd, {}}};
  segments[0].input.f.terms.push_back(constant(0.0));
  segments[1].input.f.terms.push_back(table({0.0, kKnotB - kKnotA}, {0.0, 300.0}));
  segments[2].input.f.terms.push_back(table({0.0, kKnotC - kKnotB}, {300.0, -200.0}));
  segments[3].input.f.terms.push_back(constant(-200.0));
  for (Segment& seg : segments) seg.input.tau.terms.push_back(constant(tau));
  const SplitRun split = run_split(model, s, segments, rk4_options);
  const double diff = max_rel_difference(full.final_state, split.x);
  const double through =
      max_rel_difference(rk4_through_knots(model, whole, s, kSplitH, kSplitEnd), split.x);
  std::printf(
      "[ table     ] rk4 vs split by hand: %.2e relative (%ld vs %ld steps); stepping "
      "through the knots instead: %.2e\n",
      diff, full.stats.steps, split.steps, through);
  EXPECT_LT(diff, kSplitRunRelTol);
  EXPECT_GT(through, kTableStraddleEffect);
  // Landing on each knot adds one shortened step: 50 + 27 + 47 + 77 = 201.
  EXPECT_EQ(full.stats.steps, split.steps);
  EXPECT_EQ(full.stats.steps, 201);
  // Rows stay on the sample grid across the knots and record the input at their time.
  const TimeSeries& ts = full.series;
  const int fc = ts.column("f");
  for (int i = 0; i < ts.rows(); ++i)
    EXPECT_NEAR(ts.at(i, fc), whole.f.evaluate(ts.at(i, 0)), kInputColumnTol)
        << "t = " << ts.at(i, 0);
}

// A 500 N step in f at t = 1.2345 s, same comparison. The simulator stops at the knot, but the
// last step before it evaluates its final stage (and RK4's end-point slope) at t = 1.2345, where
// SignalTerm::evaluate already returns the value after the step (t >= time): the step that should
// end just before the jump sees it, and errs at first order (~h / 6 * 500 N / 525 kg in xdot_a).
// This is a bug in src/simulator.cpp (the right-hand side on [t_prev, t_break] must use the input's
// left limit at t_break); this test fails until it is fixed. The second half isolates it: a run
// that simply ends at the step time already differs from one whose input never steps.
TEST(SimulatorBreakpoints, StepInputRk4TrajectoryEqualsARunSplitByHand) {
  const CraneModel model(soft_cable(2));
  const Start s = hanging(model, 5.0, 0.05);
  const double tau = model.hanging_equilibrium(s.q(coord::kPhi)).holding_torque;
  OpenLoopInput whole;
  whole.f.terms.push_back(step(kKnotC, 0.0, 500.0));
  whole.tau.terms.push_back(constant(tau));
  const SimulationOptions opt = rk4_options(kSplitEnd);
  const SimulationResult full = Simulator(model, whole, opt).run(s.q, s.qdot);
  ASSERT_EQ(full.status, SimulationStatus::kFinished) << full.reason;
  check_series(model, opt, full);

  std::vector<Segment> segments = {{0.0, kKnotC, {}}, {kKnotC, kSplitEnd, {}}};
  segments[0].input.f.terms.push_back(constant(0.0));
  segments[1].input.f.terms.push_back(constant(500.0));
  for (Segment& seg : segments) seg.input.tau.terms.push_back(constant(tau));
  const SplitRun split = run_split(model, s, segments, rk4_options);
  const double diff = max_rel_difference(full.final_state, split.x);
  const double through =
      max_rel_difference(rk4_through_knots(model, whole, s, kSplitH, kSplitEnd), split.x);
  std::printf(
      "[ step      ] rk4 vs split by hand: %.2e relative (%ld vs %ld steps); stepping "
      "through the knot instead: %.2e\n",
      diff, full.stats.steps, split.steps, through);
  EXPECT_EQ(full.stats.steps, split.steps);  // 124 + 77: it does land on the knot
  EXPECT_GT(through, kStepStraddleEffect);
  EXPECT_LT(diff, kSplitRunRelTol)
      << "the simulator's RK4 run differs from the split run by " << diff
      << " (relative to max |x|): the steps ending at the knot used the input after the jump";

  // Isolation: end exactly at the step time. Only [0, 1.2345) is integrated, where f = 0.
  const SimulationResult to_knot = Simulator(model, whole, rk4_options(kKnotC)).run(s.q, s.qdot);
  ASSERT_EQ(to_knot.status, SimulationStatus::kFinished) << to_knot.reason;
  const double end_effect =
      max_rel_difference(to_knot.final_state, run_split(model, s, {segments[0]}, rk4_options).x);
  std::printf("[ step      ] run ending at the step time vs f = 0 throughout: %.2e relative\n",
              end_effect);
  EXPECT_LT(end_effect, kSplitRunRelTol)
      << "a run ending at a step input's time integrates its last step with the post-step value";

  // DOPRI5 hides the bug behind its error control (accurate, but it rejects and shrinks steps
  // towards every step-input knot); print what that costs.
  auto dopri5 = [](double duration) {
    return options(IntegratorKind::kDopri5, duration, 0.01, 1e-10, 1e-12);
  };
  const SimulationResult d_full = Simulator(model, whole, dopri5(kSplitEnd)).run(s.q, s.qdot);
  const SplitRun d_split = run_split(model, s, segments, dopri5);
  std::printf(
      "[ step      ] dopri5 vs split by hand: %.2e relative; %ld steps (%ld rejected) vs "
      "%ld split\n",
      max_rel_difference(d_full.final_state, d_split.x), d_full.stats.steps,
      d_full.stats.rejected_steps, d_split.steps);
  EXPECT_LT(max_rel_difference(d_full.final_state, d_split.x), kDopri5SplitRelTol);
}

// Knots at or beyond the end time, or at t <= 0, are not breakpoints and do not disturb the run.
TEST(SimulatorBreakpoints, KnotsOutsideTheRunAreIgnored) {
  const CraneModel model(soft_cable(0));
  const Start s = hanging(model, 5.0, 0.05);
  OpenLoopInput input;
  input.f.terms.push_back(step(0.0, 0.0, 10.0));
  input.f.terms.push_back(step(1.0, 0.0, 10.0));  // exactly at the end
  input.f.terms.push_back(step(3.0, 0.0, 10.0));
  input.tau.terms.push_back(holding());
  SimulationOptions opt = options(IntegratorKind::kRk4, 1.0, 0.01);
  opt.integrator_options.fixed_step = 0.01;
  const SimulationResult r = Simulator(model, input, opt).run(s.q, s.qdot);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  EXPECT_EQ(r.stats.steps, 100);
  check_series(model, opt, r);
}

// An invalid initial state ends the run at t = 0 with the reason saying so.
TEST(SimulatorStatus, InvalidInitialStateEndsAtTimeZero) {
  const CraneModel model(section34(0, 30.0));
  Start s = hanging(model, 5.0);
  s.q(coord::kTheta) = 2.0;  // beyond pi / 2
  const SimulationOptions opt = options(IntegratorKind::kDopri5, 1.0, 0.01);
  const SimulationResult r = Simulator(model, OpenLoopInput{}, opt).run(s.q, s.qdot);
  EXPECT_EQ(r.status, SimulationStatus::kSwayOutOfRange);
  EXPECT_TRUE(contains(r.reason, "initial state invalid")) << r.reason;
  EXPECT_EQ(r.final_time, 0.0);
  EXPECT_EQ(r.series.rows(), 0);
}

}  // namespace
}  // namespace cranelab

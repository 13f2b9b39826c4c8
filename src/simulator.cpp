#include "cranelab/simulator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include <fmt/format.h>

namespace cranelab {
namespace {

using Eigen::VectorXd;

// Inputs seen from inside one integration segment (t_start, t_end]: at the segment's end they take
// their left limit, so the stages of the step that lands on a breakpoint never see the value that
// only starts there.
class SegmentClock {
 public:
  void set_end(double t_end) {
    end_ = t_end;
    left_of_end_ = std::nextafter(t_end, -std::numeric_limits<double>::infinity());
  }
  double input_time(double t) const { return t < end_ ? t : left_of_end_; }

 private:
  double end_ = std::numeric_limits<double>::infinity();
  double left_of_end_ = std::numeric_limits<double>::infinity();
};

// The plant driven by open-loop inputs, with the two energy quadratures appended.
class CraneOde final : public OdeSystem {
 public:
  CraneOde(const CraneModel& model, const OpenLoopInput& input, const SegmentClock& clock)
      : model_(model), input_(input), clock_(clock), ws_(model.make_workspace()),
        qdd_(model.dof()) {}

  int dimension() const override { return model_.state_size() + 2; }

  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    const int d = model_.dof();
    const auto q = x.head(d);
    const auto qd = x.segment(d, d);
    const double ti = clock_.input_time(t);
    const Eigen::Vector2d u(input_.f.evaluate(ti), input_.tau.evaluate(ti));
    model_.forward_dynamics(q, qd, u, qdd_, ws_);
    xdot.head(d) = qd;
    xdot.segment(d, d) = qdd_;
    xdot(2 * d) = model_.input_power(qd, u);
    xdot(2 * d + 1) = model_.dissipation_power(qd);
  }

 private:
  const CraneModel& model_;
  const OpenLoopInput& input_;
  const SegmentClock& clock_;
  CraneModel::Workspace ws_;
  VectorXd qdd_;
};

// What the validity monitor sees at one instant. Each margin is >= 0 while the model is valid.
struct Validity {
  double hoist_margin;  // l - l_min [m]
  double drum_margin;   // phi [rad]: the drum cannot hold negative cable
  double sway_margin;   // pi/2 - |theta| [rad]
  double slack_margin;  // min tension - slack_tension [N]
  bool finite;
  CableTension tension;
  double hoist_length;
  double theta;
  double phi;

  bool valid() const {
    return finite && hoist_margin > 0.0 && drum_margin >= -kDrumTolerance && sway_margin > 0.0 &&
           slack_margin >= 0.0;
  }
  // Round-off allowance below phi = 0, so a run that starts with the drum empty is not stopped
  // by the last bits of a state that has not moved.
  static constexpr double kDrumTolerance = 1e-12;
};

// Evaluates everything a sample row and the validity monitor need, reusing one workspace.
class Probe {
 public:
  Probe(const CraneModel& model, const OpenLoopInput& input, const SimulationOptions& options,
        const SegmentClock& clock)
      : model_(model),
        input_(input),
        clock_(clock),
        ws_(model.make_workspace()),
        qdd_(model.dof()),
        min_length_(options.min_hoist_length > 0.0 ? options.min_hoist_length
                                                   : 0.01 * model.params().nominal_length),
        slack_(options.slack_tension),
        // Tensions are differences of forces of order the hanging weight; allow their round-off
        // below the threshold, so a cable released at exactly zero tension is not called slack.
        slack_roundoff_(1e-9 * model.params().gravity *
                        (model.params().payload_mass +
                         model.mass_per_length() * model.params().nominal_length)) {}

  double min_length() const { return min_length_; }

  Validity check(double t, const VectorXd& x) {
    const int d = model_.dof();
    Validity v{};
    v.finite = x.allFinite();
    if (!v.finite) return v;
    const auto q = x.head(d);
    const auto qd = x.segment(d, d);
    const double ti = clock_.input_time(t);
    u_ = Eigen::Vector2d(input_.f.evaluate(ti), input_.tau.evaluate(ti));
    model_.forward_dynamics(q, qd, u_, qdd_, ws_);
    v.finite = qdd_.allFinite();
    v.hoist_length = model_.hoist_length(q);
    v.phi = q(coord::kPhi);
    v.theta = q(coord::kTheta);
    v.tension = model_.tension(q, qd, qdd_);
    v.hoist_margin = v.hoist_length - min_length_;
    v.drum_margin = v.phi;
    v.sway_margin = std::numbers::pi / 2 - std::abs(v.theta);
    v.slack_margin = std::min(v.tension.winch, v.tension.payload) - slack_ + slack_roundoff_;
    return v;
  }

  // Appends one row; check(t, x) must have been called for this (t, x) just before.
  void record(double t, const VectorXd& x, const Validity& v, TimeSeries& ts) {
    const int d = model_.dof();
    const auto q = x.head(d);
    const auto qd = x.segment(d, d);
    auto& out = ts.data;
    out.push_back(t);
    for (int i = 0; i < 2 * d; ++i) out.push_back(x(i));
    const Eigen::Vector2d p = model_.payload_position(q), pv = model_.payload_velocity(q, qd);
    out.insert(out.end(), {p(0), p(1), pv(0), pv(1), u_(0), u_(1), v.hoist_length,
                           v.tension.winch, v.tension.payload});
    const double kinetic = model_.kinetic_energy(q, qd, ws_);
    const double potential = model_.potential_energy(q);
    out.insert(out.end(), {kinetic, potential, kinetic + potential, x(2 * d), x(2 * d + 1)});
  }

 private:
  const CraneModel& model_;
  const OpenLoopInput& input_;
  const SegmentClock& clock_;
  CraneModel::Workspace ws_;
  VectorXd qdd_;
  Eigen::Vector2d u_ = Eigen::Vector2d::Zero();
  double min_length_;
  double slack_;
  double slack_roundoff_;
};

TimeSeries make_series_header(const CraneModel& model) {
  TimeSeries ts;
  auto add = [&](std::string name, std::string unit) {
    ts.names.push_back(std::move(name));
    ts.units.push_back(std::move(unit));
  };
  add("t", "s");
  add("x_a", "m");
  add("phi", "rad");
  add("theta", "rad");
  for (int k = 1; k <= model.modes(); ++k) add(fmt::format("q_e{}", k), "m");
  add("xdot_a", "m/s");
  add("phidot", "rad/s");
  add("thetadot", "rad/s");
  for (int k = 1; k <= model.modes(); ++k) add(fmt::format("qdot_e{}", k), "m/s");
  add("payload_x", "m");
  add("payload_y", "m");
  add("payload_vx", "m/s");
  add("payload_vy", "m/s");
  add("f", "N");
  add("tau", "N m");
  add("hoist_length", "m");
  add("tension_winch", "N");
  add("tension_payload", "N");
  add("kinetic_energy", "J");
  add("potential_energy", "J");
  add("energy", "J");
  add("work_in", "J");
  add("dissipated", "J");
  return ts;
}

// Why a state is invalid, in words, with the offending value.
std::pair<SimulationStatus, std::string> describe(const Validity& v, double t, double min_length,
                                                  double slack) {
  if (!v.finite) return {SimulationStatus::kNonFiniteState,
                         fmt::format("state became non-finite at t = {:.9g} s", t)};
  if (v.hoist_margin <= 0.0)
    return {SimulationStatus::kHoistLengthOutOfRange,
            fmt::format("cable reeled in to the minimum at t = {:.9g} s: hoist length {:.6g} m <= "
                        "min_hoist_length {:.6g} m",
                        t, v.hoist_length, min_length)};
  if (v.drum_margin < -Validity::kDrumTolerance)
    return {SimulationStatus::kHoistLengthOutOfRange,
            fmt::format("cable unwound past the drum's end at t = {:.9g} s: phi = {:.6g} rad < 0 "
                        "(hoist length {:.6g} m > nominal length)",
                        t, v.phi, v.hoist_length)};
  if (v.sway_margin <= 0.0)
    return {SimulationStatus::kSwayOutOfRange,
            fmt::format("sway left (-pi/2, pi/2) at t = {:.9g} s: theta = {:.6g} rad", t, v.theta)};
  return {SimulationStatus::kCableSlack,
          fmt::format("cable went slack at t = {:.9g} s: tension at winch {:.6g} N, at payload "
                      "{:.6g} N, below slack_tension = {:.6g} N",
                      t, v.tension.winch, v.tension.payload, slack)};
}

}  // namespace

std::string_view to_string(SimulationStatus status) {
  switch (status) {
    case SimulationStatus::kFinished: return "finished";
    case SimulationStatus::kCableSlack: return "cable_slack";
    case SimulationStatus::kHoistLengthOutOfRange: return "hoist_length_out_of_range";
    case SimulationStatus::kSwayOutOfRange: return "sway_out_of_range";
    case SimulationStatus::kNonFiniteState: return "non_finite_state";
    case SimulationStatus::kStepSizeCollapse: return "step_size_collapse";
    case SimulationStatus::kTooManySteps: return "too_many_steps";
  }
  return "unknown";
}

int TimeSeries::column(std::string_view name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  return it == names.end() ? -1 : static_cast<int>(it - names.begin());
}

Simulator::Simulator(const CraneModel& model, OpenLoopInput input, SimulationOptions options)
    : model_(model), input_(std::move(input)), options_(std::move(options)) {}

SimulationResult Simulator::run(const VectorXd& q0, const VectorXd& qdot0) const {
  const auto wall_start = std::chrono::steady_clock::now();
  const int d = model_.dof();
  const double t_end = options_.duration;

  OpenLoopInput input = input_;
  const double holding = model_.hanging_equilibrium(q0(coord::kPhi)).holding_torque;
  for (Signal* s : {&input.f, &input.tau})
    for (SignalTerm& term : s->terms)
      if (term.kind == SignalTerm::Kind::kHolding) term.value = term.scale * holding;

  SegmentClock clock;
  CraneOde ode(model_, input, clock);
  Probe probe(model_, input, options_, clock);
  SimulationResult result;
  result.series = make_series_header(model_);
  const size_t expected_rows = static_cast<size_t>(t_end / options_.output_interval) + 2;
  result.series.data.reserve(expected_rows * result.series.columns());

  VectorXd x0(ode.dimension());
  x0 << q0, qdot0, 0.0, 0.0;
  VectorXd x = x0;

  auto finish = [&](SimulationStatus status, std::string reason, double t, const VectorXd& xs) {
    result.status = status;
    result.reason = std::move(reason);
    result.final_time = t;
    result.final_state = xs.head(2 * d);
    result.wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    return result;
  };

  Validity v = probe.check(0.0, x0);
  if (!v.valid()) {
    auto [status, reason] = describe(v, 0.0, probe.min_length(), options_.slack_tension);
    return finish(status, "initial state invalid: " + reason, 0.0, x0);
  }
  probe.record(0.0, x0, v, result.series);

  std::vector<double> breaks;
  input.f.append_breakpoints(breaks);
  input.tau.append_breakpoints(breaks);
  std::erase_if(breaks, [&](double b) { return !(b > 0.0 && b < t_end); });
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
  breaks.push_back(t_end);

  std::unique_ptr<Integrator> integrator =
      make_integrator(options_.integrator, options_.integrator_options);
  integrator->initialize(ode, 0.0, x0);

  const double dt_out = options_.output_interval;
  long next_sample = 1;
  double t_checked = 0.0;  // last time known valid
  VectorXd xs(ode.dimension());

  // Finds the first invalid time in (t_checked, t_bad] on the dense output of the last step.
  auto locate = [&](double t_lo, double t_hi) {
    for (int it = 0; it < 60 && t_hi - t_lo > 1e-13 * std::max(1.0, t_hi); ++it) {
      const double tm = 0.5 * (t_lo + t_hi);
      integrator->interpolate(tm, xs);
      if (probe.check(tm, xs).valid()) t_lo = tm; else t_hi = tm;
    }
    return std::make_pair(t_lo, t_hi);
  };
  auto stop_invalid = [&](double t_lo, double t_hi) {
    auto [good, bad] = locate(t_lo, t_hi);
    integrator->interpolate(bad, xs);
    const Validity vb = probe.check(bad, xs);
    auto [status, reason] = describe(vb, bad, probe.min_length(), options_.slack_tension);
    integrator->interpolate(good, xs);
    const Validity vg = probe.check(good, xs);
    if (vg.valid() && good > result.series.at(result.series.rows() - 1, 0))
      probe.record(good, xs, vg, result.series);
    return finish(status, reason, good, xs);
  };

  for (size_t segment = 0; segment < breaks.size(); ++segment) {
    const double t_break = breaks[segment];
    clock.set_end(t_break);
    // Restart after a breakpoint only now, so the derivative at the restart sees the new input.
    if (segment > 0) integrator->reinitialize(integrator->time(), integrator->state());
    while (integrator->time() < t_break) {
      const StepStatus st = integrator->step(t_break);
      if (st != StepStatus::kOk) {
        const double t = integrator->time();
        const SimulationStatus status = st == StepStatus::kNonFinite ? SimulationStatus::kNonFiniteState
                                        : st == StepStatus::kTooManySteps ? SimulationStatus::kTooManySteps
                                                                          : SimulationStatus::kStepSizeCollapse;
        result.stats = integrator->stats();
        return finish(status,
                      fmt::format("integrator {} stopped at t = {:.9g} s: {}", integrator->name(), t,
                                  status == SimulationStatus::kTooManySteps
                                      ? "too many steps"
                                      : status == SimulationStatus::kNonFiniteState
                                            ? "the state or its derivative became non-finite"
                                            : "the step size collapsed"),
                      t, integrator->state());
      }
      const double t = integrator->time();
      // Samples inside this step, each also checked for validity.
      while (true) {
        const double ts = next_sample * dt_out;
        if (ts > t * (1.0 + 1e-14) || ts > t_end * (1.0 + 1e-14)) break;
        const double tsc = std::min(ts, t);
        integrator->interpolate(tsc, xs);
        const Validity vs = probe.check(tsc, xs);
        if (!vs.valid()) {
          result.stats = integrator->stats();
          return stop_invalid(t_checked, tsc);
        }
        probe.record(tsc, xs, vs, result.series);
        t_checked = tsc;
        ++next_sample;
      }
      const Validity ve = probe.check(t, integrator->state());
      if (!ve.valid()) {
        result.stats = integrator->stats();
        return stop_invalid(t_checked, t);
      }
      t_checked = t;
    }
  }
  result.stats = integrator->stats();
  x = integrator->state();
  if (result.series.at(result.series.rows() - 1, 0) < t_end * (1.0 - 1e-14)) {
    const Validity ve = probe.check(t_end, x);
    probe.record(t_end, x, ve, result.series);
  }
  return finish(SimulationStatus::kFinished,
                fmt::format("reached the end time {:.9g} s", t_end), t_end, x);
}

}  // namespace cranelab

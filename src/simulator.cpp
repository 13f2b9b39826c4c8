#include "cranelab/simulator.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <optional>
#include <random>

#include <fmt/format.h>

#include "closed_loop_system.h"

namespace cranelab {
namespace {

using Eigen::VectorXd;

using detail::CraneOde;
using detail::InputSource;
using detail::SegmentClock;


// Rig-like measurement of x_a, phi, theta at the sample times (SensingOptions): quantisation,
// noise, first-order low-pass on positions and s w / (s + w) on rates, both by Tustin at the
// sample period. Axial coordinates pass through ideal.
class Sensor {
 public:
  Sensor(const SensingOptions& options, double period, int dof)
      : options_(options), period_(period), q_(dof), qd_(dof), rng_(options.seed) {}

  const VectorXd& q() const { return q_; }
  const VectorXd& qdot() const { return qd_; }

  void measure(const Eigen::Ref<const VectorXd>& q, const Eigen::Ref<const VectorXd>& qd) {
    q_ = q;
    qd_ = qd;
    if (options_.kind == SensingOptions::Kind::kIdeal) return;
    const double two_over_h = 2.0 / period_;
    for (int i = 0; i < 3; ++i) {
      double raw = q(i);
      if (options_.noise_std(i) > 0.0) raw += options_.noise_std(i) * normal_(rng_);
      if (options_.resolution(i) > 0.0)
        raw = options_.resolution(i) * std::round(raw / options_.resolution(i));
      if (!started_) {
        // Filters start at rest on the first reading (the rig is switched on at rest).
        raw_prev_(i) = raw;
        pos_(i) = raw;
        rate_(i) = qd(i);
      } else {
        const double wp = 2.0 * std::numbers::pi * options_.position_cutoff_hz;
        if (wp > 0.0) {
          pos_(i) = ((two_over_h - wp) * pos_(i) + wp * (raw + raw_prev_(i))) / (two_over_h + wp);
        } else {
          pos_(i) = raw;
        }
        const double wr = 2.0 * std::numbers::pi * options_.rate_cutoff_hz;
        rate_(i) = ((two_over_h - wr) * rate_(i) + wr * two_over_h * (raw - raw_prev_(i))) /
                   (two_over_h + wr);
        raw_prev_(i) = raw;
      }
      q_(i) = pos_(i);
      qd_(i) = rate_(i);
    }
    started_ = true;
  }

 private:
  SensingOptions options_;
  double period_;
  VectorXd q_, qd_;
  Eigen::Vector3d raw_prev_ = Eigen::Vector3d::Zero(), pos_ = Eigen::Vector3d::Zero(),
                  rate_ = Eigen::Vector3d::Zero();
  bool started_ = false;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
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

// Sampled closed loop: what the loop holds between samples, for the rows and the metrics.
struct SampledTally {
  VectorXd z;                  // controller state since the last sample
  ControlOutput out;           // the law's output at the last sample
  double t_sample = 0.0;       // time of the last sample
  double supply = 0.0;         // int y'w dt up to t_sample
  double effort_f = 0.0;       // int f^2 dt up to t_sample
  double effort_tau = 0.0;     // int tau^2 dt up to t_sample
  Eigen::Vector2d u = Eigen::Vector2d::Zero();  // applied (held) input
};

// Evaluates everything a sample row and the validity monitor need, reusing one workspace.
class Probe {
 public:
  Probe(const CraneModel& model, const InputSource& source, const SimulationOptions& options,
        const SegmentClock& clock, const ClosedLoopOptions* loop, const SampledTally* tally,
        int diagnostics)
      : model_(model),
        source_(source),
        clock_(clock),
        loop_(loop),
        tally_(tally),
        diagnostics_(diagnostics),
        qdd_(model.dof()),
        zdot_(source.controller_states()),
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
    u_ = source_.evaluate(ti, x, zdot_, out_);
    model_.observe(q, qd, u_, qdd_, snapshot_);
    v.finite = qdd_.allFinite() && u_.allFinite();
    return fill(x, snapshot_.tension, v);
  }

  // The same from xdot = f(t, x) already evaluated (the integrator's last stage): qddot is its
  // second block. Leaves the input and controller output of the last check() unchanged, so it
  // must not be followed by record().
  Validity check_with_rates(const VectorXd& x, const VectorXd& xdot) {
    const int d = model_.dof();
    Validity v{};
    v.finite = x.allFinite() && xdot.allFinite();
    if (!v.finite) return v;
    qdd_ = xdot.segment(d, d);
    return fill(x, model_.tension(x.head(d), x.segment(d, d), qdd_), v);
  }

  // Appends one row; check(t, x) must have been called for this (t, x) just before (its model
  // snapshot is the row's).
  void record(double t, const VectorXd& x, const Validity& v, TimeSeries& ts) {
    // The row is written through a pointer into storage grown by one row: push_back's capacity
    // check per number cost more than the numbers.
    std::vector<double>& data = ts.data;
    const std::size_t start = data.size();
    data.resize(start + static_cast<std::size_t>(ts.columns()));
    [[maybe_unused]] const double* end = write_row(t, x, v, data.data() + start);
    assert(end == data.data() + data.size());
  }

  // The law evaluated for the rates and the passive pair only (ControlOutput::rates_only): a row
  // then holds the storage and diagnostics of an earlier full evaluation. Continuous mode only:
  // sampled mode evaluates the law at its samples, not here.
  void set_rates_only(bool rates_only) { out_.rates_only = rates_only; }
  // The law's storage at input time ti (SegmentClock::input_time) and state x, evaluated in full
  // whatever set_rates_only says (continuous mode).
  double storage_at(double ti, const VectorXd& x) {
    const bool rates_only = out_.rates_only;
    out_.rates_only = false;
    (void)source_.evaluate(ti, x, zdot_, out_);
    out_.rates_only = rates_only;
    return out_.storage;
  }

  // The row of check(t, x), as record() appends it, into out; returns the end of the row.
  double* write_row(double t, const VectorXd& x, const Validity& v, double* out) const {
    const int d = model_.dof();
    const auto put = [&out](std::initializer_list<double> values) {
      for (const double value : values) *out++ = value;
    };
    *out++ = t;
    for (int i = 0; i < 2 * d; ++i) *out++ = x(i);
    const ModelSnapshot& m = snapshot_;
    put({m.payload_position(0), m.payload_position(1), m.payload_velocity(0), m.payload_velocity(1),
         u_(0), u_(1), v.hoist_length, v.tension.winch, v.tension.payload});
    const double kinetic = m.kinetic_energy, potential = m.potential_energy;
    put({kinetic, potential, kinetic + potential, x(2 * d), x(2 * d + 1)});
    if (loop_ != nullptr) {
      if (loop_->reference) {
        const TrajectoryPoint r = loop_->reference->evaluate(t);
        put({r.pos(0), r.pos(1), r.vel(0), r.vel(1)});
      }
      const int nz = source_.controller_states();
      if (source_.kind() == InputSource::Kind::kContinuous) {
        const int k = 2 * d + 2;
        for (int i = 0; i < nz; ++i) *out++ = x(k + i);
        for (int i = 0; i < diagnostics_; ++i) *out++ = at(out_.diagnostics, i);
        put({out_.passive_output(0), out_.passive_output(1), out_.passive_input(0),
             out_.passive_input(1), x(k + nz), out_.storage, x(k + nz + 1), x(k + nz + 2)});
      } else {
        const SampledTally& s = *tally_;
        const double dt = t - s.t_sample;  // the held input's contribution since the last sample
        for (int i = 0; i < nz; ++i) *out++ = s.z(i);
        for (int i = 0; i < diagnostics_; ++i) *out++ = at(s.out.diagnostics, i);
        put({s.out.passive_output(0), s.out.passive_output(1), s.out.passive_input(0),
             s.out.passive_input(1), s.supply + dt * s.out.passive_output.dot(s.out.passive_input),
             s.out.storage, s.effort_f + dt * s.u(0) * s.u(0),
             s.effort_tau + dt * s.u(1) * s.u(1)});
      }
    }
    return out;
  }

 private:
  Validity fill(const VectorXd& x, const CableTension& tension, Validity& v) const {
    const auto q = x.head(model_.dof());
    v.hoist_length = model_.hoist_length(q);
    v.phi = q(coord::kPhi);
    v.theta = q(coord::kTheta);
    v.tension = tension;
    v.hoist_margin = v.hoist_length - min_length_;
    v.drum_margin = v.phi;
    v.sway_margin = std::numbers::pi / 2 - std::abs(v.theta);
    v.slack_margin = std::min(v.tension.winch, v.tension.payload) - slack_ + slack_roundoff_;
    return v;
  }

  static double at(const DiagnosticVector& v, int i) {
    return i < v.size() ? v(i) : std::numeric_limits<double>::quiet_NaN();
  }

  const CraneModel& model_;
  const InputSource& source_;
  const SegmentClock& clock_;
  const ClosedLoopOptions* loop_;
  const SampledTally* tally_;
  int diagnostics_;
  VectorXd qdd_;
  ModelSnapshot snapshot_{};
  VectorXd zdot_;
  ControlOutput out_;
  Eigen::Vector2d u_ = Eigen::Vector2d::Zero();
  double min_length_;
  double slack_;
  double slack_roundoff_;
};

TimeSeries make_series_header(const CraneModel& model, const Controller* controller,
                              const ClosedLoopOptions* loop) {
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
  if (controller == nullptr) return ts;
  if (loop->reference) {
    add("rho_d_x", "m");
    add("rho_d_y", "m");
    add("rhodot_d_x", "m/s");
    add("rhodot_d_y", "m/s");
  }
  for (const ChannelName& c : controller->state_names()) add(c.name, c.unit);
  for (const ChannelName& c : controller->diagnostic_names()) add(c.name, c.unit);
  add("passive_output_1", "");
  add("passive_output_2", "");
  add("passive_input_1", "");
  add("passive_input_2", "");
  add("supply", "J");
  add("storage", "J");
  add("effort_f", "N^2 s");
  add("effort_tau", "N^2 m^2 s");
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

// Tracking, sway, effort and passivity figures of a closed-loop run, from its rows in order
// (time-weighted by the trapezoidal rule, so a final short row counts for its length only). A run
// that keeps its rows feeds them all at its end (compute_metrics); a metrics-only run feeds each
// row as it is taken and keeps none. The same operations in the same order: the same numbers.
class MetricsAccumulator {
 public:
  MetricsAccumulator(const TimeSeries& header, const Controller& controller,
                     const ClosedLoopOptions& loop)
      : reference_(loop.reference.has_value()),
        passivity_(controller.has_passivity_theorem()),
        ct_(header.column("t")),
        ctheta_(header.column("theta")),
        cf_(header.column("f")),
        ctau_(header.column("tau")),
        ceffort_f_(header.column("effort_f")),
        ceffort_tau_(header.column("effort_tau")),
        csupply_(header.column("supply")),
        cstorage_(header.column("storage")) {
    if (reference_) {
      // The end of the last segment that moves the payload; the sway left after it.
      t_still_ = loop.reference->start_time();
      for (const TrajectorySegment& seg : loop.reference->segments())
        if (seg.rho_f != seg.rho_i) t_still_ = seg.t_end;
      const char* const names[4][2] = {{"payload_x", "rho_d_x"},
                                       {"payload_vx", "rhodot_d_x"},
                                       {"payload_y", "rho_d_y"},
                                       {"payload_vy", "rhodot_d_y"}};
      for (int e = 0; e < 4; ++e) {
        errors_[e].actual = header.column(names[e][0]);
        errors_[e].desired = header.column(names[e][1]);
      }
    }
  }

  void add(const double* row) {
    const double t = row[ct_];
    const bool first = rows_ == 0;
    if (first) t_first_ = t;
    if (reference_) {
      for (Error& e : errors_) {
        const double v = row[e.actual] - row[e.desired];
        if (first)
          e.first = v;
        else
          e.sum += 0.5 * (t - t_last_) * (v * v + e.last * e.last);
        e.max_abs = std::max(e.max_abs, std::abs(v));
        e.last = v;
      }
    }
    const double theta = row[ctheta_];
    max_abs_theta_ = std::max(max_abs_theta_, std::abs(theta));
    if (reference_ && t >= t_still_)
      residual_ = std::max(std::isnan(residual_) ? 0.0 : residual_, std::abs(theta));
    peak_f_ = std::max(peak_f_, std::abs(row[cf_]));
    peak_tau_ = std::max(peak_tau_, std::abs(row[ctau_]));
    effort_f_ = row[ceffort_f_];
    effort_tau_ = row[ceffort_tau_];
    supply_ = row[csupply_];
    if (first) storage_first_ = row[cstorage_];
    storage_last_ = row[cstorage_];
    t_last_ = t;
    ++rows_;
  }

  // The law's storage at the last row, where that row was taken without it (set_rates_only).
  void set_last_storage(double v) { storage_last_ = v; }

  std::vector<std::pair<std::string, double>> result() const {
    std::vector<std::pair<std::string, double>> m;
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double span = rows_ > 1 ? t_last_ - t_first_ : 0.0;
    const auto rms = [&](const Error& e) {
      if (span <= 0.0) return std::abs(rows_ == 0 ? nan : e.first);
      return std::sqrt(e.sum / span);
    };
    if (reference_ && rows_ > 0) {
      static constexpr const char* kNames[2][6] = {
          {"rms_position_error_x", "max_position_error_x", "final_position_error_x",
           "rms_velocity_error_x", "max_velocity_error_x", "final_velocity_error_x"},
          {"rms_position_error_y", "max_position_error_y", "final_position_error_y",
           "rms_velocity_error_y", "max_velocity_error_y", "final_velocity_error_y"}};
      for (int k = 0; k < 2; ++k) {
        const Error &p = errors_[2 * k], &v = errors_[2 * k + 1];
        m.emplace_back(kNames[k][0], rms(p));
        m.emplace_back(kNames[k][1], p.max_abs);
        m.emplace_back(kNames[k][2], p.last);
        m.emplace_back(kNames[k][3], rms(v));
        m.emplace_back(kNames[k][4], v.max_abs);
        m.emplace_back(kNames[k][5], v.last);
      }
    }
    m.emplace_back("max_abs_theta", max_abs_theta_);
    if (reference_) m.emplace_back("residual_sway_after", t_still_);
    m.emplace_back("residual_sway", residual_);
    m.emplace_back("peak_abs_f", peak_f_);
    m.emplace_back("peak_abs_tau", peak_tau_);
    m.emplace_back("effort_f", rows_ > 0 ? effort_f_ : nan);
    m.emplace_back("effort_tau", rows_ > 0 ? effort_tau_ : nan);
    if (passivity_ && rows_ > 0) {
      m.emplace_back("supply", supply_);
      m.emplace_back("storage_initial", storage_first_);
      m.emplace_back("storage_final", storage_last_);
      // The theorems' passivity inequality int y'w >= -V(0): this margin must be >= 0.
      m.emplace_back("passivity_margin", supply_ + storage_first_);
      // The dissipation inequality V(T) - V(0) <= int y'w: this must be >= 0 as well.
      m.emplace_back("dissipation_margin", supply_ - (storage_last_ - storage_first_));
    }
    return m;
  }

 private:
  // A tracking error, payload minus desired, of one axis' position or velocity.
  struct Error {
    int actual = 0, desired = 0;  // columns
    double first = 0.0, last = 0.0, sum = 0.0, max_abs = 0.0;
  };

  bool reference_, passivity_;
  int ct_, ctheta_, cf_, ctau_, ceffort_f_, ceffort_tau_, csupply_, cstorage_;
  double t_still_ = 0.0;
  std::array<Error, 4> errors_{};  // position x, velocity x, position y, velocity y
  long rows_ = 0;
  double t_first_ = 0.0, t_last_ = 0.0;
  double max_abs_theta_ = 0.0, residual_ = std::numeric_limits<double>::quiet_NaN();
  double peak_f_ = 0.0, peak_tau_ = 0.0, effort_f_ = 0.0, effort_tau_ = 0.0, supply_ = 0.0;
  double storage_first_ = 0.0, storage_last_ = 0.0;
};

std::vector<std::pair<std::string, double>> compute_metrics(const TimeSeries& ts,
                                                            const Controller& controller,
                                                            const ClosedLoopOptions& loop) {
  MetricsAccumulator metrics(ts, controller, loop);
  for (int r = 0; r < ts.rows(); ++r)
    metrics.add(ts.data.data() + static_cast<std::size_t>(r) * ts.columns());
  return metrics.result();
}

}  // namespace

std::optional<SimulationStatus> status_from_string(std::string_view name) {
  for (SimulationStatus s : {SimulationStatus::kFinished, SimulationStatus::kCableSlack,
                             SimulationStatus::kHoistLengthOutOfRange, SimulationStatus::kSwayOutOfRange,
                             SimulationStatus::kNonFiniteState, SimulationStatus::kStepSizeCollapse,
                             SimulationStatus::kTooManySteps})
    if (to_string(s) == name) return s;
  return std::nullopt;
}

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

Simulator::Simulator(const CraneModel& model, const Controller& controller, ClosedLoopOptions loop,
                     SimulationOptions options)
    : model_(model), controller_(&controller), loop_(std::move(loop)), options_(std::move(options)) {
  controller.check_plant(model.dof());
  if (loop_.mode == ControlMode::kSampled && !(loop_.sample_period > 0.0))
    throw std::invalid_argument(fmt::format(
        "sample_period = {} s: the sampled controller needs a period > 0", loop_.sample_period));
  if (loop_.mode == ControlMode::kContinuous && loop_.sensing.kind == SensingOptions::Kind::kRig)
    throw std::invalid_argument(
        "rig-like sensing is sampled by nature: use the sampled controller mode with it");
  if (controller.state_size() > kMaxControllerStates)
    throw std::invalid_argument("controller has more states than kMaxControllerStates");
}

std::vector<std::string> Simulator::metric_names() const {
  if (controller_ == nullptr) return {};
  // The metrics of a one-row series: their names do not depend on the values.
  TimeSeries ts = make_series_header(model_, controller_, &loop_);
  ts.data.assign(static_cast<size_t>(ts.columns()), 0.0);
  std::vector<std::string> names;
  for (const auto& [name, value] : compute_metrics(ts, *controller_, loop_)) names.push_back(name);
  return names;
}

SimulationResult Simulator::run(const VectorXd& q0, const VectorXd& qdot0,
                                Recording recording) const {
  const auto wall_start = std::chrono::steady_clock::now();
  const int d = model_.dof();
  const double t_end = options_.duration;
  const bool closed = controller_ != nullptr;
  const bool sampled = closed && loop_.mode == ControlMode::kSampled;
  const int nz = closed ? controller_->state_size() : 0;
  const int n_diag = closed ? static_cast<int>(controller_->diagnostic_names().size()) : 0;

  OpenLoopInput input = input_;
  const double holding = model_.hanging_equilibrium(q0(coord::kPhi)).holding_torque;
  for (Signal* s : {&input.f, &input.tau})
    for (SignalTerm& term : s->terms)
      if (term.kind == SignalTerm::Kind::kHolding) term.value = term.scale * holding;

  SegmentClock clock;
  InputSource source(&input, controller_, loop_.mode, loop_.limits, d);
  CraneOde ode(model_, source, clock);
  SampledTally tally;
  Probe probe(model_, source, options_, clock, closed ? &loop_ : nullptr, &tally, n_diag);
  Sensor sensor(loop_.sensing, loop_.sample_period, d);
  SimulationResult result;
  result.series = make_series_header(model_, controller_, closed ? &loop_ : nullptr);
  const bool keep_rows = recording == Recording::kSeries;
  if (keep_rows) {
    const size_t expected_rows = static_cast<size_t>(t_end / options_.output_interval) + 2;
    result.series.data.reserve(expected_rows * result.series.columns());
  }
  // Metrics-only (Recording::kMetricsOnly): each row is written here and folded into the metrics.
  std::optional<MetricsAccumulator> online;
  std::vector<double> row;
  if (!keep_rows && closed) {
    online.emplace(result.series, *controller_, loop_);
    row.resize(static_cast<size_t>(result.series.columns()));
  }
  // Metrics-only in continuous mode, the rows after the first are taken with the law's rates only
  // (no metric reads its diagnostics, or its storage but at the first and last rows). The last
  // row's time and, where the law has a storage, its input time and state: that row's storage is
  // evaluated again at the end.
  const bool lean_rows = online && !sampled;
  const bool storage_again = lean_rows && controller_->has_passivity_theorem();
  double t_recorded = -std::numeric_limits<double>::infinity(), ti_recorded = 0.0;
  VectorXd x_recorded;
  auto record = [&](double t, const VectorXd& xs, const Validity& v) {
    t_recorded = t;
    if (keep_rows) {
      probe.record(t, xs, v, result.series);
      return;
    }
    if (!online) return;
    [[maybe_unused]] const double* end = probe.write_row(t, xs, v, row.data());
    assert(end == row.data() + row.size());
    online->add(row.data());
    if (storage_again) {
      ti_recorded = clock.input_time(t);
      x_recorded = xs;
    }
  };

  VectorXd x0 = VectorXd::Zero(ode.dimension());
  x0.head(2 * d) << q0, qdot0;
  VectorXd zdot = VectorXd::Zero(nz);
  // The law's first sample: in sampled mode it is taken now, before the first row.
  auto control_sample = [&](double t, const VectorXd& x) {
    sensor.measure(x.head(d), x.segment(d, d));
    controller_->evaluate(t, sensor.q(), sensor.qdot(), tally.z, zdot, tally.out);
    tally.u = source.limit(tally.out.u);
    tally.t_sample = t;
    source.hold(tally.u);
  };
  if (closed) {
    VectorXd z0 = VectorXd::Zero(nz);
    if (sampled) {
      sensor.measure(q0, qdot0);
      controller_->initialize(0.0, sensor.q(), sensor.qdot(), z0);
      tally.z = z0;
      control_sample(0.0, x0);
    } else {
      controller_->initialize(0.0, q0, qdot0, z0);
      x0.segment(source.z_offset(), nz) = z0;
    }
  }
  VectorXd x = x0;

  auto finish = [&](SimulationStatus status, std::string reason, double t, const VectorXd& xs) {
    result.status = status;
    result.reason = std::move(reason);
    result.final_time = t;
    result.final_state = xs.head(2 * d);
    result.wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
    if (storage_again && x_recorded.size() > 0)
      online->set_last_storage(probe.storage_at(ti_recorded, x_recorded));
    if (closed)
      result.metrics =
          keep_rows ? compute_metrics(result.series, *controller_, loop_) : online->result();
    return std::move(result);  // finish ends the run: no copy of the series
  };

  Validity v = probe.check(0.0, x0);
  if (!v.valid()) {
    auto [status, reason] = describe(v, 0.0, probe.min_length(), options_.slack_tension);
    return finish(status, "initial state invalid: " + reason, 0.0, x0);
  }
  record(0.0, x0, v);
  if (lean_rows) probe.set_rates_only(true);  // the first row was taken in full

  std::vector<double> breaks;
  if (!closed) {
    input.f.append_breakpoints(breaks);
    input.tau.append_breakpoints(breaks);
  } else if (!sampled) {
    controller_->append_breakpoints(breaks);
  } else {
    // Every sample instant; the input is constant in between.
    const double h = loop_.sample_period;
    for (long k = 1; static_cast<double>(k) * h < t_end; ++k) breaks.push_back(static_cast<double>(k) * h);
  }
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
    if (vg.valid() && good > t_recorded) record(good, xs, vg);
    return finish(status, reason, good, xs);
  };

  for (size_t segment = 0; segment < breaks.size(); ++segment) {
    const double t_break = breaks[segment];
    clock.set_end(t_break);
    if (segment > 0) {
      if (sampled) {
        // End of a sample period: advance the controller state and the tallies over it, then
        // take the next sample. The plant state at the sample instant is the integrator's.
        const double t_now = integrator->time();
        const double h = t_now - tally.t_sample;
        tally.supply += h * tally.out.passive_output.dot(tally.out.passive_input);
        tally.effort_f += h * tally.u(0) * tally.u(0);
        tally.effort_tau += h * tally.u(1) * tally.u(1);
        tally.z += h * zdot;
        control_sample(t_now, integrator->state());
      }
      // Restart after a breakpoint only now, so the derivative at the restart sees the new input.
      integrator->reinitialize(integrator->time(), integrator->state());
    }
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
        record(tsc, xs, vs);
        t_checked = tsc;
        ++next_sample;
      }
      const VectorXd* rates = integrator->derivative_at_end();
      const Validity ve = rates != nullptr ? probe.check_with_rates(integrator->state(), *rates)
                                           : probe.check(t, integrator->state());
      if (!ve.valid()) {
        result.stats = integrator->stats();
        return stop_invalid(t_checked, t);
      }
      t_checked = t;
    }
  }
  result.stats = integrator->stats();
  x = integrator->state();
  if (t_recorded < t_end * (1.0 - 1e-14)) {
    const Validity ve = probe.check(t_end, x);
    record(t_end, x, ve);
  }
  return finish(SimulationStatus::kFinished,
                fmt::format("reached the end time {:.9g} s", t_end), t_end, x);
}

}  // namespace cranelab

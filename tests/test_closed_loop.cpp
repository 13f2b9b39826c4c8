// Closed-loop wiring of the simulator (continuous and sampled modes, sensing, actuator limits,
// controller-state integration, passivity and effort quadratures, metrics), with a small test law
// whose every quantity is known in closed form. The thesis' laws are tested in tests/controllers/.
#include <cmath>
#include <numbers>
#include <vector>

#include <gtest/gtest.h>

#include "cranelab/crane_model.h"
#include "cranelab/simulator.h"
#include "cranelab/trajectory.h"

namespace cranelab {
namespace {

using Eigen::Vector2d;
using Eigen::VectorXd;

// Trolley: PD to x_ref with gains (kp, kd); winch: holding torque plus PD on phi about phi_ref.
// z = [int x_a dt, int theta dt]; diagnostics = the measured [x_a, phi, theta, xdot_a, phidot,
// thetadot]; passive pair y = [xdot_a, phidot], w = u, storage = 0 (so supply = input work).
class TestLaw final : public Controller {
 public:
  TestLaw(double x_ref, double phi_ref, double holding) : x_ref_(x_ref), phi_ref_(phi_ref), hold_(holding) {}
  std::string_view name() const override { return "test"; }
  std::string_view equation() const override { return "(test)"; }
  bool has_passivity_theorem() const override { return true; }
  int state_size() const override { return 2; }
  std::vector<ChannelName> state_names() const override {
    return {{"int_x_a", "m s"}, {"int_theta", "rad s"}};
  }
  std::vector<ChannelName> diagnostic_names() const override {
    return {{"m_x_a", "m"}, {"m_phi", "rad"}, {"m_theta", "rad"},
            {"m_xdot_a", "m/s"}, {"m_phidot", "rad/s"}, {"m_thetadot", "rad/s"}};
  }
  void check_plant(int) const override {}
  void initialize(double, const VectorRef&, const VectorRef&,
                  Eigen::Ref<VectorXd> z) const override {
    z.setZero();
  }
  void evaluate(double, const VectorRef& q, const VectorRef& qd, const VectorRef&,
                Eigen::Ref<VectorXd> zdot, ControlOutput& out) const override {
    out.u = Vector2d(-kp_ * (q(0) - x_ref_) - kd_ * qd(0),
                     hold_ - 500.0 * (q(1) - phi_ref_) - 200.0 * qd(1));
    zdot(0) = q(0);
    zdot(1) = q(2);
    out.passive_output = qd.head<2>();
    out.passive_input = out.u;
    out.storage = 0.0;
    out.diagnostics.resize(6);
    out.diagnostics << q.head<3>(), qd.head<3>();
  }
  void append_breakpoints(std::vector<double>&) const override {}

  double kp_ = 200.0, kd_ = 150.0;

 private:
  double x_ref_, phi_ref_, hold_;
};

struct Rig {
  CraneParams params;
  CraneModel model;
  VectorXd q0, qd0;
  double holding;
  explicit Rig(int modes = 0) : params(make(modes)), model(params) {
    const HangingEquilibrium eq = model.hanging_equilibrium(20.0);
    q0 = eq.q;
    q0(coord::kTheta) = 0.05;
    qd0 = VectorXd::Zero(model.dof());
    holding = eq.holding_torque;
  }
  static CraneParams make(int modes) {
    CraneParams p;
    p.modes = modes;
    if (modes > 0) p.cable_damping_ratio = 0.05;
    return p;
  }
};

SimulationOptions options(double duration) {
  SimulationOptions o;
  o.duration = duration;
  o.integrator = IntegratorKind::kDopri5;
  o.integrator_options.rtol = 1e-10;
  o.integrator_options.atol = 1e-12;
  o.output_interval = 0.01;
  return o;
}

// Trapezoid of one column against time.
double integrate(const TimeSeries& ts, const std::string& name) {
  const int c = ts.column(name), ct = ts.column("t");
  double acc = 0.0;
  for (int r = 1; r < ts.rows(); ++r)
    acc += 0.5 * (ts.at(r, ct) - ts.at(r - 1, ct)) * (ts.at(r, c) + ts.at(r - 1, c));
  return acc;
}

TEST(ClosedLoop, ContinuousModeIntegratesTheControllerState) {
  const Rig rig;
  const TestLaw law(1.0, 20.0, rig.holding);
  const Simulator sim(rig.model, law, ClosedLoopOptions{}, options(5.0));
  const SimulationResult r = sim.run(rig.q0, rig.qd0);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  const TimeSeries& ts = r.series;
  const int last = ts.rows() - 1;
  // z = int x_a dt: the integrated state against a trapezoid of the sampled x_a (error ~ dt^2
  // x_a'' T / 12 with dt = 0.01 s, |x_a''| < 5 m/s^2: below 2e-4 m s).
  EXPECT_NEAR(ts.at(last, ts.column("int_x_a")), integrate(ts, "x_a"), 2e-4);
  EXPECT_NEAR(ts.at(last, ts.column("int_theta")), integrate(ts, "theta"), 2e-4);
  // With storage 0 and y'w = f xdot_a + tau phidot, the supply is the input work W_in (two
  // quadratures of the same integrand inside one integration: equal to the tolerance).
  EXPECT_NEAR(ts.at(last, ts.column("supply")), ts.at(last, ts.column("work_in")),
              1e-8 * (1.0 + std::abs(ts.at(last, ts.column("work_in")))));
  EXPECT_NEAR(ts.at(last, ts.column("effort_f")), integrate(ts, "f") * 0.0 +
                  [&] {
                    TimeSeries sq = ts;
                    const int cf = sq.column("f");
                    for (int i = 0; i < sq.rows(); ++i) {
                      double& v = sq.data[static_cast<size_t>(i) * sq.columns() + cf];
                      v = v * v;
                    }
                    return integrate(sq, "f");
                  }(),
              1e-3 * ts.at(last, ts.column("effort_f")));
  // The applied input is the law's at the row's state (ideal sensing).
  for (int row : {0, 100, last}) {
    const double f = -law.kp_ * (ts.at(row, ts.column("x_a")) - 1.0) -
                     law.kd_ * ts.at(row, ts.column("xdot_a"));
    EXPECT_NEAR(ts.at(row, ts.column("f")), f, 1e-9 * (1.0 + std::abs(f)));
  }
}

// Zero-order hold at a high rate converges to the continuous loop, at first order in the period.
TEST(ClosedLoop, SampledApproachesContinuousAtFirstOrder) {
  const Rig rig;
  const TestLaw law(1.0, 20.0, rig.holding);
  const SimulationResult ref = Simulator(rig.model, law, ClosedLoopOptions{}, options(2.0))
                                   .run(rig.q0, rig.qd0);
  ASSERT_EQ(ref.status, SimulationStatus::kFinished);
  std::vector<double> errors;
  for (double h : {4e-3, 2e-3, 1e-3}) {
    ClosedLoopOptions loop;
    loop.mode = ControlMode::kSampled;
    loop.sample_period = h;
    const SimulationResult r = Simulator(rig.model, law, loop, options(2.0)).run(rig.q0, rig.qd0);
    ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    errors.push_back((r.final_state - ref.final_state).norm());
  }
  for (size_t i = 1; i < errors.size(); ++i) {
    const double order = std::log2(errors[i - 1] / errors[i]);
    EXPECT_NEAR(order, 1.0, 0.15) << "errors " << errors[i - 1] << " -> " << errors[i];
  }
}

TEST(ClosedLoop, SampledHoldsTheInputBetweenSamples) {
  const Rig rig;
  const TestLaw law(1.0, 20.0, rig.holding);
  ClosedLoopOptions loop;
  loop.mode = ControlMode::kSampled;
  loop.sample_period = 0.02;  // 2 output rows per sample; stable for the winch PD (kd h / J < 2)
  SimulationOptions o = options(1.0);
  const SimulationResult r = Simulator(rig.model, law, loop, o).run(rig.q0, rig.qd0);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  const TimeSeries& ts = r.series;
  const int ct = ts.column("t"), cf = ts.column("f");
  // Rows in (t_k, t_k+1] carry u_k, computed from the state measured at t_k; a row exactly at a
  // sample instant shows the left limit (the input held until then), as at every breakpoint.
  for (int row = 1; row < ts.rows(); ++row) {
    const double t = ts.at(row, ct);
    const long k = static_cast<long>(std::ceil(t / 0.02 - 1e-9)) - 1;
    const int sample_row = static_cast<int>(2 * k);      // t_k
    const int first = sample_row + 1;                     // first row after t_k
    EXPECT_DOUBLE_EQ(ts.at(row, cf), ts.at(first, cf)) << "t = " << t;
    EXPECT_DOUBLE_EQ(ts.at(first, ts.column("m_x_a")), ts.at(sample_row, ts.column("x_a")));
    const double f = -law.kp_ * (ts.at(first, ts.column("m_x_a")) - 1.0) -
                     law.kd_ * ts.at(first, ts.column("m_xdot_a"));
    EXPECT_NEAR(ts.at(first, cf), f, 1e-9 * (1 + std::abs(f)));
  }
}

TEST(ClosedLoop, RigSensingQuantisesAndFiltersDerivatives) {
  const Rig rig;
  const TestLaw law(1.0, 20.0, rig.holding);
  ClosedLoopOptions loop;
  loop.mode = ControlMode::kSampled;
  loop.sample_period = 1e-3;
  loop.sensing.kind = SensingOptions::Kind::kRig;
  loop.sensing.resolution = Eigen::Vector3d(1e-4, 2 * std::numbers::pi / 4096, 2 * std::numbers::pi / 4096);
  loop.sensing.rate_cutoff_hz = 20.0;
  const SimulationResult r = Simulator(rig.model, law, loop, options(3.0)).run(rig.q0, rig.qd0);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  const TimeSeries& ts = r.series;
  double worst_rate_error = 0.0;
  for (int row = 0; row < ts.rows(); row += 10) {
    for (int i = 0; i < 3; ++i) {
      const char* names[] = {"m_x_a", "m_phi", "m_theta"};
      const double m = ts.at(row, ts.column(names[i]));
      const double steps = m / loop.sensing.resolution(i);
      EXPECT_NEAR(steps, std::round(steps), 1e-6) << names[i] << " not on the encoder grid";
    }
    // The filtered rate follows the true one within the filter's lag (20 Hz: tau = 8 ms) and the
    // quantisation noise through the filter (~ resolution w).
    if (row > 200) worst_rate_error = std::max(
        worst_rate_error, std::abs(ts.at(row, ts.column("m_xdot_a")) - ts.at(row - 1, ts.column("xdot_a"))));
  }
  EXPECT_LT(worst_rate_error, 0.05);
}

TEST(ClosedLoop, ActuatorLimitsClampTheInput) {
  const Rig rig;
  TestLaw law(3.0, 20.0, rig.holding);
  ClosedLoopOptions loop;
  loop.limits.max_force = 100.0;
  const SimulationResult r = Simulator(rig.model, law, loop, options(1.0)).run(rig.q0, rig.qd0);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  double peak = 0.0;
  for (int row = 0; row < r.series.rows(); ++row)
    peak = std::max(peak, std::abs(r.series.at(row, r.series.column("f"))));
  EXPECT_DOUBLE_EQ(peak, 100.0);  // the unclamped law asks for 600 N at t = 0
}

TEST(ClosedLoop, RejectsRigSensingInContinuousMode) {
  const Rig rig;
  const TestLaw law(1.0, 20.0, rig.holding);
  ClosedLoopOptions loop;
  loop.sensing.kind = SensingOptions::Kind::kRig;
  EXPECT_THROW(Simulator(rig.model, law, loop, options(1.0)), std::invalid_argument);
}

TEST(ClosedLoop, MetricsFromTheReference) {
  const Rig rig;
  const TestLaw law(0.0, 20.0, rig.holding);
  ClosedLoopOptions loop;
  // A reference that stands still where the payload starts (x = 0, y = l): the errors are the
  // payload's own motion, computed here from the rows independently.
  const double l = rig.model.hoist_length(rig.q0);
  loop.reference.emplace(std::vector<TrajectorySegment>{{0.0, 2.0, {0.0, l}, {0.0, l}}});
  const SimulationResult r = Simulator(rig.model, law, loop, options(2.0)).run(rig.q0, rig.qd0);
  ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
  auto metric = [&](const std::string& k) {
    for (auto& [name, v] : r.metrics) if (name == k) return v;
    ADD_FAILURE() << "missing metric " << k;
    return 0.0;
  };
  const TimeSeries& ts = r.series;
  double peak = 0.0, peak_theta = 0.0;
  for (int row = 0; row < ts.rows(); ++row) {
    peak = std::max(peak, std::abs(ts.at(row, ts.column("payload_x"))));
    peak_theta = std::max(peak_theta, std::abs(ts.at(row, ts.column("theta"))));
  }
  EXPECT_DOUBLE_EQ(metric("max_position_error_x"), peak);
  EXPECT_DOUBLE_EQ(metric("max_abs_theta"), peak_theta);
  EXPECT_GT(metric("rms_position_error_x"), 0.0);
  EXPECT_LE(metric("rms_position_error_x"), peak);
  // Nothing moves in the table, so all of it counts as after the last move.
  EXPECT_DOUBLE_EQ(metric("residual_sway"), peak_theta);
  EXPECT_NEAR(metric("passivity_margin"), metric("supply"), 0.0);
}

}  // namespace
}  // namespace cranelab

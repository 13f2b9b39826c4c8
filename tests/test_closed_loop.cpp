// Closed-loop wiring of the simulator (continuous and sampled modes, sensing, actuator limits,
// controller-state integration, passivity and effort quadratures, metrics), with a small test law
// whose every quantity is known in closed form. The thesis' laws are tested in tests/controllers/.
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "closed_loop_system.h"
#include "cranelab/controllers/sliding_mode.h"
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


// Another law's behaviour without its input_state_slope: an integrator then differences every
// Jacobian column.
class WithoutSlope final : public Controller {
 public:
  explicit WithoutSlope(const Controller& law) : law_(law) {}
  std::string_view name() const override { return law_.name(); }
  std::string_view equation() const override { return law_.equation(); }
  bool has_passivity_theorem() const override { return law_.has_passivity_theorem(); }
  int state_size() const override { return law_.state_size(); }
  std::vector<ChannelName> state_names() const override { return law_.state_names(); }
  std::vector<ChannelName> diagnostic_names() const override { return law_.diagnostic_names(); }
  void check_plant(int dof) const override { law_.check_plant(dof); }
  void initialize(double t0, const VectorRef& q, const VectorRef& qd,
                  Eigen::Ref<VectorXd> z) const override {
    law_.initialize(t0, q, qd, z);
  }
  void evaluate(double t, const VectorRef& q, const VectorRef& qd, const VectorRef& z,
                Eigen::Ref<VectorXd> zdot, ControlOutput& out) const override {
    law_.evaluate(t, q, qd, z, zdot, out);
  }
  void append_breakpoints(std::vector<double>& out) const override {
    law_.append_breakpoints(out);
  }

 private:
  const Controller& law_;
};

// The closed-loop system's exact Jacobian columns (OdeSystem::jacobian_columns: the law's du/dz,
// the plant's M^-1 B, the rows of the integrals W_in, f^2 and tau^2) against central differences
// of its right-hand side, which are exact for f affine or quadratic in z up to round-off; on the
// rigid and the N = 2 crane, with the force limit clamping f or not, for the q_a law and (5.2).
// And its declared kinematic rows (OdeSystem::second_order_count).
TEST(ClosedLoop, ExactJacobianColumnsAreTheRightHandSidesSlopeInTheLawsState) {
  std::mt19937 rng(20261222);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (const int modes : {0, 2}) {
    const Rig rig(modes);
    CraneParams design = rig.params;
    design.modes = 0;
    const QuinticTrajectory path({{0.0, 3.0, Vector2d(0.0, 3.0), Vector2d(0.5, 2.5)}});
    SlidingModeConfig qa;  // Section 4.5
    qa.delta_theta = 550.0;
    qa.delta_phi = 1.5e-4;
    SlidingModeConfig gravity = qa;
    gravity.feedforward = SlidingFeedforward::kGravity;
    gravity.gamma.setZero();
    gravity.gamma(10, 10) = gravity.gamma(11, 11) = 10.0;
    for (const SlidingModeConfig* c : {&qa, &gravity}) {
      const auto law = make_sliding_mode_controller(*c, design, path, StretchModel::kNone);
      for (const double max_force : {std::numeric_limits<double>::infinity(), 100.0}) {
        SCOPED_TRACE("modes " + std::to_string(modes) + ", " + std::string(law->equation()) +
                     ", max_force " + std::to_string(max_force));
        ActuatorLimits limits;
        limits.max_force = max_force;
        const int d = rig.model.dof();
        const detail::InputSource source(nullptr, law.get(), ControlMode::kContinuous, limits, d);
        const detail::SegmentClock clock;
        detail::CraneOde ode(rig.model, source, clock);
        const int n = ode.dimension(), nz = law->state_size();
        const OdeSystem::ColumnRange range = ode.exact_jacobian_columns();
        ASSERT_EQ(range.first, 2 * d + 2);
        ASSERT_EQ(range.count, nz);
        for (int trial = 0; trial < 5; ++trial) {
          VectorXd x = VectorXd::Zero(n);
          x.head(d) = rig.q0;
          for (int i = 0; i < 3; ++i) x(d + i) = 0.3 * uniform(rng);
          for (int k = 0; k < nz; ++k) x(range.first + k) = 50.0 * uniform(rng);
          const double t = 1.5 + uniform(rng);
          VectorXd f(n), fp(n), fm(n);
          ode.derivatives(t, x, f);
          // The kinematic rows the system declares (radau5 eliminates them): qdot = v, exactly.
          ASSERT_EQ(ode.second_order_count(), d);
          EXPECT_TRUE((f.head(d).array() == x.segment(d, d).array()).all());
          Eigen::MatrixXd exact(n, nz);
          AllocationCount count;
          ASSERT_TRUE(ode.jacobian_columns(t, x, f, exact));
          EXPECT_EQ(count.stop(), 0);
          double worst = 0.0;
          for (int k = 0; k < nz; ++k) {
            const int j = range.first + k;
            const double delta = 1e-2 * (1.0 + std::abs(x(j)));
            VectorXd xp = x, xm = x;
            xp(j) += delta;
            xm(j) -= delta;
            ode.derivatives(t, xp, fp);
            ode.derivatives(t, xm, fm);
            const VectorXd central = (fp - fm) / (2.0 * delta);
            for (int i = 0; i < n; ++i) {
              // Round-off of f's entries, divided by the step.
              const double scale =
                  1e-12 * (1.0 + std::abs(f(i))) / delta + 1e-10 * std::abs(central(i));
              worst = std::max(worst, std::abs(exact(i, k) - central(i)) / scale);
              EXPECT_NEAR(exact(i, k), central(i), scale) << "row " << i << ", column z_" << k;
            }
          }
          // Clamped, f does not move with z: its row of d(qddot)/dz vanishes through du/dz.
          if (std::isfinite(max_force)) EXPECT_EQ(exact.row(2 * d + 2 + nz + 1).norm(), 0.0);
        }
      }
    }
  }
}

// rodas4 uses those columns: at fixed steps the run agrees with one that differences every
// column (a wrapper hides the law's slope), each Jacobian costing nz = 12 evaluations fewer. (How
// far the two may differ depends only weakly on J here; the columns' values are checked above.)
TEST(ClosedLoop, Rodas4TakesTheAdaptiveStatesColumnsFromTheLaw) {
  for (const int modes : {0, 2}) {
    SCOPED_TRACE("modes = " + std::to_string(modes));
    const Rig rig(modes);
    CraneParams design = rig.params;
    design.modes = 0;
    // From rest at the rig's payload (l = 3 m) 0.5 m out and up within 3 s.
    const QuinticTrajectory path({{0.0, 3.0, Vector2d(0.0, 3.0), Vector2d(0.5, 2.5)},
                                  {3.0, 4.0, Vector2d(0.5, 2.5), Vector2d(0.5, 2.5)}});
    SlidingModeConfig c;  // Section 4.5: lambda = diag(16, 4), alpha = 4, K_d = 1e5 I, Gamma = I
    c.delta_theta = 550.0;
    c.delta_phi = 1.5e-4;
    const auto law = make_sliding_mode_controller(c, design, path, StretchModel::kNone);
    const WithoutSlope hidden(*law);
    ClosedLoopOptions loop;
    loop.limits.max_force = 2000.0;  // the initial sway puts K_d alpha theta = 2e4 N into s
    SimulationOptions o = options(4.0);
    o.integrator = IntegratorKind::kRodas4;
    o.integrator_options.initial_step = o.integrator_options.max_step = 2e-3;
    o.integrator_options.rtol = 0.5;  // every step accepted: the steps are the same
    o.integrator_options.atol = 1e3;
    const SimulationResult exact = Simulator(rig.model, *law, loop, o).run(rig.q0, rig.qd0);
    const SimulationResult differenced = Simulator(rig.model, hidden, loop, o).run(rig.q0, rig.qd0);
    ASSERT_EQ(exact.status, SimulationStatus::kFinished) << exact.reason;
    ASSERT_EQ(differenced.status, SimulationStatus::kFinished) << differenced.reason;
    EXPECT_EQ(exact.stats.rejected_steps, 0);
    EXPECT_EQ(exact.stats.steps, differenced.stats.steps);
    EXPECT_EQ(exact.stats.jacobian_evaluations, differenced.stats.jacobian_evaluations);
    EXPECT_EQ(differenced.stats.rhs_evaluations - exact.stats.rhs_evaluations,
              12 * exact.stats.jacobian_evaluations);
    const TimeSeries &a = exact.series, &b = differenced.series;
    ASSERT_EQ(a.rows(), b.rows());
    const int last = a.rows() - 1;
    int clamped = 0;
    for (int row = 0; row <= last; ++row) clamped += std::abs(a.at(row, a.column("f"))) >= 2000.0;
    EXPECT_GT(clamped, 0);
    EXPECT_LT(clamped, last / 2);
    double worst = 0.0;
    std::string which;
    for (int col = 1; col < a.columns(); ++col) {
      double span = 0.0, diff = 0.0;
      for (int row = 0; row <= last; ++row) {
        span = std::max(span, std::abs(b.at(row, col)));
        diff = std::max(diff, std::abs(a.at(row, col) - b.at(row, col)));
      }
      if (span > 0.0 && diff / span > worst) {
        worst = diff / span;
        which = a.names[static_cast<size_t>(col)];
      }
    }
    std::printf("[ exact J  ] modes %d: %ld steps, %ld / %ld evaluations; largest difference %.2e "
                "of its column's size (%s); f clamped in %d of %d rows\n",
                modes, exact.stats.steps, exact.stats.rhs_evaluations,
                differenced.stats.rhs_evaluations, worst, which.c_str(), clamped, last + 1);
    EXPECT_LT(worst, 1e-6) << which;
  }
}

}  // namespace
}  // namespace cranelab

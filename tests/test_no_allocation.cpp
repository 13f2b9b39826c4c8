// The hot paths do not touch the heap (after Drake's simulator_limit_malloc_test): the model's
// evaluations for N = 0, 2 (fixed-size kernels) and N = 8 (the N >= 5 kernel with bounded stack
// storage), and the DOPRI5 and RK4 step loop (step, dense output, restart at a breakpoint) on the
// crane's ODE with open-loop inputs.
//
// Not tested: Simulator::run as a whole allocates by design -- per run it creates the integrator
// and the workspaces, copies the input signals, builds the breakpoint list and formats the reason,
// and it stores every output row (the time series is reserved up front). Inside its loop what
// runs per step is the step loop tested here, plus per sample the validity probe (forward
// dynamics, tension) and the row's energies, whose model calls are covered by the first test.
//
// The allocation counter is tests/allocation_counter.h.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <new>
#include <ostream>
#include <string>
#include <tuple>

#include "cranelab/crane_model.h"
#include "cranelab/input_signal.h"
#include "cranelab/integrator.h"
#include "cranelab/ode_system.h"
#include "cranelab/simulator.h"  // OpenLoopInput

#include "allocation_counter.h"

namespace cranelab {

// Readable parameter names in test listings (found by argument-dependent lookup).
[[maybe_unused]] static void PrintTo(IntegratorKind kind, std::ostream* os) {
  *os << to_string(kind);
}

namespace {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::VectorXd;


// The counter itself works: a VectorXd of non-fixed size allocates.
TEST(NoAllocation, CounterSeesEigenAndNew) {
  AllocationCount count;
  VectorXd v(100);
  auto p = std::make_unique<int>(3);
  v.setZero();
  const long allocations = count.stop();
  EXPECT_GE(allocations, 2);
  EXPECT_EQ(v.sum() + *p, 3.0);
}

CraneParams params(int modes) {
  CraneParams p;  // Section 3.4
  p.modes = modes;
  p.nominal_length = 30.0;
  p.sway_damping = 10.0;
  if (modes > 0) p.cable_damping_ratio = 0.02;
  return p;
}

// A state away from every special value (theta != 0, moving winch, stretched cable).
void sample_state(const CraneModel& model, VectorXd& q, VectorXd& qd) {
  q = model.hanging_equilibrium(250.0).q;
  q(coord::kXa) = 0.3;
  q(coord::kTheta) = 0.2;
  for (int k = 0; k < model.modes(); ++k) q(coord::kQe + k) *= 1.05;
  qd = VectorXd::LinSpaced(model.dof(), 0.1, 0.5);
}

class ModelNoAllocation : public ::testing::TestWithParam<int> {};

TEST_P(ModelNoAllocation, EvaluationsDoNotAllocate) {
  const CraneModel model(params(GetParam()));
  const int d = model.dof();
  CraneModel::Workspace ws = model.make_workspace();
  VectorXd q, qd;
  sample_state(model, q, qd);
  VectorXd x(2 * d + 2);  // the integrated state's layout: segments bind to VectorRef in place
  x << q, qd, 0.0, 0.0;
  VectorXd qdd(d), f(d);
  MatrixXd m(d, d), md(d, d), k(d, d);
  const Vector2d u(100.0, 600.0);
  double sink = 0.0;  // keeps the calls observable
  ModelSnapshot snapshot{};

  // Each evaluation counted on its own, so a failure names the function.
  struct Call {
    const char* name;
    std::function<void()> run;
  };
  const Call calls[] = {
      {"forward_dynamics", [&] { model.forward_dynamics(q, qd, u, qdd, ws); }},
      {"forward_dynamics(segments)",
       [&] { model.forward_dynamics(x.head(d), x.segment(d, d), u, qdd, ws); }},
      {"mass_matrix", [&] { model.mass_matrix(q, m, ws); }},
      {"mass_matrix_rate", [&] { model.mass_matrix_rate(q, qd, md, ws); }},
      {"nonlinear_forces", [&] { model.nonlinear_forces(q, qd, f, ws); }},
      {"kinetic_energy", [&] { sink += model.kinetic_energy(q, qd, ws); }},
      {"kinetic_energy(segments)",
       [&] { sink += model.kinetic_energy(x.head(d), x.segment(d, d), ws); }},
      {"stiffness_matrix", [&] { model.stiffness_matrix(q, k); }},
      {"elastic_energy", [&] { sink += model.elastic_energy(q); }},
      {"gravity_energy", [&] { sink += model.gravity_energy(q); }},
      {"input_power", [&] { sink += model.input_power(qd, u); }},
      {"dissipation_power", [&] { sink += model.dissipation_power(qd); }},
      {"tension", [&] { sink += model.tension(q, qd, qdd).winch; }},
      {"payload_position/velocity",
       [&] { sink += model.payload_position(q)(0) + model.payload_velocity(q, qd)(1); }},
      {"observe", [&] { model.observe(q, qd, u, qdd, snapshot); }},
  };
  // Required: the four evaluations the dynamics are built from, and what the simulator's
  // right-hand side calls per evaluation (forward_dynamics, input_power, dissipation_power).
  // observe runs once per output sample (Probe in src/simulator.cpp) and is required too; the
  // rest are reported, not required.
  const std::string required[] = {
      "forward_dynamics", "forward_dynamics(segments)", "mass_matrix", "nonlinear_forces",
      "kinetic_energy",   "kinetic_energy(segments)",   "input_power", "dissipation_power",
      "observe"};
  for (const Call& call : calls) {
    AllocationCount count;
    for (int repeat = 0; repeat < 3; ++repeat) call.run();
    const long allocations = count.stop();
    const bool is_required =
        std::find(std::begin(required), std::end(required), call.name) != std::end(required);
    std::printf("[ alloc    ] N = %d %-28s %ld allocations in 3 calls%s\n", GetParam(), call.name,
                allocations, is_required ? "" : " (not required)");
    if (is_required) {
      EXPECT_EQ(allocations, 0) << "N = " << GetParam() << ": " << call.name;
    }
  }
  EXPECT_TRUE(std::isfinite(sink) && qdd.allFinite() && m.allFinite() && f.allFinite() &&
              md.allFinite() && k.allFinite());
}

INSTANTIATE_TEST_SUITE_P(Modes, ModelNoAllocation, ::testing::Values(0, 2, 8),
                         [](const auto& info) { return "N" + std::to_string(info.param); });

// The simulator's ODE (src/simulator.cpp, CraneOde, internal there), rebuilt from the public
// model and signals: [q, qdot, W_in, W_diss].
class CraneOde final : public OdeSystem {
 public:
  CraneOde(const CraneModel& model, const OpenLoopInput& input)
      : model_(model), input_(input), ws_(model.make_workspace()), qdd_(model.dof()) {}
  int dimension() const override { return model_.state_size() + 2; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    const int d = model_.dof();
    const auto q = x.head(d);
    const auto qd = x.segment(d, d);
    const Vector2d u(input_.f.evaluate(t), input_.tau.evaluate(t));
    model_.forward_dynamics(q, qd, u, qdd_, ws_);
    xdot.head(d) = qd;
    xdot.segment(d, d) = qdd_;
    xdot(2 * d) = model_.input_power(qd, u);
    xdot(2 * d + 1) = model_.dissipation_power(qd);
  }

 private:
  const CraneModel& model_;
  const OpenLoopInput& input_;
  CraneModel::Workspace ws_;
  VectorXd qdd_;
};

// Inputs of every kind the simulator evaluates inside the step loop.
OpenLoopInput inputs(double holding_torque) {
  OpenLoopInput in;
  SignalTerm sine;
  sine.kind = SignalTerm::Kind::kSine;
  sine.amplitude = 100.0;
  sine.frequency = 0.5;
  in.f.terms.push_back(sine);
  SignalTerm table;
  table.kind = SignalTerm::Kind::kTable;
  table.times = {0.0, 0.01, 0.02};
  table.values = {0.0, 50.0, -50.0};
  in.f.terms.push_back(table);
  SignalTerm hold;
  hold.kind = SignalTerm::Kind::kConstant;
  hold.value = holding_torque;
  in.tau.terms.push_back(hold);
  SignalTerm step;
  step.kind = SignalTerm::Kind::kStep;
  step.time = 0.015;
  step.after = 20.0;
  in.tau.terms.push_back(step);
  return in;
}

class StepLoopNoAllocation : public ::testing::TestWithParam<std::tuple<IntegratorKind, int>> {};

TEST_P(StepLoopNoAllocation, StepsDenseOutputAndRestartsDoNotAllocate) {
  const auto [kind, modes] = GetParam();
  const CraneModel model(params(modes));
  const int d = model.dof();
  VectorXd q, qd;
  sample_state(model, q, qd);
  const OpenLoopInput in = inputs(model.hanging_equilibrium(q(coord::kPhi)).holding_torque);
  CraneOde ode(model, in);
  IntegratorOptions options;
  options.rtol = 1e-8;
  options.atol = 1e-10;
  options.fixed_step = 1e-5;  // RK4 on the 2812 rad/s axial mode of Section 3.4
  const std::unique_ptr<Integrator> integrator = make_integrator(kind, options);
  VectorXd x0(ode.dimension());
  x0 << q, qd, 0.0, 0.0;
  integrator->initialize(ode, 0.0, x0);
  VectorXd dense(ode.dimension());
  // Two segments as the simulator runs them: up to the step input's time, a restart there, on to
  // the end. Each segment is capped at kMaxSteps, as the N = 8 crane needs steps of ~1e-8 s from
  // this state (see the report: M's near-null direction makes it stiff); a capped segment is
  // restarted where it stopped, which exercises the same code.
  constexpr double kBreak = 0.015, kEnd = 0.03;
  constexpr long kMaxSteps = 500;
  long steps = 0;
  bool ok = true;

  AllocationCount count;
  for (double t_stop : {kBreak, kEnd}) {
    for (long n = 0; n < kMaxSteps && integrator->time() < t_stop; ++n) {
      ok = ok && integrator->step(t_stop) == StepStatus::kOk;
      if (!ok) break;
      integrator->interpolate(0.5 * (integrator->previous_time() + integrator->time()), dense);
      ++steps;
    }
    if (t_stop < kEnd) integrator->reinitialize(integrator->time(), integrator->state());
  }
  const long allocations = count.stop();
  std::printf("[ alloc    ] %s, N = %d: %ld steps, %ld allocations\n",
              std::string(to_string(kind)).c_str(), modes, steps, allocations);
  ASSERT_TRUE(ok);
  EXPECT_GT(steps, 10);
  EXPECT_LE(integrator->time(), kEnd);
  EXPECT_EQ(allocations, 0) << to_string(kind) << ", N = " << modes;
  EXPECT_TRUE(dense.allFinite());
  EXPECT_EQ(dense.size(), 2 * d + 2);
}

INSTANTIATE_TEST_SUITE_P(IntegratorsAndModes, StepLoopNoAllocation,
                         ::testing::Combine(::testing::Values(IntegratorKind::kDopri5,
                                                              IntegratorKind::kRk4,
                                                              IntegratorKind::kRodas4,
                                                              IntegratorKind::kDop853,
                                                              IntegratorKind::kRadau5),
                                            ::testing::Values(0, 2, 8)),
                         [](const auto& info) {
                           return std::string(to_string(std::get<0>(info.param))) + "_N" +
                                  std::to_string(std::get<1>(info.param));
                         });

}  // namespace
}  // namespace cranelab

// Every law on every plant it supports (after Crocoddyl's factory-driven action tests): built from a
// scenario as the CLI builds it, it runs a manoeuvre in continuous and in sampled mode, stays finite,
// tracks the trajectory to within a loose bound, and its evaluation does not touch the heap.
#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "cranelab/controller.h"
#include "cranelab/scenario.h"
#include "cranelab/simulator.h"

namespace cranelab {
namespace {

using Eigen::VectorXd;

struct LawCase {
  std::string law;
  std::string keys;          // law-specific keys of [controller], continuous mode
  int modes;                 // plant
  std::string sampled_keys;  // the same for sampled mode (empty: as continuous)
};

// Section 3.4 crane; gains as in the thesis (PD: gentle gains, they only need to run here).
std::vector<LawCase> cases() {
  std::vector<LawCase> c;
  const std::string asmc = "lambda = [16, 4]\nalpha = 4\nkd = [1e5, 1e5]\n";
  for (int modes : {0, 2}) {
    c.push_back({"mu_tip", "mu = 0.95\nlambda = [1, 1]\nkd = [1e4, 1e4]\n", modes});
    for (const char* pd : {"pd1", "pd2", "pd3"}) c.push_back({pd, "lambda = [1, 1]\nkd = [200, 200]\n", modes});
    // Sampled, the thesis' K_d = 1e5 on the winch is a pole at K_d / J: J ~ 5 kg m^2 on the rigid
    // cable (2e4 1/s), but on the elastic cable the drum alone (mw r^2 / 2 = 0.1 kg m^2) sees it at
    // high frequency, 1e6 1/s, beyond any hold period. Sampled, these laws run with K_d,2 = 1e3.
    const std::string asmc_sampled = "lambda = [16, 4]\nalpha = 4\nkd = [1e5, 1e3]\n";
    c.push_back({"asmc_qa", asmc, modes, asmc_sampled});
    c.push_back({"asmc_rho_a", "lambda = [16, 4]\nalpha = 4\nkd = [1e5, 1e7]\n", modes,
                 "lambda = [16, 4]\nalpha = 4\nkd = [1e5, 1e5]\n"});
    // In the boundary layer the gain is K_d / epsilon (1e7 with the thesis' numbers): sampled, it
    // runs with K_d = 1e3 I (K_d / (epsilon M_bar_11) = 4e3 1/s at 50 kHz).
    c.push_back({"asmc_boundary", asmc + "epsilon = 0.01\n", modes,
                 "lambda = [16, 4]\nalpha = 4\nkd = [1e3, 1e3]\nepsilon = 0.01\n"});
    c.push_back({"asmc_5_1", "lambda = [7, 8]\nalpha = 3\nkd = [3000, 2000]\n", modes});
    c.push_back({"asmc_5_2", "lambda = [7, 8]\nalpha = 3\nkd = [3000, 2000]\n", modes});
  }
  return c;
}

std::string scenario_text(const LawCase& c, const std::string& mode_keys) {
  const std::string& keys = mode_keys.empty() || c.sampled_keys.empty() ? c.keys : c.sampled_keys;
  const std::string damping = c.modes > 0 ? "cable_damping_ratio = 0.02\n" : "";
  return fmt::format(
      // L = 6 m: the payload starts 5 m down with cable left on the drum (docs/controllers.md).
      "[plant]\nmodes = {}\nnominal_length = 6.0\n{}[initial]\ntype = \"trajectory_start\"\n"
      "[trajectory]\ntable = [[0, 0.5, 0, 5, 0, 5], [0.5, 3.5, 0, 5, 1.5, 3.5], [3.5, 5, 1.5, 3.5, 1.5, 3.5]]\n"
      "[controller]\nlaw = \"{}\"\n{}{}[simulation]\nduration = 5\nintegrator = \"{}\"\n"
      "rtol = 1e-7\natol = 1e-9\nmax_steps = 2000000\n[output]\ninterval = 0.02\n",
      c.modes, damping, c.law, keys, mode_keys,
      // The stiff continuous loops need BDF; sampled, the hold period bounds the step anyway.
      mode_keys.empty() ? "cvode" : "dopri5");
}

std::string label(const LawCase& c) { return fmt::format("{} on N = {}", c.law, c.modes); }

class Battery : public ::testing::TestWithParam<LawCase> {};

TEST_P(Battery, RunsStaysFiniteAndTracks) {
  const LawCase& c = GetParam();
  // 50 kHz: K_d = 1e5 on the winch (J ~ 5 kg m^2) is a 2e4 1/s pole; the hold needs h K / J < 2,
  // and well below it not to ring the cable slack.
  for (const std::string mode : {std::string(""), std::string("mode = \"sampled\"\nsample_rate = 50000\n")}) {
    SCOPED_TRACE(label(c) + (mode.empty() ? ", continuous" : ", sampled at 50 kHz"));
    const Scenario s = parse_scenario(scenario_text(c, mode), "battery.toml");
    const SimulationResult r = simulate_scenario(s);
    ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    for (double v : r.series.data) ASSERT_TRUE(std::isfinite(v));
    // Every column of the time series has its own name (states, diagnostics and plant columns).
    std::vector<std::string> names = r.series.names;
    std::sort(names.begin(), names.end());
    EXPECT_EQ(std::adjacent_find(names.begin(), names.end()), names.end())
        << "duplicate column " << *std::adjacent_find(names.begin(), names.end());
    // Loose: every law keeps the payload within 1 m of a 2.1 m move (tighter, law by law, in the
    // laws' own tests and the thesis scenarios' checks).
    // The PD baselines have no stability to speak of (docs/controllers/mu_tip.md): finite only.
    if (!c.law.starts_with("pd"))
      for (const auto& [k, v] : r.metrics)
        if (k.starts_with("max_position_error")) EXPECT_LT(v, 1.0) << k;
  }
}

// A law built from its continuous-mode scenario, with the plant's initial state.
struct LawAtStart {
  explicit LawAtStart(const LawCase& c)
      : scenario(parse_scenario(scenario_text(c, ""), "battery.toml")),
        model(scenario.plant),
        law(make_controller(scenario)) {
    initial_state(scenario, model, q, qd);
  }
  Scenario scenario;
  CraneModel model;
  std::unique_ptr<Controller> law;
  VectorXd q, qd;
};

TEST_P(Battery, EvaluationDoesNotAllocate) {
  const LawCase& c = GetParam();
  LawAtStart start(c);
  const auto& law = start.law;
  VectorXd& q = start.q;
  VectorXd& qd = start.qd;
  q(coord::kTheta) = 0.1;
  qd(coord::kXa) = 0.3;
  qd(coord::kPhi) = -1.0;
  VectorXd z(law->state_size()), zdot(law->state_size());
  law->initialize(0.0, q, qd, z);
  ControlOutput out;
  law->evaluate(2.0, q, qd, z, zdot, out);  // warm: first call may size nothing, but be fair
  AllocationCount count;
  for (int i = 0; i < 10; ++i) law->evaluate(2.0 + 0.1 * i, q, qd, z, zdot, out);
  EXPECT_EQ(count.stop(), 0) << label(c);
  EXPECT_TRUE(out.u.allFinite());
  EXPECT_EQ(out.diagnostics.size(), static_cast<Eigen::Index>(law->diagnostic_names().size()));
  EXPECT_EQ(static_cast<int>(law->state_names().size()), law->state_size());
  EXPECT_EQ(law->name(), c.law);  // the scenario key that builds it
}

// An integrator's right-hand side asks for the rates only (ControlOutput::rates_only): the law
// may skip its storage and diagnostics but must give the same input, controller rates and passive
// pair, to the bit.
TEST_P(Battery, RatesOnlyGivesTheSameRates) {
  const LawCase& c = GetParam();
  LawAtStart start(c);
  const auto& law = start.law;
  VectorXd& q = start.q;
  VectorXd& qd = start.qd;
  VectorXd z(law->state_size()), zdot_full(law->state_size()), zdot_rates(law->state_size());
  law->initialize(0.0, q, qd, z);
  for (int trial = 0; trial < 5; ++trial) {
    q(coord::kTheta) = 0.05 * (trial - 2);
    qd(coord::kXa) = 0.1 * trial;
    qd(coord::kPhi) = -0.4 * trial;
    z *= 1.0 + 0.1 * trial;
    ControlOutput full, rates;
    rates.rates_only = true;
    const double t = 0.7 * trial;
    law->evaluate(t, q, qd, z, zdot_full, full);
    law->evaluate(t, q, qd, z, zdot_rates, rates);
    EXPECT_TRUE((rates.u.array() == full.u.array()).all()) << label(c);
    EXPECT_TRUE((zdot_rates.array() == zdot_full.array()).all()) << label(c);
    EXPECT_TRUE((rates.passive_input.array() == full.passive_input.array()).all()) << label(c);
    EXPECT_TRUE((rates.passive_output.array() == full.passive_output.array()).all()) << label(c);
    EXPECT_EQ(full.diagnostics.size(), static_cast<Eigen::Index>(law->diagnostic_names().size()));
  }
}

INSTANTIATE_TEST_SUITE_P(AllLaws, Battery, ::testing::ValuesIn(cases()),
                         [](const ::testing::TestParamInfo<LawCase>& info) {
                           return fmt::format("{}_N{}", info.param.law, info.param.modes);
                         });

}  // namespace
}  // namespace cranelab

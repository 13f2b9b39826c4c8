// Sweeps: the design (Latin hypercube strata, grid), pairing and the nominal design, every run
// recorded, thread-count independence, resuming, the summary statistics against direct
// computations, and errors that name the key.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include <unistd.h>

#include <gtest/gtest.h>
#include <fmt/format.h>

#include "cranelab/sweep.h"

namespace cranelab {
namespace {

namespace fs = std::filesystem;

const fs::path kThesis = fs::path(CRANELAB_SOURCE_DIR) / "scenarios" / "thesis";

// A short rigid sliding-mode manoeuvre: 2 s, loose tolerance, so a run takes ~1 ms.
std::string small_sweep(int samples, std::string_view extra = "") {
  return fmt::format(R"(base = "asmc_qa_4_5.toml"
metrics = ["rms_position_error_x", "max_abs_theta", "peak_abs_f"]
[set.trajectory]
table = [[0, 2, 0, 5, 1, 4.5]]
[set.simulation]
duration = 2.0
rtol = 1e-5
atol = 1e-7
[set.output]
interval = 0.05
[set.initial]
q_offset = [0.0, 0.0, 0.0]
[design]
kind = "lhs"
samples = {}
seed = 7
[[factor]]
key = "plant.payload_mass"
range = [300.0, 700.0]
[[factor]]
name = "sway0"
key = "initial.q_offset[2]"
range = [-0.01, 0.01]
[[controller]]
name = "qa"
law = "asmc_qa"
[[controller]]
name = "rho_a"
law = "asmc_rho_a"
{}
)", samples, extra);
}

SweepPlan plan_of(const std::string& text) { return parse_sweep(text, "test_sweep.toml", kThesis); }

// A grid design over the given [[factor]] tables, on a 1 s run of the Section 4.5 scenario.
std::string grid_sweep(std::string_view factors) {
  return fmt::format("base = \"asmc_qa_4_5.toml\"\n[set.simulation]\nduration = 1.0\n[design]\nkind = \"grid\"\n{}",
                     factors);
}

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

fs::path fresh_dir(std::string_view name) {
  const fs::path d = fs::temp_directory_path() / fmt::format("cranelab_sweep_{}_{}", name, ::getpid());
  fs::remove_all(d);
  return d;
}

TEST(SweepDesign, LatinHypercubePutsOneSampleInEveryStratumOfEveryFactor) {
  const SweepPlan plan = plan_of(small_sweep(50));
  ASSERT_EQ(plan.samples, 50);
  ASSERT_EQ(plan.factors.size(), 2u);
  for (std::size_t j = 0; j < 2; ++j) {
    const double lo = plan.factors[j].low, hi = plan.factors[j].high;
    std::set<int> strata;
    for (const auto& row : plan.values) {
      const double u = (row[j] - lo) / (hi - lo);
      ASSERT_GE(u, 0.0);
      ASSERT_LT(u, 1.0);
      strata.insert(static_cast<int>(std::floor(u * 50)));
    }
    EXPECT_EQ(strata.size(), 50u) << "factor " << j;
  }
  // The two factors are permuted independently: not the same stratum order.
  int same = 0;
  for (const auto& row : plan.values)
    same += static_cast<int>(std::floor((row[0] - 300.0) / 400.0 * 50)) ==
            static_cast<int>(std::floor((row[1] + 0.01) / 0.02 * 50));
  EXPECT_LT(same, 10);
}

TEST(SweepDesign, SeedChangesTheSampleAndTheSameSeedRepeatsIt) {
  const SweepPlan a = plan_of(small_sweep(20)), b = plan_of(small_sweep(20));
  EXPECT_EQ(a.values, b.values);
  EXPECT_EQ(a.fingerprint, b.fingerprint);
  std::string other = small_sweep(20);
  other.replace(other.find("seed = 7"), 8, "seed = 8");
  const SweepPlan c = plan_of(other);
  EXPECT_NE(a.values, c.values);
  EXPECT_NE(a.fingerprint, c.fingerprint);
}

TEST(SweepDesign, GridIsTheFullFactorialWithEndpoints) {
  const SweepPlan plan = plan_of(grid_sweep(R"([[factor]]
key = "plant.payload_mass"
range = [300.0, 700.0]
grid_levels = 3
[[factor]]
key = "controller.alpha"
levels = [2.0, 4.0]
)"));
  ASSERT_EQ(plan.samples, 6);
  std::set<std::pair<double, double>> points;
  for (const auto& row : plan.values) points.insert({row[0], row[1]});
  EXPECT_EQ(points, (std::set<std::pair<double, double>>{{300, 2}, {300, 4}, {500, 2}, {500, 4}, {700, 2}, {700, 4}}));
}

TEST(SweepPlan, ControllersArePairedOnTheSameCraneAndDesignedOnTheNominalOne) {
  const SweepPlan plan = plan_of(small_sweep(4));
  ASSERT_EQ(plan.controllers.size(), 2u);
  for (int sample = 0; sample < 4; ++sample) {
    const Scenario qa = sweep_scenario(plan, 2 * sample), rho = sweep_scenario(plan, 2 * sample + 1);
    EXPECT_EQ(qa.controller.law, "asmc_qa");
    EXPECT_EQ(rho.controller.law, "asmc_rho_a");
    EXPECT_EQ(qa.plant.payload_mass, plan.values[static_cast<std::size_t>(sample)][0]);
    EXPECT_EQ(rho.plant.payload_mass, qa.plant.payload_mass);
    EXPECT_EQ(rho.initial.q, qa.initial.q);
    EXPECT_EQ(qa.initial.q(2), plan.values[static_cast<std::size_t>(sample)][1]);
    // The law's model stays the base crane's (m2 = 500 kg) whatever the sampled payload.
    EXPECT_EQ(qa.controller.design.payload_mass, 500.0);
    EXPECT_EQ(rho.controller.design.payload_mass, 500.0);
    EXPECT_TRUE(qa.controller.sliding.delta_theta.has_value());  // nominal deltas, computed once
  }
}

TEST(SweepPlan, AControllersSimulationKeysApplyToItsRunsOnly) {
  // The second law's runs at another tolerance and integrator; the first keeps the base's.
  const std::string text = small_sweep(3);
  const std::string marker = "law = \"asmc_rho_a\"\n";
  const std::string own = text.substr(0, text.find(marker) + marker.size()) +
                          "simulation = { rtol = 1e-7, integrator = \"radau5\", "
                          "radau5_patient_newton = true }\n" +
                          text.substr(text.find(marker) + marker.size());
  const SweepPlan plan = plan_of(own), same = plan_of(text);
  EXPECT_NE(plan.fingerprint, same.fingerprint);  // rows of one are not resumed by the other
  for (int sample = 0; sample < 3; ++sample) {
    const Scenario qa = sweep_scenario(plan, 2 * sample), rho = sweep_scenario(plan, 2 * sample + 1);
    const Scenario qa_base = sweep_scenario(same, 2 * sample), rho_base = sweep_scenario(same, 2 * sample + 1);
    EXPECT_EQ(qa.simulation.integrator, qa_base.simulation.integrator);
    EXPECT_EQ(qa.simulation.integrator_options.rtol, 1e-5);
    EXPECT_FALSE(qa.simulation.integrator_options.radau5_patient_newton);
    EXPECT_EQ(rho.simulation.integrator, IntegratorKind::kRadau5);
    EXPECT_EQ(rho.simulation.integrator_options.rtol, 1e-7);
    EXPECT_TRUE(rho.simulation.integrator_options.radau5_patient_newton);
    // Everything else of the run is the same: the crane, the law, and the base's other keys.
    EXPECT_EQ(rho.simulation.integrator_options.atol, rho_base.simulation.integrator_options.atol);
    EXPECT_EQ(rho.simulation.duration, rho_base.simulation.duration);
    EXPECT_EQ(rho.plant.payload_mass, rho_base.plant.payload_mass);
    EXPECT_EQ(rho.initial.q, rho_base.initial.q);
    EXPECT_EQ(rho.controller.law, "asmc_rho_a");
  }
  // And the runs are what they say: the same numbers as their scenario simulated directly.
  const SweepRecord r = run_sweep_item(plan, 1);
  const SimulationResult direct = simulate_scenario(sweep_scenario(plan, 1));
  ASSERT_FALSE(r.invalid) << r.reason;
  EXPECT_EQ(r.final_time, direct.final_time);
  EXPECT_EQ(direct.stats.steps, simulate_scenario(sweep_scenario(plan, 1)).stats.steps);
  EXPECT_NE(direct.stats.steps, simulate_scenario(sweep_scenario(same, 1)).stats.steps);
}

TEST(SweepPlan, AlsoKeysSetTheSameValueAndScaleMultipliesTheBase) {
  const SweepPlan plan = plan_of(R"(base = "asmc_qa_4_5.toml"
[set.simulation]
duration = 1.0
[design]
samples = 5
[[factor]]
key = "plant.nominal_length"
also = ["controller.design.nominal_length"]
range = [5.5, 6.5]
[[factor]]
name = "kd_scale"
key = "controller.kd"
scale = [0.5, 1.0]
[[factor]]
key = "plant.trolley_mass"
scale = [2.0, 3.0]
)");
  for (int s = 0; s < 5; ++s) {
    const Scenario sc = sweep_scenario(plan, s);
    const auto& v = plan.values[static_cast<std::size_t>(s)];
    EXPECT_EQ(sc.plant.nominal_length, v[0]);
    EXPECT_EQ(sc.controller.design.nominal_length, v[0]);
    EXPECT_DOUBLE_EQ(sc.controller.sliding.kd(0, 0), 1e5 * v[1]);
    EXPECT_DOUBLE_EQ(sc.controller.sliding.kd(1, 1), 1e5 * v[1]);
    EXPECT_GE(sc.plant.trolley_mass, 10.0);  // 5 kg base times [2, 3]
    EXPECT_LE(sc.plant.trolley_mass, 15.0);
    EXPECT_EQ(sc.controller.design.trolley_mass, 5.0);
  }
}

TEST(SweepPlan, SensorNoiseIsAFactorAndEveryLawOfASampleSeesTheSameNoise) {
  // The Chapter 5 rig: sampled at 1 kHz with encoders; the noise on theta varies.
  const SweepPlan plan = plan_of(R"(base = "quanser_5_2.toml"
[set.simulation]
duration = 0.5
[set.sensing]
noise_std = [0.0, 0.0, 0.0]
[design]
samples = 4
seed = 3
[[factor]]
name = "theta_noise"
key = "sensing.noise_std[2]"
log_range = [1e-4, 1e-2]
[[controller]]
name = "5_2"
[[controller]]
name = "5_1"
law = "asmc_5_1"
inherit = false
mode = "sampled"
sample_rate = 1000
lambda = [7.0, 8.0]
alpha = 3.0
kd = [3.0, 2.0]
)");
  std::set<unsigned> seeds;
  for (int sample = 0; sample < 4; ++sample) {
    const Scenario a = sweep_scenario(plan, 2 * sample), b = sweep_scenario(plan, 2 * sample + 1);
    const double v = plan.values[static_cast<std::size_t>(sample)][0];
    EXPECT_GE(v, 1e-4);
    EXPECT_LE(v, 1e-2);
    EXPECT_EQ(a.loop.sensing.noise_std(2), v);
    EXPECT_EQ(b.loop.sensing.noise_std(2), v);
    EXPECT_EQ(a.loop.sensing.noise_std(0), 0.0);
    EXPECT_EQ(a.loop.sensing.seed, b.loop.sensing.seed);  // paired noise
    seeds.insert(a.loop.sensing.seed);
    EXPECT_EQ(a.controller.law, "asmc_5_2");
    EXPECT_EQ(b.controller.law, "asmc_5_1");
  }
  EXPECT_EQ(seeds.size(), 4u);  // a new noise sequence per sample
  // Log-uniform strata: one sample per quarter of [log 1e-4, log 1e-2].
  std::set<int> strata;
  for (const auto& row : plan.values) strata.insert(static_cast<int>(std::floor((std::log10(row[0]) + 4.0) / 2.0 * 4)));
  EXPECT_EQ(strata.size(), 4u);
  const SweepRecord r = run_sweep_item(plan, 0);
  EXPECT_FALSE(r.invalid) << r.reason;
  EXPECT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
}

TEST(SweepRun, ARunGivesTheNumbersOfItsScenarioRunDirectly) {
  const SweepPlan plan = plan_of(small_sweep(3));
  for (int k : {0, 3, 5}) {
    const SweepRecord r = run_sweep_item(plan, k);
    const SimulationResult direct = simulate_scenario(sweep_scenario(plan, k));
    ASSERT_FALSE(r.invalid) << r.reason;
    EXPECT_EQ(r.status, direct.status);
    EXPECT_EQ(r.final_time, direct.final_time);
    for (std::size_t m = 0; m < plan.metrics.size(); ++m) {
      const auto it = std::find_if(direct.metrics.begin(), direct.metrics.end(),
                                   [&](const auto& p) { return p.first == plan.metrics[m]; });
      ASSERT_NE(it, direct.metrics.end());
      EXPECT_EQ(r.metrics[m], it->second) << plan.metrics[m];
    }
  }
}

// Equal to the bit, NaN included (a run that stops before the payload is still has no residual
// sway).
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// What a sweep runs: Recording::kMetricsOnly, no rows, the law's storage at the first and the last
// sample only. Everything it reports must be what the run with rows reports.
void expect_metrics_only_run_is_the_same(const Scenario& scenario) {
  SCOPED_TRACE(scenario.source);
  const SimulationResult full = simulate_scenario(scenario);
  const SimulationResult lean = simulate_scenario(scenario, Recording::kMetricsOnly);
  EXPECT_TRUE(lean.series.data.empty());
  EXPECT_EQ(lean.series.names, full.series.names);
  EXPECT_EQ(lean.series.units, full.series.units);
  EXPECT_EQ(lean.status, full.status);
  EXPECT_EQ(lean.reason, full.reason);
  EXPECT_TRUE(same_bits(lean.final_time, full.final_time));
  EXPECT_TRUE(lean.final_state == full.final_state);
  EXPECT_EQ(lean.stats.steps, full.stats.steps);
  EXPECT_EQ(lean.stats.rhs_evaluations, full.stats.rhs_evaluations);
  ASSERT_EQ(lean.metrics.size(), full.metrics.size());
  for (std::size_t m = 0; m < full.metrics.size(); ++m) {
    EXPECT_EQ(lean.metrics[m].first, full.metrics[m].first);
    EXPECT_TRUE(same_bits(lean.metrics[m].second, full.metrics[m].second))
        << full.metrics[m].first << ": " << lean.metrics[m].second << " against "
        << full.metrics[m].second;
  }
}

TEST(SweepRun, AMetricsOnlyRunKeepsNoRowAndReportsTheSameNumbersToTheBit) {
  const auto shortened = [](const char* file, double duration) {
    Scenario s = load_scenario(kThesis / file);
    s.simulation.duration = duration;
    return s;
  };
  // Continuous laws with a passivity theorem (the storage is read at the first and last rows):
  // rigid sliding-mode in q_a and rho_a, the boundary layer, mu-tip on the flexible cable (N = 2).
  // Each shortened to a few seconds after the payload starts to move.
  for (const auto& [file, duration] : {std::pair{"asmc_qa_4_5.toml", 10.0},
                                       {"asmc_rho_a_4_5.toml", 10.0},
                                       {"asmc_boundary_4_5.toml", 10.0},
                                       {"mu_tip_3_4.toml", 4.0}}) {
    const Scenario s = shortened(file, duration);
    const SimulationResult r = simulate_scenario(s);
    ASSERT_EQ(r.status, SimulationStatus::kFinished) << r.reason;
    const auto storage = [&](const char* name) {
      return std::find_if(r.metrics.begin(), r.metrics.end(),
                          [&](const auto& m) { return m.first == name; })->second;
    };
    // The last row's storage is not the first's (a stale one would pass for it otherwise).
    EXPECT_NE(storage("storage_final"), storage("storage_initial"));
    expect_metrics_only_run_is_the_same(s);
  }
  // A law without a passivity theorem, and a sampled loop on rig-like sensors.
  expect_metrics_only_run_is_the_same(shortened("pd1_3_6.toml", 5.0));
  expect_metrics_only_run_is_the_same(shortened("quanser_5_1.toml", 6.0));
  // Runs that stop: the payload sweep's boundary layer goes slack within a microsecond on most
  // cranes (docs/sweeps.md), where the last row is the last valid instant located.
  const SweepPlan plan = load_sweep(fs::path(CRANELAB_SOURCE_DIR) / "scenarios" / "sweeps" /
                                    "asmc_payload.toml");
  const Scenario slack = sweep_scenario(plan, 2);
  ASSERT_EQ(simulate_scenario(slack).status, SimulationStatus::kCableSlack);
  expect_metrics_only_run_is_the_same(slack);
  expect_metrics_only_run_is_the_same(sweep_scenario(plan, 0));
}

TEST(SweepRun, AnInvalidSampledCraneIsRecordedWithItsReasonNotDropped) {
  // payload_mass down to -100 kg: the scenario rules reject those samples.
  std::string text = small_sweep(10);
  text.replace(text.find("range = [300.0, 700.0]"), 22, "range = [-100.0, 700.0]");
  const SweepPlan plan = plan_of(text);
  const SweepOutcome out = run_sweep(plan, {.threads = 2});
  ASSERT_EQ(out.records.size(), 20u);
  int invalid = 0;
  for (const SweepRecord& r : out.records) {
    const bool negative = plan.values[static_cast<std::size_t>(r.sample)][0] < 0.0;
    EXPECT_EQ(r.invalid, negative) << r.reason;
    if (r.invalid) {
      ++invalid;
      EXPECT_NE(r.reason.find("payload_mass"), std::string::npos) << r.reason;
    }
  }
  EXPECT_GT(invalid, 0);
}

TEST(SweepRun, ResultsDoNotDependOnTheNumberOfThreads) {
  const SweepPlan plan = plan_of(small_sweep(12));
  const fs::path d1 = fresh_dir("t1"), d3 = fresh_dir("t3");
  const SweepOutcome a = run_sweep(plan, {.threads = 1, .output = d1});
  const SweepOutcome b = run_sweep(plan, {.threads = 3, .output = d3});
  ASSERT_TRUE(a.complete && b.complete);
  EXPECT_EQ(read(d1 / "runs.csv"), read(d3 / "runs.csv"));
  EXPECT_EQ(read(d1 / "summary.json"), read(d3 / "summary.json"));
  EXPECT_FALSE(fs::exists(d1 / "runs.csv.partial"));
  fs::remove_all(d1);
  fs::remove_all(d3);
}

TEST(SweepRun, AnInterruptedSweepResumesWithoutLosingOrRepeatingRows) {
  // 200 runs: the stop below comes from the progress callback on the committing thread, and the
  // workers must not finish every run before it wakes (20 runs of ~1 ms did on a loaded machine).
  const SweepPlan plan = plan_of(small_sweep(100));
  const fs::path whole = fresh_dir("whole"), part = fresh_dir("part");
  ASSERT_TRUE(run_sweep(plan, {.threads = 2, .output = whole}).complete);

  std::atomic<bool> stop{false};
  SweepOptions first{.threads = 2, .output = part};
  first.stop = &stop;
  first.progress = [&](int done, int, int) { if (done >= 5) stop = true; };
  const SweepOutcome o1 = run_sweep(plan, first);
  ASSERT_FALSE(o1.complete);
  ASSERT_GE(o1.records.size(), 5u);
  ASSERT_LT(o1.records.size(), 200u);
  ASSERT_TRUE(fs::exists(part / "runs.csv.partial"));
  ASSERT_FALSE(fs::exists(part / "runs.csv"));
  // A torn last line, as a kill during a write leaves it.
  { std::ofstream(part / "runs.csv.partial", std::ios::app) << "17,8,rho_a,512.3,0.00"; }

  const SweepOutcome o2 = run_sweep(plan, {.threads = 2, .output = part});
  ASSERT_TRUE(o2.complete);
  EXPECT_EQ(o2.resumed, static_cast<int>(o1.records.size()));
  EXPECT_EQ(read(whole / "runs.csv"), read(part / "runs.csv"));
  EXPECT_EQ(read(whole / "summary.json"), read(part / "summary.json"));

  // Running the complete sweep again runs nothing and keeps the file.
  const SweepOutcome o3 = run_sweep(plan, {.threads = 2, .output = part});
  EXPECT_EQ(o3.resumed, 200);
  EXPECT_EQ(read(whole / "runs.csv"), read(part / "runs.csv"));
  fs::remove_all(whole);
  fs::remove_all(part);
}

TEST(SweepRun, PartialRowsOfAnotherPlanAreRefused) {
  const fs::path d = fresh_dir("other");
  std::atomic<bool> stop{true};
  SweepOptions o{.threads = 1, .output = d};
  o.stop = &stop;
  (void)run_sweep(plan_of(small_sweep(4)), o);
  ASSERT_TRUE(fs::exists(d / "runs.csv.partial"));
  try {
    (void)run_sweep(plan_of(small_sweep(5)), {.threads = 1, .output = d});
    FAIL() << "expected SweepError";
  } catch (const SweepError& e) {
    EXPECT_NE(std::string(e.what()).find("another sweep plan"), std::string::npos) << e.what();
  }
  fs::remove_all(d);
}

TEST(SweepRun, AFreshStartRemovesACompleteSweepOfAnotherPlan) {
  const fs::path d = fresh_dir("fresh");
  ASSERT_TRUE(run_sweep(plan_of(small_sweep(3)), {.threads = 1, .output = d}).complete);
  const SweepPlan other = plan_of(small_sweep(4));
  {
    SweepWriter w(other, d, /*resume=*/false);
    w.append(run_sweep_items(other, 0, 3));
  }
  EXPECT_FALSE(fs::exists(d / "runs.csv"));
  const SweepOutcome o = run_sweep(other, {.threads = 1, .output = d});
  EXPECT_EQ(o.resumed, 3);
  EXPECT_TRUE(o.complete);
  fs::remove_all(d);
}

TEST(SweepRun, ACompleteSweepWhoseFingerprintFileWasLostIsRecognised) {
  // A stop between the rename of runs.csv and the write of plan.fingerprint: the partial stamp
  // still names the plan.
  const SweepPlan plan = plan_of(small_sweep(3));
  const fs::path d = fresh_dir("stamp");
  ASSERT_TRUE(run_sweep(plan, {.threads = 1, .output = d}).complete);
  fs::rename(d / "plan.fingerprint", d / "runs.csv.partial.plan");
  const SweepOutcome o = run_sweep(plan, {.threads = 1, .output = d});
  EXPECT_EQ(o.resumed, plan.runs());
  EXPECT_TRUE(fs::exists(d / "plan.fingerprint"));
  fs::remove_all(d);
}

TEST(SweepRun, APartialFileWithATornHeaderStartsOver) {
  const SweepPlan plan = plan_of(small_sweep(3));
  const fs::path d = fresh_dir("torn");
  fs::create_directories(d);
  { std::ofstream(d / "runs.csv.partial.plan") << plan.fingerprint << "\n"; }
  { std::ofstream(d / "runs.csv.partial") << "run,sample,contr"; }
  const SweepOutcome o = run_sweep(plan, {.threads = 1, .output = d});
  EXPECT_EQ(o.resumed, 0);
  EXPECT_TRUE(o.complete);
  EXPECT_EQ(read(d / "runs.csv").substr(0, 21), "run,sample,controller");
  fs::remove_all(d);
}

TEST(SweepRun, AnExceptionFromTheProgressCallbackStopsTheSweep) {
  const SweepPlan plan = plan_of(small_sweep(100));
  SweepOptions o{.threads = 2};
  o.progress = [](int, int, int) { throw std::runtime_error("stop here"); };
  try {
    (void)run_sweep(plan, o);
    FAIL() << "the callback's exception was swallowed";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "stop here");
  }
}

TEST(SweepCsv, ARowParsesBackToTheSameRecord) {
  const SweepPlan plan = plan_of(small_sweep(2));
  SweepRecord r = run_sweep_item(plan, 3);
  r.reason = "a \"quoted\", comma-holding reason";
  const auto back = parse_sweep_csv_row(plan, sweep_csv_row(plan, r));
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->run, r.run);
  EXPECT_EQ(back->status, r.status);
  EXPECT_EQ(back->final_time, r.final_time);
  EXPECT_EQ(back->metrics, r.metrics);  // shortest round-trip formatting: exact
  EXPECT_EQ(back->reason, r.reason);
  EXPECT_FALSE(parse_sweep_csv_row(plan, "3,1,qa,1,2").has_value());
}

TEST(SweepSummary, StatisticsMatchADirectComputation) {
  SweepPlan plan = plan_of(small_sweep(5));
  plan.metrics = {"m"};
  std::vector<SweepRecord> records;
  const double qa[] = {1, 2, 3, 4, 10}, rho[] = {2, 2, 5, 4, 13};
  for (int s = 0; s < 5; ++s) {
    for (int c = 0; c < 2; ++c) {
      SweepRecord r;
      r.run = 2 * s + c;
      r.sample = s;
      r.controller = c;
      r.metrics = {c == 0 ? qa[s] : rho[s]};
      if (c == 1 && s == 4) r.status = SimulationStatus::kCableSlack;  // not counted, not paired
      records.push_back(r);
    }
  }
  const SweepSummary sum = summarize_sweep(plan, records);
  ASSERT_EQ(sum.metrics.size(), 2u);
  const MetricSummary& a = sum.metrics[0];
  EXPECT_EQ(a.finished, 5);
  EXPECT_EQ(a.failed, 0);
  EXPECT_DOUBLE_EQ(a.mean, 4.0);
  EXPECT_DOUBLE_EQ(a.median, 3.0);
  EXPECT_DOUBLE_EQ(a.q25, 2.0);  // type 7: h = 4 * 0.25 = 1
  EXPECT_DOUBLE_EQ(a.q95, 4.0 + 0.8 * 6.0);
  EXPECT_DOUBLE_EQ(a.std, std::sqrt((9 + 4 + 1 + 0 + 36) / 4.0));
  const MetricSummary& b = sum.metrics[1];
  EXPECT_EQ(b.finished, 4);
  EXPECT_EQ(b.failed, 1);
  EXPECT_DOUBLE_EQ(b.mean, 13.0 / 4.0);
  ASSERT_EQ(sum.paired.size(), 1u);
  const PairedDifference& d = sum.paired[0];
  EXPECT_EQ(d.pairs, 4);  // sample 4 dropped: rho_a did not finish
  EXPECT_DOUBLE_EQ(d.mean, (1 + 0 + 2 + 0) / 4.0);
  // The bootstrap interval of a mean lies inside the range of the differences and holds the mean.
  EXPECT_GE(d.ci_low, 0.0);
  EXPECT_LE(d.ci_high, 2.0);
  EXPECT_LE(d.ci_low, d.mean);
  EXPECT_GE(d.ci_high, d.mean);
  EXPECT_LT(d.ci_low, d.ci_high);
}

TEST(SweepSummary, BootstrapIntervalCoversTheTrueMeanAtAboutItsLevel) {
  // Differences ~ N(1, 1) drawn with a fixed stream; over 200 sweeps of 40 pairs a 90 % interval
  // must hold the true mean about 180 times (binomial sd ~4.2, so 165..195 is a wide margin).
  SweepPlan plan = plan_of(small_sweep(40));
  plan.metrics = {"m"};
  plan.confidence = 0.9;
  plan.bootstrap_resamples = 1000;
  std::uint64_t state = 12345;
  auto normal = [&] {  // Box-Muller on SplitMix64
    auto next = [&] {
      std::uint64_t z = (state += 0x9e3779b97f4a7c15ull);
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
      return (static_cast<double>((z ^ (z >> 31)) >> 11) + 0.5) * 0x1.0p-53;
    };
    return std::sqrt(-2.0 * std::log(next())) * std::cos(2.0 * M_PI * next());
  };
  int covered = 0;
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<SweepRecord> records;
    for (int s = 0; s < 40; ++s)
      for (int c = 0; c < 2; ++c) {
        SweepRecord r;
        r.run = 2 * s + c;
        r.sample = s;
        r.controller = c;
        r.metrics = {c == 0 ? 0.0 : 1.0 + normal()};
        records.push_back(r);
      }
    plan.seed = static_cast<std::uint64_t>(trial);
    const PairedDifference d = summarize_sweep(plan, records).paired[0];
    covered += d.ci_low <= 1.0 && 1.0 <= d.ci_high;
  }
  EXPECT_GE(covered, 165);
  EXPECT_LE(covered, 195);
}

TEST(SweepSummary, StatusCountsKeepControllerNamesWithSlashes) {
  std::string text = small_sweep(2);
  text.replace(text.find("name = \"qa\""), 11, "name = \"asmc/qa\"");
  const SweepPlan plan = plan_of(text);
  std::vector<SweepRecord> records;
  for (int k = 0; k < plan.runs(); ++k) {
    SweepRecord r;
    r.run = k;
    r.sample = k / 2;
    r.controller = k % 2;
    r.metrics.assign(plan.metrics.size(), 1.0);
    records.push_back(r);
  }
  const fs::path d = fresh_dir("slash");
  fs::create_directories(d);
  write_sweep_summary(plan, records, d);
  const std::string json = read(d / "summary.json");
  EXPECT_NE(json.find("\"asmc/qa\" : {\n            \"finished\" : 2"), std::string::npos) << json.substr(0, 2000);
  fs::remove_all(d);
}

TEST(SweepDesign, TheValidationTrialDoesNotDependOnTheSeed) {
  // A range that reaches invalid values: whatever the seed, the plan parses and the rejected
  // samples are results (the trial uses the middle of each range).
  for (int seed = 1; seed <= 6; ++seed) {
    std::string text = small_sweep(10);
    text.replace(text.find("range = [300.0, 700.0]"), 22, "range = [-500.0, 750.0]");
    text.replace(text.find("seed = 7"), 8, fmt::format("seed = {}", seed));
    EXPECT_NO_THROW((void)plan_of(text)) << "seed " << seed;
  }
}

TEST(SweepDesign, LogRangeGridEndsAreExact) {
  const SweepPlan plan = plan_of(grid_sweep(R"([[factor]]
key = "plant.payload_mass"
log_range = [100.0, 10000.0]
grid_levels = 3
)"));
  ASSERT_EQ(plan.samples, 3);
  EXPECT_EQ(plan.values[0][0], 100.0);
  EXPECT_NEAR(plan.values[1][0], 1000.0, 1e-9);
  EXPECT_EQ(plan.values[2][0], 10000.0);
}

// A sweep simulates, so its base (with the sweep's [set]) needs a duration; the message names it.
TEST(SweepErrors, ABaseWithoutDurationIsRefusedAtPlanTime) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("cranelab_sweep_nodur_{}", ::getpid());
  fs::create_directories(dir);
  std::string base = read(kThesis / "asmc_qa_4_5.toml");
  const auto at = base.find("duration = 63.0");
  ASSERT_NE(at, std::string::npos);
  base.erase(at, std::string("duration = 63.0").size());
  std::ofstream(dir / "base.toml") << base;
  const std::string head = "base = \"base.toml\"\n[design]\nsamples = 3\n";
  try {
    (void)parse_sweep(head, "nodur.toml", dir);
    ADD_FAILURE() << "a base without a duration was accepted";
  } catch (const SweepError& e) {
    EXPECT_NE(std::string(e.what()).find("simulation.duration is required"), std::string::npos)
        << e.what();
  }
  EXPECT_NO_THROW((void)parse_sweep(head + "[set.simulation]\nduration = 1.0\n", "dur.toml", dir));
  fs::remove_all(dir);
}

TEST(SweepErrors, BadInputNamesTheKeyTheValueAndWhatIsAllowed) {
  auto message = [](const std::string& text) {
    try {
      (void)parse_sweep(text, "bad.toml", kThesis);
    } catch (const SweepError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  const std::string head = "base = \"asmc_qa_4_5.toml\"\n[design]\nsamples = 3\n";
  EXPECT_NE(message("[design]\nsamples = 3\n").find("base is required"), std::string::npos);
  EXPECT_NE(message("base = \"missing.toml\"\n[design]\nsamples = 3\n").find("cannot open"), std::string::npos);
  EXPECT_NE(message(head + "[[factor]]\nkey = \"plant.payload_mass\"\nrange = [700.0, 300.0]\n").find("low <= high"),
            std::string::npos);
  EXPECT_NE(message(head + "[[factor]]\nkey = \"plant.payload_mass\"\n").find("give exactly one of"), std::string::npos);
  const std::string typo = message(head + "[[factor]]\nkey = \"plant.payload_mss\"\nrange = [1.0, 2.0]\n");
  EXPECT_NE(typo.find("plant.payload_mss"), std::string::npos) << typo;
  EXPECT_NE(typo.find("allowed keys"), std::string::npos) << typo;
  const std::string metric = message("metrics = [\"rms_error\"]\n" + head);
  EXPECT_NE(metric.find("metrics[0] = \"rms_error\""), std::string::npos) << metric;
  EXPECT_NE(metric.find("rms_position_error_x"), std::string::npos) << metric;
  EXPECT_NE(message("base = \"asmc_qa_4_5.toml\"\n[design]\nkind = \"sobol\"\n").find("allowed: \"lhs\""),
            std::string::npos);
  EXPECT_NE(message(head + "[[controller]]\nlaw = \"asmc_qa\"\n").find("controller[0].name is required"),
            std::string::npos);
  const std::string law = message(head + "[[controller]]\nname = \"x\"\nlaw = \"lqr\"\n");
  EXPECT_NE(law.find("controller.law = \"lqr\""), std::string::npos) << law;
  EXPECT_NE(message(head + "[[factor]]\nkey = \"initial.q_offset[2]\"\nrange = [0.0, 0.1]\n").find("no array entry"),
            std::string::npos);
  try {
    (void)load_sweep(kThesis);
    ADD_FAILURE() << "a directory loaded as a sweep";
  } catch (const SweepError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
  const std::string twice = message(head + "[[factor]]\nkey = \"plant.payload_mass\"\nrange = [1.0, 2.0]\n"
                                            "[[factor]]\nkey = \"plant.trolley_mass\"\nalso = [\"plant.payload_mass\"]\n"
                                            "range = [1.0, 2.0]\n");
  EXPECT_NE(twice.find("already set by factor"), std::string::npos) << twice;
  EXPECT_NE(message(head + "[[factor]]\nkey = \"plant.payload_mass\"\nname = \"status\"\nrange = [1.0, 2.0]\n")
                .find("reserved"),
            std::string::npos);
  EXPECT_NE(message(head + "[[factor]]\nkey = \"plant.payload_mass\"\nname = \"a,b\"\nrange = [1.0, 2.0]\n")
                .find("without commas"),
            std::string::npos);
  EXPECT_NE(message(head + "[[factor]]\nkey = \"plant.trolley_mass\"\nalso = [\"controller.design.trolley_mass\"]\n"
                           "scale = [1.0, 2.0]\n").find("scale with also is ambiguous"),
            std::string::npos);
  EXPECT_NE(message(head + "[[factor]]\nkey = \"initial.q_offset[99999999999]\"\nrange = [0.0, 1.0]\n")
                .find("expected section.key or section.key[index]"),
            std::string::npos);
  EXPECT_NE(message(head + "colour = 1\n").find("unknown key 'design.colour'"), std::string::npos);
  const std::string sim = message(head + "[[controller]]\nname = \"x\"\nsimulation = 1e-6\n");
  EXPECT_NE(sim.find("controller[0].simulation = 1e-06: expected a table of [simulation] keys"),
            std::string::npos) << sim;
  const std::string sim_key = message(head + "[[controller]]\nname = \"x\"\nsimulation = { rtl = 1e-6 }\n");
  EXPECT_NE(sim_key.find("unknown key 'simulation.rtl'"), std::string::npos) << sim_key;
  const std::string sim_value = message(head + "[[controller]]\nname = \"x\"\nsimulation = { rtol = 2.0 }\n");
  EXPECT_NE(sim_value.find("simulation.rtol = 2"), std::string::npos) << sim_value;
  EXPECT_NE(message("base = \"../rigid_free_swing.toml\"\n[design]\nsamples = 3\n").find("open-loop scenario"),
            std::string::npos);
}

}  // namespace
}  // namespace cranelab

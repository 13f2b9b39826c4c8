// Whole-run harness for sweeps (docs/performance.md, "Sweeps"): simulated seconds per wall-clock
// second per core of a sweep file's runs, on one thread (the median of --repeats) and on every
// core, next to the same runs' simulations alone (simulate_scenario on prebuilt scenarios), the
// reference measured in the same process: their ratio is what the sweep machinery (building each
// run's scenario and controller, collecting metrics) costs.
//
//   sweep_throughput [--runs N] [--repeats R] SWEEP.toml...
#include <algorithm>
#include <chrono>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "cranelab/sweep.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Sweep throughput: simulated seconds per wall second per core"};
  std::vector<std::string> files;
  int runs = 0, repeats = 5;
  app.add_option("sweeps", files, "Sweep files")->required();
  app.add_option("--runs", runs, "Runs of each sweep timed (default: all)");
  app.add_option("--repeats", repeats, "Repetitions; the median is reported");
  CLI11_PARSE(app, argc, argv);
  const int cores = static_cast<int>(std::thread::hardware_concurrency());
  fmt::print("| sweep | runs | finished | simulated [s] | 1 thread: wall [s] | sim-s / wall-s / core | "
             "simulations alone: wall [s] | ratio | {} threads: sim-s / wall-s / core |\n", cores);
  fmt::print("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const std::string& file : files) {
    const cranelab::SweepPlan plan = cranelab::load_sweep(file);
    const int n = runs > 0 ? std::min(runs, plan.runs()) : plan.runs();
    std::vector<double> sweep_wall, sim_wall;
    double simulated = 0.0;
    int finished = 0;
    std::vector<cranelab::Scenario> scenarios;
    for (int k = 0; k < n; ++k) {
      try {
        scenarios.push_back(cranelab::sweep_scenario(plan, k));
      } catch (const cranelab::SweepError&) {
      }
    }
    for (int r = 0; r < repeats; ++r) {
      auto t0 = Clock::now();
      const auto records = cranelab::run_sweep_items(plan, 0, n);
      sweep_wall.push_back(seconds_since(t0));
      simulated = 0.0;
      finished = 0;
      for (const auto& rec : records) {
        simulated += rec.simulated_time;
        finished += !rec.invalid && rec.status == cranelab::SimulationStatus::kFinished;
      }
      t0 = Clock::now();
      for (const cranelab::Scenario& sc : scenarios) (void)cranelab::simulate_scenario(sc);
      sim_wall.push_back(seconds_since(t0));
    }
    // Every core: a sweep of n runs through the thread pool (no output files).
    std::vector<double> pool_wall;
    cranelab::SweepPlan sub = plan;
    sub.samples = (n + static_cast<int>(plan.controllers.size()) - 1) / static_cast<int>(plan.controllers.size());
    sub.values.resize(static_cast<std::size_t>(sub.samples));
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = Clock::now();
      cranelab::SweepOptions options;
      options.threads = cores;
      (void)cranelab::run_sweep(sub, options);
      pool_wall.push_back(seconds_since(t0));
    }
    double sub_simulated = simulated * static_cast<double>(sub.runs()) / std::max(n, 1);
    const double w1 = median(sweep_wall), ws = median(sim_wall), wp = median(pool_wall);
    fmt::print("| {} | {} | {} | {:.0f} | {:.3f} | {:.0f} | {:.3f} | {:.2f} | {:.0f} |\n", plan.name, n, finished,
               simulated, w1, simulated / w1, ws, w1 / ws, sub_simulated / wp / cores);
  }
  return 0;
}

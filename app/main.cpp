// cranelab command-line tool: `simulate` runs a scenario file and writes its results, `model`
// prints the model's matrices and derived quantities at one state, `analyze` runs the design
// computations, `sweep` runs a robustness sweep.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <fmt/format.h>

#include "commands.h"
#include "cranelab/crane_model.h"
#include "cranelab/output_writer.h"
#include "cranelab/scenario.h"
#include "cranelab/simulator.h"
#include "cranelab/version.h"

namespace cranelab::app {

std::filesystem::path find_script(std::string_view name, const char* env_var) {
  namespace fs = std::filesystem;
  if (const char* env = std::getenv(env_var)) return env;
  std::vector<fs::path> candidates;
#ifdef CRANELAB_SOURCE_DIR
  candidates.emplace_back(fs::path(CRANELAB_SOURCE_DIR) / "scripts" / name);
#endif
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path().parent_path() / "scripts" / name);
    candidates.push_back(exe.parent_path().parent_path().parent_path() / "scripts" / name);
  }
  for (const fs::path& c : candidates)
    if (fs::exists(c)) return c;
  return {};
}

int run_simulate(const SimulateArgs& args) {
  // Everything that can reject the input happens before the first file is written.
  const Scenario scenario = load_scenario(args.scenario);
  const SimulationResult result = simulate_scenario(scenario);

  const std::filesystem::path dir = args.output_dir.empty()
                                        ? std::filesystem::path(scenario.output.directory)
                                        : std::filesystem::path(args.output_dir);
  write_results(dir, scenario, result);

  const bool finished = result.status == SimulationStatus::kFinished;
  if (!args.quiet || !finished) {
    const std::string line = fmt::format(
        "{}{}{}: t = {:.6g} s, {} steps ({} rejected), {} rhs evaluations, wall time {:.3g} s; "
        "wrote {} and {}\n",
        to_string(result.status), finished ? "" : ": ", finished ? "" : result.reason,
        result.final_time, result.stats.steps, result.stats.rejected_steps,
        result.stats.rhs_evaluations, result.wall_time_s, (dir / "timeseries.csv").string(),
        (dir / "summary.json").string());
    std::fputs(line.c_str(), finished ? stdout : stderr);
  }
  return finished ? kExitFinished : kExitNotFinished;
}

}  // namespace cranelab::app

int main(int argc, char** argv) {
  using namespace cranelab::app;
  CLI::App app{"Simulates a 2 DOF tower crane with a flexible hoist cable.", "cranelab"};
  app.set_version_flag("--version", fmt::format("cranelab {}", cranelab::kVersion));
  app.require_subcommand(1);

  SimulateArgs sim_args;
  CLI::App* simulate = app.add_subcommand(
      "simulate",
      "Run a scenario; write timeseries.csv and summary.json. Exit code 0: finished, "
      "1: the run ended early (see summary.json), 2: bad input.");
  simulate->add_option("scenario", sim_args.scenario, "Scenario file (TOML, docs/scenarios.md)")
      ->required();
  simulate->add_option("-o,--output", sim_args.output_dir,
                       "Output directory (default: [output] directory, else out/<file stem>)");
  simulate->add_flag("-q,--quiet", sim_args.quiet, "Print nothing when the run finishes");

  ModelArgs model_args;
  CLI::App* model = app.add_subcommand(
      "model",
      "Print M, K, D, f_non, qddot, energies, payload motion and cable tension at one "
      "state as one JSON object.");
  model->add_option("scenario", model_args.scenario, "Scenario file whose [plant] is used")
      ->required();
  model
      ->add_option("--state", model_args.state,
                   "q then qdot, comma-separated: x_a,phi,theta,q_e1..q_eN,"
                   "xdot_a,phidot,thetadot,qdot_e1..qdot_eN (use --state=-1,... for a leading "
                   "minus sign)")
      ->required();
  model->add_option("--input", model_args.input, "f [N],tau [N m] (default 0,0)");

  // analyze: one subcommand per analysis, sharing the options.
  AnalyzeArgs an_args;
  CLI::App* analyze = app.add_subcommand(
      "analyze",
      "Design computations of the thesis on a scenario's [plant]: mass-bounds (Figs. 4.1, 4.3), "
      "modes (equilibrium, linearisation, frequencies), mu (positive realness of the mu-tip map). "
      "Each prints a table (or --json), writes CSV, results.json and PNG plots (docs/analysis.md).");
  analyze->require_subcommand(1);
  std::vector<CLI::App*> analyses;
  for (const char* name : {"mass-bounds", "modes", "mu"}) {
    CLI::App* a = analyze->add_subcommand(name, name == std::string("mass-bounds")
                                                    ? "Bounds on M_bar and its derivatives; the delta constants"
                                                : name == std::string("modes")
                                                    ? "Hanging equilibrium, linearisation, natural frequencies"
                                                    : "Largest mu for which the mu-tip map is positive real");
    a->add_option("scenario", an_args.scenario, "Scenario file whose [plant] is used")->required();
    a->add_option("-o,--output", an_args.output_dir, "Output directory (default out/analysis/<stem>/<command>)");
    a->add_flag("--json", an_args.json, "Print the results as one JSON object");
    a->add_flag("--no-plots", an_args.no_plots, "Do not render PNG plots");
    if (a->get_name() == "mass-bounds") {
      a->add_option("--theta-points", an_args.theta_points, "Grid points in theta (default 181)");
      a->add_option("--phi-points", an_args.phi_points, "Grid points in phi (default 101)");
    } else if (a->get_name() == "modes") {
      a->add_option("--length", an_args.length, "Free length l [m] of the hanging equilibrium (default L)");
    } else {
      a->add_option("--margin", an_args.margin, "mu_recommended = mu_max - margin (default 0.05)");
      a->add_option("--mu-points", an_args.mu_points, "mu grid points on [0, 1] (default 41)");
      a->add_option("--length-points", an_args.length_points, "Hanging points over the hoist range (default 5)");
      a->add_option("--min-length", an_args.min_length, "Shortest hanging length [m] (default 0.2 L)");
      a->add_option("--damping-ratio", an_args.damping_ratio,
                    "Replace D_ee by modal damping with this ratio (e.g. when the given D_ee is indefinite)");
      a->add_flag("--no-gravity-compensation", an_args.no_gravity_compensation,
                  "Linearise the plain plant instead of the plant with the gravity feedforward");
    }
    analyses.push_back(a);
  }

  SweepArgs sweep_args;
  CLI::App* sweep = app.add_subcommand(
      "sweep",
      "Run a paired robustness sweep (docs/sweeps.md) on every core: runs.csv (one row per run), "
      "summary.json/csv, paired.csv and plots. An interrupted sweep resumes from the rows written. "
      "Exit code 0: complete, 3: interrupted (run again to resume), 2: bad input.");
  sweep->add_option("sweep", sweep_args.sweep, "Sweep file (TOML)")->required();
  sweep->add_option("-o,--output", sweep_args.output_dir, "Output directory (default out/sweeps/<file stem>)");
  sweep->add_option("-j,--threads", sweep_args.threads, "Worker threads (default: every core)");
  sweep->add_flag("--fresh", sweep_args.fresh, "Discard the rows of an earlier, interrupted run instead of resuming");
  sweep->add_flag("-q,--quiet", sweep_args.quiet, "No progress bar");
  sweep->add_flag("--no-plots", sweep_args.no_plots, "Do not render PNG plots");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    fmt::print(stderr, "cranelab: error: {}\nRun 'cranelab --help' for usage.\n", e.what());
    return kExitBadInput;
  }

  try {
    if (simulate->parsed()) return run_simulate(sim_args);
    if (sweep->parsed()) return run_sweep_command(sweep_args);
    if (analyze->parsed()) {
      for (CLI::App* a : analyses)
        if (a->parsed()) an_args.command = a->get_name();
      return run_analyze(an_args);
    }
    return run_model(model_args);
  } catch (const std::exception& e) {
    fmt::print(stderr, "cranelab: error: {}\n", e.what());
    return kExitBadInput;
  }
}

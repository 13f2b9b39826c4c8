// cranelab command-line tool: `simulate` runs a scenario file and writes its results, `model`
// prints the model's matrices and derived quantities at one state.
#include <cstdio>
#include <exception>
#include <filesystem>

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

int run_simulate(const SimulateArgs& args) {
  // Everything that can reject the input happens before the first file is written.
  const Scenario scenario = load_scenario(args.scenario);
  const CraneModel model(scenario.plant);
  Eigen::VectorXd q0, qdot0;
  initial_state(scenario, model, q0, qdot0);
  const Simulator simulator(model, scenario.input, scenario.simulation);
  const SimulationResult result = simulator.run(q0, qdot0);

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

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    fmt::print(stderr, "cranelab: error: {}\nRun 'cranelab --help' for usage.\n", e.what());
    return kExitBadInput;
  }

  try {
    if (simulate->parsed()) return run_simulate(sim_args);
    return run_model(model_args);
  } catch (const std::exception& e) {
    fmt::print(stderr, "cranelab: error: {}\n", e.what());
    return kExitBadInput;
  }
}

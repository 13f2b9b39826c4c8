// The `cranelab` subcommands. Each returns the process exit code; bad input throws (main prints
// "cranelab: error: <message>" and exits with kExitBadInput).
#pragma once

#include <filesystem>
#include <limits>
#include <string_view>
#include <string>

namespace cranelab::app {

inline constexpr int kExitFinished = 0;     // simulate: status finished; model: printed
inline constexpr int kExitNotFinished = 1;  // simulate: the run ended early (slack cable, ...)
inline constexpr int kExitBadInput = 2;     // invalid scenario, option or state; write failure
inline constexpr int kExitInterrupted = 3;  // sweep: stopped by SIGINT/SIGTERM; rerun to resume

struct SimulateArgs {
  std::string scenario;    // path of the TOML file
  std::string output_dir;  // empty: the scenario's [output] directory
  bool quiet = false;      // no summary line unless the run did not finish
};

struct ModelArgs {
  std::string scenario;
  std::string state;  // "x1,...,x2n": q then qdot, n = 3 + plant.modes
  std::string input;  // "f,tau"; empty means 0,0
};

// `analyze mass-bounds|modes|mu SCENARIO` (analyze_command.cpp, docs/analysis.md).
struct AnalyzeArgs {
  std::string command;      // "mass-bounds", "modes", "mu"
  std::string scenario;
  std::string output_dir;   // empty: out/analysis/<scenario stem>/<command>
  bool json = false;        // print one JSON object instead of the table
  bool no_plots = false;    // do not run scripts/plot_analysis.py
  int theta_points = 0, phi_points = 0;  // mass-bounds grid (0: defaults 181 x 101)
  double length = std::numeric_limits<double>::quiet_NaN();  // modes: free length l [m] (NaN: L)
  double margin = -1.0;     // mu: mu_recommended = mu_max - margin (< 0: 0.05)
  int mu_points = 0, length_points = 0;  // mu: scan sizes (0: defaults 41, 5)
  double min_length = -1.0;             // mu: shortest hanging length [m] (<= 0: 0.2 L)
  double damping_ratio = -1.0;          // mu: replace D_ee by modal damping zeta (< 0: the plant's)
  bool no_gravity_compensation = false; // mu: linearise the plain plant (its free winch is unstable)
};

// `sweep SWEEP.toml` (sweep_command.cpp, docs/sweeps.md).
struct SweepArgs {
  std::string sweep;        // path of the sweep file
  std::string output_dir;   // empty: out/sweeps/<file stem>
  int threads = 0;          // <= 0: every core
  bool fresh = false;       // discard partial results instead of resuming
  bool quiet = false;       // no progress bar
  bool no_plots = false;    // do not run scripts/plot_sweep.py
};

// A script of scripts/: $<env_var> if set, else the source tree's scripts/ (compile definition
// CRANELAB_SOURCE_DIR), else next to the binary (../scripts, ../../scripts); empty if none exists.
std::filesystem::path find_script(std::string_view name, const char* env_var);  // main.cpp

int run_simulate(const SimulateArgs& args);  // main.cpp
int run_sweep_command(const SweepArgs& args);  // sweep_command.cpp
int run_analyze(const AnalyzeArgs& args);    // analyze_command.cpp
int run_model(const ModelArgs& args);        // model_command.cpp

}  // namespace cranelab::app

// The `cranelab` subcommands. Each returns the process exit code; bad input throws (main prints
// "cranelab: error: <message>" and exits with kExitBadInput).
#pragma once

#include <string>

namespace cranelab::app {

inline constexpr int kExitFinished = 0;     // simulate: status finished; model: printed
inline constexpr int kExitNotFinished = 1;  // simulate: the run ended early (slack cable, ...)
inline constexpr int kExitBadInput = 2;     // invalid scenario, option or state; write failure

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

int run_simulate(const SimulateArgs& args);  // main.cpp
int run_model(const ModelArgs& args);        // model_command.cpp

}  // namespace cranelab::app

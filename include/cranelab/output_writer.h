// Result files, written under a temporary name in the target directory and renamed when complete,
// so a reader never sees a half-written file.
#pragma once

#include <filesystem>
#include <string>

#include "cranelab/scenario.h"
#include "cranelab/simulator.h"

namespace cranelab {

// Writes `contents` to `path` atomically (temporary file in the same directory, then rename).
void write_file_atomically(const std::filesystem::path& path, const std::string& contents);

// timeseries.csv: a header row "name [unit]" then one row per sample, full double precision.
std::string format_timeseries_csv(const TimeSeries& series);

// summary.json: status, reason, final_time, steps, rhs_evaluations, rejected_steps, wall_time_s,
// version, scenario name and source, integrator and tolerances, the plant parameters used, and
// the energy balance residual.
std::string format_summary_json(const Scenario& scenario, const SimulationResult& result);

// Creates `dir` if needed and writes both files.
void write_results(const std::filesystem::path& dir, const Scenario& scenario,
                   const SimulationResult& result);

}  // namespace cranelab

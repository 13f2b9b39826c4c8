// Robustness sweeps: a paired Monte Carlo (or grid) study of perturbed cranes across controllers.
//
// A sweep file (TOML, docs/sweeps.md) names a base scenario, the factors to vary (any numeric key
// of the scenario, or one entry of an array key, as a range, a scale of the base value or a list of
// levels), a design (Latin hypercube with a seed, or a full grid), the controllers to compare and
// the metrics to collect. Every controller sees the same sampled cranes (paired design): run
// k = sample * controllers + controller. A run depends only on the plan and k, never on the thread
// that ran it or on the other runs, so results do not depend on the number of threads, on batching
// or on resuming.
//
// The controllers are designed on the nominal crane: factors on plant.* perturb the simulated crane
// only; the base plant is copied into [controller.design] first (keys given there are kept), so a
// factor on controller.design.* is what perturbs the design model.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <filesystem>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "cranelab/scenario.h"
#include "cranelab/simulator.h"

namespace cranelab {

class SweepError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SweepFactor {
  enum class Kind {
    kRange,       // uniform on [low, high]
    kLogRange,    // log-uniform on [low, high], low > 0
    kScale,       // the base value times a uniform factor on [low, high] (every entry of an array)
    kLevels,      // one of `levels` (equally likely; the grid design takes each in turn)
  };
  std::string name;       // column name in the results (default: the key)
  std::string key;        // dotted scenario key, e.g. "plant.payload_mass", "initial.q_offset[2]"
  std::vector<std::string> also;  // further keys set to the same value (e.g. the design's copy)
  Kind kind = Kind::kRange;
  double low = 0.0, high = 0.0;
  std::vector<double> levels;
  int grid_levels = 0;    // grid design, kRange/kLogRange/kScale: points across the range (>= 2)

  std::vector<std::string> keys() const {
    std::vector<std::string> k{key};
    k.insert(k.end(), also.begin(), also.end());
    return k;
  }
};

struct SweepController {
  std::string name;       // label in the results
  toml::table table;      // the [controller] table of its runs (base merged unless inherit = false)
  // [simulation] keys of its runs, merged over the base's (its [[controller]] entry's
  // `simulation` table): a law that needs a tighter tolerance, or another integrator, than the
  // others. Empty: the base's.
  toml::table simulation;
};

// A parsed sweep: the base scenario with [set] applied and the design filled in, the factors and
// their design values, the controllers, the metrics and the summary options. Run k is sample
// k / controllers, controller k % controllers.
struct SweepPlan {
  std::string name;               // sweep file stem
  std::string source;             // sweep file path or "<string>"
  std::string description;
  std::filesystem::path base_path;  // the base scenario file
  toml::table base;               // the base scenario with [set] applied and the design filled in
  std::vector<SweepFactor> factors;
  std::vector<SweepController> controllers;
  std::string design = "lhs";     // "lhs" or "grid"
  std::uint64_t seed = 1;
  // The sliding-mode delta constants (when the controller table does not set them): computed once
  // on the nominal design and kept for every run, like the gains (true, "nominal"), or recomputed
  // from each run's design model when a factor changes it ("per_run", ~18 ms per run).
  bool nominal_deltas = true;
  int samples = 0;
  std::vector<std::vector<double>> values;  // [sample][factor]: the value each run sets
  std::vector<std::string> metrics;         // metric names collected (validated against a trial run)
  std::string reference;          // controller the paired differences are taken against
  int bootstrap_resamples = 2000;
  double confidence = 0.95;
  std::string fingerprint;        // hex digest of everything above that changes a run's numbers

  int runs() const { return samples * static_cast<int>(controllers.size()); }
};

// Parses and validates a sweep file; the design values are drawn here. Errors name the file, the
// key, the value and what is allowed (SweepError). Every controller's scenario is built once with
// each factor at the middle of its range, so a misspelt key fails here; nothing is simulated.
SweepPlan load_sweep(const std::filesystem::path& path);
SweepPlan parse_sweep(std::string_view toml_text, std::string_view source_name,
                      const std::filesystem::path& base_dir);
// The same from an already parsed document (a Python dict); nodes without a source position are
// reported without a line.
SweepPlan sweep_from_table(const toml::table& root, std::string_view source_name,
                           const std::filesystem::path& base_dir);

// The scenario of run k, as simulate_scenario takes it. Throws SweepError if the sampled values
// make the scenario invalid (e.g. a negative mass from a too wide range).
Scenario sweep_scenario(const SweepPlan& plan, int run);

struct SweepRecord {
  int run = 0, sample = 0, controller = 0;
  SimulationStatus status = SimulationStatus::kFinished;
  bool invalid = false;            // the sampled scenario was rejected before running
  std::string reason;
  double final_time = 0.0;
  double simulated_time = 0.0;     // = final_time; kept for throughput figures
  std::vector<double> metrics;     // plan.metrics order; NaN where a run has none
};

// Runs k in [begin, end) on the calling thread: each run's scenario built by sweep_scenario and
// simulated; a run the scenario rules reject is a record with invalid = true and the reason.
SweepRecord run_sweep_item(const SweepPlan& plan, int run);
std::vector<SweepRecord> run_sweep_items(const SweepPlan& plan, int begin, int end);

struct SweepOptions {
  int threads = 0;                 // <= 0: every core
  std::filesystem::path output;    // results directory; empty = do not write
  bool resume = true;              // continue from DIR/runs.csv.partial if it matches the plan
  // Called from the writing thread once at the start (done = the resumed rows) and after each
  // committed batch of rows: (done, total, failures).
  std::function<void(int, int, int)> progress;
  // Called from the writing thread at least every 200 ms (e.g. to check for a Python signal). An
  // exception from progress or poll stops the sweep: the runs in flight are committed, then it is
  // rethrown.
  std::function<void()> poll;
  const std::atomic<bool>* stop = nullptr;  // set to stop early (in-flight runs are kept)
};

struct SweepOutcome {
  std::vector<SweepRecord> records;  // in run order; all runs unless stopped
  int resumed = 0;                   // rows taken from a previous partial run
  bool complete = false;
  double wall_time_s = 0.0;          // of the runs made in this call
};

// The results directory of a sweep: DIR/runs.csv.partial, appended in run order, with the plan's
// fingerprint in DIR/runs.csv.partial.plan. Opening it loads the rows a previous run of the same
// plan left (a torn last line is dropped) and refuses another plan's rows; finish() renames the
// file to DIR/runs.csv and writes the summary. Used by run_sweep and by the Python/Dask driver.
class SweepWriter {
 public:
  SweepWriter(const SweepPlan& plan, std::filesystem::path dir, bool resume = true);
  ~SweepWriter();
  SweepWriter(const SweepWriter&) = delete;
  SweepWriter& operator=(const SweepWriter&) = delete;

  const std::vector<SweepRecord>& records() const { return records_; }  // written so far
  int done() const { return static_cast<int>(records_.size()); }
  // Appends records; they must continue the run order (record.run == done()).
  void append(const std::vector<SweepRecord>& batch);
  // After all runs: runs.csv in place, summary written. Returns the records.
  const std::vector<SweepRecord>& finish();

 private:
  const SweepPlan& plan_;
  std::filesystem::path dir_;
  std::vector<SweepRecord> records_;
  std::FILE* file_ = nullptr;
  bool finished_ = false;
};

// Runs the plan on `threads` threads. With an output directory it appends each run, in run order,
// to DIR/runs.csv.partial as it completes, resumes from the rows already there, and on completion
// renames it to DIR/runs.csv and writes the summary (write_sweep_summary).
SweepOutcome run_sweep(const SweepPlan& plan, const SweepOptions& options);

// Per controller and metric: runs, failures, mean, std, min, quantiles, max over the finished runs;
// paired differences against the reference controller with bootstrap confidence intervals.
struct MetricSummary {
  std::string controller, metric;
  int finished = 0, failed = 0;
  int values = 0;                   // finished runs with a finite value (NaN and inf left out)
  double mean = 0, std = 0, min = 0, q05 = 0, q25 = 0, median = 0, q75 = 0, q95 = 0, max = 0;
};
struct PairedDifference {
  std::string controller, reference, metric;
  int pairs = 0;                    // samples where both finished
  double mean = 0, ci_low = 0, ci_high = 0;  // of (controller - reference)
};
struct SweepSummary {
  std::vector<MetricSummary> metrics;
  std::vector<PairedDifference> paired;
  std::vector<std::pair<std::string, int>> status_counts;  // "controller/status" -> count
};
SweepSummary summarize_sweep(const SweepPlan& plan, const std::vector<SweepRecord>& records);

// runs.csv text: header and one line per record.
std::string sweep_csv_header(const SweepPlan& plan);
std::string sweep_csv_row(const SweepPlan& plan, const SweepRecord& record);

// summary.json (the plan, status counts, summaries, paired differences), summary.csv and
// paired.csv, each written atomically into dir.
void write_sweep_summary(const SweepPlan& plan, const std::vector<SweepRecord>& records,
                         const std::filesystem::path& dir);

// Parses one runs.csv line back into a record (for resuming); nullopt if malformed.
std::optional<SweepRecord> parse_sweep_csv_row(const SweepPlan& plan, std::string_view line);

}  // namespace cranelab

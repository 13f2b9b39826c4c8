// `cranelab sweep SWEEP.toml`: runs the sweep on every core with a progress bar, resumes an
// interrupted one, writes the results and renders the plots with scripts/plot_sweep.py.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>

#include "commands.h"
#include "cranelab/sweep.h"

namespace cranelab::app {

namespace fs = std::filesystem;

namespace {

std::atomic<bool> g_stop{false};

extern "C" void on_interrupt(int) { g_stop.store(true); }

// One line, redrawn in place on a terminal; on a pipe or file, a line per tenth of the runs.
class Progress {
 public:
  explicit Progress(bool quiet) : quiet_(quiet), tty_(::isatty(STDERR_FILENO) != 0),
                                  t0_(std::chrono::steady_clock::now()) {}
  void operator()(int done, int total, int failures) {
    if (!started_) {  // the first call gives the rows resumed from an earlier call
      started_ = true;
      first_ = done;
      last_tenth_ = done * 10 / std::max(total, 1);
    }
    if (quiet_) return;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    const int made = done - first_;
    const double eta = made > 0 ? elapsed / made * (total - done) : 0.0;
    if (tty_) {
      constexpr int kWidth = 30;
      const int fill = total > 0 ? kWidth * done / total : kWidth;
      fmt::print(stderr, "\r[{}{}] {}/{} runs, {} not finished, {:.1f} s, eta {:.0f} s   ",
                 std::string(static_cast<size_t>(fill), '#'), std::string(static_cast<size_t>(kWidth - fill), '.'),
                 done, total, failures, elapsed, eta);
      if (done == total) fmt::print(stderr, "\n");
    } else if (done == total || done * 10 / std::max(total, 1) > last_tenth_) {
      last_tenth_ = done * 10 / std::max(total, 1);
      fmt::print(stderr, "sweep: {}/{} runs, {} not finished, {:.1f} s\n", done, total, failures, elapsed);
    }
  }

 private:
  bool quiet_, tty_;
  std::chrono::steady_clock::time_point t0_;
  int first_ = 0, last_tenth_ = 0;
  bool started_ = false;
};

std::string render_plots(const SweepArgs& args, const fs::path& dir) {
  if (args.no_plots) return "skipped (--no-plots)";
  const fs::path python = "/usr/bin/python3";
  const fs::path script = find_script("plot_sweep.py", "CRANELAB_SWEEP_PLOT_SCRIPT");
  if (!fs::exists(python) || script.empty()) {
    fmt::print(stderr, "cranelab: warning: no sweep plots: {}\n",
               !fs::exists(python) ? "/usr/bin/python3 not found" : "scripts/plot_sweep.py not found");
    return "skipped";
  }
  const std::string cmd = fmt::format("'{}' '{}' '{}' > '{}' 2>&1", python.string(), script.string(), dir.string(),
                                      (dir / "plot.log").string());
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    fmt::print(stderr, "cranelab: warning: sweep plotting failed (exit {}), see {}\n",
               WIFEXITED(rc) ? WEXITSTATUS(rc) : rc, (dir / "plot.log").string());
    return "failed";
  }
  return "written";
}

}  // namespace

int run_sweep_command(const SweepArgs& args) {
  const SweepPlan plan = load_sweep(args.sweep);
  const fs::path dir = args.output_dir.empty() ? fs::path("out") / "sweeps" / plan.name : fs::path(args.output_dir);

  Progress progress(args.quiet);
  SweepOptions options;
  options.threads = args.threads;
  options.output = dir;
  options.resume = !args.fresh;  // --fresh: the writer removes the rows of earlier calls
  options.stop = &g_stop;
  options.progress = [&progress](int done, int total, int failures) { progress(done, total, failures); };
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
  const SweepOutcome outcome = run_sweep(plan, options);
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);

  int failures = 0;
  double simulated = 0.0;
  for (const SweepRecord& r : outcome.records) {
    failures += r.invalid || r.status != SimulationStatus::kFinished;
    simulated += r.simulated_time;
  }
  if (!outcome.complete) {
    fmt::print(stderr, "cranelab: sweep interrupted: {} of {} runs written to {}; run the same command to resume\n",
               outcome.records.size(), plan.runs(), (dir / "runs.csv.partial").string());
    return kExitInterrupted;
  }
  const std::string plots = render_plots(args, dir);
  const int made = plan.runs() - outcome.resumed;
  fmt::print("sweep {}: {} runs ({} samples x {} controllers, {} resumed), {} not finished; {} runs in {:.3g} s "
             "wall; wrote {} (runs.csv, summary.json, summary.csv, paired.csv), plots {}\n",
             plan.name, plan.runs(), plan.samples, plan.controllers.size(), outcome.resumed, failures, made,
             outcome.wall_time_s, dir.string(), plots);
  (void)simulated;
  return kExitFinished;
}

}  // namespace cranelab::app

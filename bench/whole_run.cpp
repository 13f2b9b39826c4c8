// Whole-run harness: Simulator::run on scenario files, for each integrator, timed R times.
//
// For every scenario given on the command line:
//   1. a reference run: dopri5 at rtol 1e-12, atol 1e-14, sampled at the scenario's interval;
//   2. dopri5, cvode and arkode_dirk (ESDIRK tables ARK436L2SA, order 4, and ARK548L2SA, order 5)
//      at rtol/atol (default 1e-8/1e-10), and rk4 at a fixed step h = T/n chosen
//      as the largest step whose max payload position error is no larger than dopri5's (or the step
//      given by --rk4-step);
//   3. each of those twice: sampled at the scenario's output interval, and with the interval
//      coarsened to the duration (one sample at the end), which integrates the same steps and so
//      separates the sampling cost from the integration cost.
// It prints a Markdown table: median wall time of R runs, real-time factor (simulated s / wall s),
// steps, RHS evaluations, and the payload position error against the reference, at the final time
// and as a maximum over the sample rows (both runs sample at the same times).
//
// The wall time is that of Simulator::run alone (scenario loading and model construction excluded).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "cranelab/crane_model.h"
#include "cranelab/integrator.h"
#include "cranelab/scenario.h"
#include "cranelab/simulator.h"

namespace {

using cranelab::CraneModel;
using cranelab::IntegratorKind;
using cranelab::Scenario;
using cranelab::SimulationOptions;
using cranelab::SimulationResult;
using cranelab::SimulationStatus;
using cranelab::Simulator;
using cranelab::TimeSeries;
using Eigen::VectorXd;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kReferenceRtol = 1e-12;
constexpr double kReferenceAtol = 1e-14;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Payload {
  int x = -1, y = -1;
  explicit Payload(const TimeSeries& ts) : x(ts.column("payload_x")), y(ts.column("payload_y")) {}
};

struct PayloadError {
  double final_error = kNaN;  // |p(T) - p_ref(T)| [m]
  double max_error = kNaN;    // max over the common sample rows [m]; NaN if the rows differ
};

// Both series must end at the same time; rows are compared one by one when their times agree.
PayloadError compare(const TimeSeries& run, const TimeSeries& ref) {
  PayloadError e;
  const Payload pa(run), pr(ref);
  const int na = run.rows(), nr = ref.rows();
  if (na == 0 || nr == 0) return e;
  auto distance = [&](int ia, int ir) {
    return std::hypot(run.at(ia, pa.x) - ref.at(ir, pr.x), run.at(ia, pa.y) - ref.at(ir, pr.y));
  };
  if (std::abs(run.at(na - 1, 0) - ref.at(nr - 1, 0)) <= 1e-9) e.final_error = distance(na - 1, nr - 1);
  if (na == nr) {
    double m = 0.0;
    for (int i = 0; i < na; ++i) {
      if (std::abs(run.at(i, 0) - ref.at(i, 0)) > 1e-9) return e;
      m = std::max(m, distance(i, i));
    }
    e.max_error = m;
  }
  return e;
}

// Axial natural frequencies [rad/s] of the cable with trolley and winch held, theta = 0, at free
// length l: K_ee v = w^2 M_ee v with M_ee = m2 Psi_l' Psi_l + rho_c A l Lambda_22, K_ee = E A Lambda_33 / l.
VectorXd axial_frequencies(const CraneModel& model, double l) {
  const auto& b = model.basis();
  const Eigen::MatrixXd m_ee = model.params().payload_mass * b.psi_tip().transpose() * b.psi_tip() +
                               model.mass_per_length() * l * b.lambda22();
  const Eigen::MatrixXd k_ee = (model.axial_stiffness() / l) * b.lambda33();
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(k_ee, m_ee, Eigen::EigenvaluesOnly);
  return es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
}

// RK4's stability interval on the imaginary axis is |h w| <= 2 sqrt(2).
constexpr double kRk4ImagLimit = 2.8284271247461903;
// The stability-limited RK4 run uses this fraction of the limit (the 2 % damping is no margin).
constexpr double kRk4StabilityFraction = 0.9;

struct Timed {
  SimulationResult result;  // of the last repetition
  double wall_median = kNaN;
  double wall_min = kNaN;
};

class Harness {
 public:
  Harness(const Scenario& sc, const CraneModel& model) : sc_(sc), model_(model) {
    cranelab::initial_state(sc_, model_, q0_, qd0_);
  }
  const VectorXd& q0() const { return q0_; }

  SimulationResult run_once(const SimulationOptions& opt, double* wall = nullptr) const {
    const Simulator sim(model_, sc_.input, opt);
    const auto start = std::chrono::steady_clock::now();
    SimulationResult r = sim.run(q0_, qd0_);
    const double w = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (wall) *wall = w;
    return r;
  }

  // One untimed warm-up of each, then `repeats` timed runs of each, interleaved so that a change
  // of machine load between them biases neither (their difference is the sampling cost).
  std::vector<Timed> run_timed(const std::vector<SimulationOptions>& opts, int repeats) const {
    std::vector<Timed> t(opts.size());
    std::vector<std::vector<double>> walls(opts.size());
    for (size_t k = 0; k < opts.size(); ++k) t[k].result = run_once(opts[k]);
    for (int i = 0; i < repeats; ++i) {
      for (size_t k = 0; k < opts.size(); ++k) {
        double w = 0.0;
        t[k].result = run_once(opts[k], &w);
        walls[k].push_back(w);
      }
    }
    for (size_t k = 0; k < opts.size(); ++k) {
      t[k].wall_median = median(walls[k]);
      t[k].wall_min = *std::min_element(walls[k].begin(), walls[k].end());
    }
    return t;
  }

  // Cost of one forward_dynamics call at the initial state [s], for the "model share": the least
  // of 9 batches, the one least disturbed by anything else on the machine.
  double forward_dynamics_cost() const {
    auto ws = model_.make_workspace();
    VectorXd qdd(model_.dof());
    const Eigen::Vector2d u(0.0, model_.hanging_equilibrium(q0_(cranelab::coord::kPhi)).holding_torque);
    constexpr int kBatch = 20000;
    std::vector<double> per_call;
    for (int b = 0; b < 9; ++b) {
      const auto start = std::chrono::steady_clock::now();
      for (int i = 0; i < kBatch; ++i) {
        model_.forward_dynamics(q0_, qd0_, u, qdd, ws);
        asm volatile("" : : "r"(qdd.data()) : "memory");  // keep every call
      }
      per_call.push_back(
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / kBatch);
    }
    return *std::min_element(per_call.begin(), per_call.end());
  }

 private:
  const Scenario& sc_;
  const CraneModel& model_;
  VectorXd q0_, qd0_;
};

struct Row {
  std::string integrator, settings, output;
  Timed timed;
  PayloadError error;
};

std::string status_note(const SimulationResult& r) {
  return r.status == SimulationStatus::kFinished ? "" : fmt::format(" ({})", cranelab::to_string(r.status));
}

std::string sci(double v) { return std::isfinite(v) ? fmt::format("{:.2e}", v) : "–"; }

// Largest h = T/n whose max payload error is <= target (RK4 error ~ h^4: doubling, then bisection).
// When halving h stops paying (the error falls by less than 2x: round-off or the dense output's
// floor), the target is out of reach and the step of the smallest error found is returned instead.
struct Rk4Calibration {
  long steps = 0;
  bool met = false;
  double error = kNaN;  // max payload error at that step [m]
  int trials = 0;
};

Rk4Calibration calibrate_rk4_steps(const Harness& h, SimulationOptions opt, const TimeSeries& ref,
                                   double target) {
  const double t_end = opt.duration;
  opt.integrator = IntegratorKind::kRk4;
  Rk4Calibration c;
  auto error_at = [&](long n) {
    opt.integrator_options.fixed_step = t_end / static_cast<double>(n);
    const SimulationResult r = h.run_once(opt);
    ++c.trials;
    const double e = r.status == SimulationStatus::kFinished ? compare(r.series, ref).max_error : kNaN;
    return std::isfinite(e) ? e : std::numeric_limits<double>::infinity();
  };
  auto passes = [&](long n) { return error_at(n) <= target; };
  long lo = 0, hi = std::max<long>(1, std::lround(std::ceil(t_end / 0.05)));
  double e_hi = error_at(hi);
  if (e_hi <= target) {
    while (hi > 1 && passes(hi / 2)) hi /= 2;
    lo = hi / 2;
  } else {
    double e_prev = e_hi;
    for (;;) {
      lo = hi;
      hi *= 2;
      e_hi = error_at(hi);
      if (e_hi <= target) break;
      // Once stable (finite errors), each halving of h must at least halve the error.
      if (std::isfinite(e_prev) && e_hi > 0.5 * e_prev) {
        c.steps = e_hi < e_prev ? hi : lo;
        c.error = std::min(e_hi, e_prev);
        return c;
      }
      e_prev = e_hi;
    }
  }
  // lo fails (or is 0), hi passes; bisect to within 1 %.
  while (hi - lo > std::max<long>(1, hi / 100)) {
    const long mid = lo + (hi - lo) / 2;
    if (passes(mid)) hi = mid; else lo = mid;
  }
  c.steps = hi;
  c.met = true;
  c.error = error_at(hi);
  return c;
}

struct CsvSink {
  std::ofstream out;
  void header() {
    out << "scenario,modes,duration_s,integrator,settings,output,repeats,wall_median_s,wall_min_s,"
           "real_time_factor,steps,rejected_steps,rhs_evaluations,jacobian_evaluations,samples,"
           "final_payload_x,final_payload_y,final_payload_error_m,max_payload_error_m,status\n";
  }
  void row(const Scenario& sc, int modes, const Row& r, int repeats) {
    if (!out.is_open()) return;
    const auto& res = r.timed.result;
    const Payload p(res.series);
    const int last = res.series.rows() - 1;
    out << fmt::format("{},{},{},{},\"{}\",\"{}\",{},{:.9g},{:.9g},{:.9g},{},{},{},{},{},{:.17g},{:.17g},{:.6g},{:.6g},{}\n",
                       sc.name, modes, sc.simulation.duration, r.integrator, r.settings, r.output,
                       repeats, r.timed.wall_median, r.timed.wall_min,
                       sc.simulation.duration / r.timed.wall_median, res.stats.steps,
                       res.stats.rejected_steps, res.stats.rhs_evaluations,
                       res.stats.jacobian_evaluations, res.series.rows(),
                       res.series.at(last, p.x), res.series.at(last, p.y), r.error.final_error,
                       r.error.max_error, cranelab::to_string(res.status));
  }
};

void write_reference(const std::filesystem::path& dir, const Scenario& sc, const SimulationResult& ref) {
  std::filesystem::create_directories(dir);
  std::ofstream out(dir / (sc.name + ".reference.csv"));
  const Payload p(ref.series);
  out << "t,payload_x,payload_y\n";
  for (int i = 0; i < ref.series.rows(); ++i)
    out << fmt::format("{:.17g},{:.17g},{:.17g}\n", ref.series.at(i, 0), ref.series.at(i, p.x),
                       ref.series.at(i, p.y));
}

void bench_scenario(const std::string& path, int repeats, double rk4_step, double rtol, double atol,
                    CsvSink& csv, const std::string& reference_dir) {
  const Scenario sc = cranelab::load_scenario(path);
  const CraneModel model(sc.plant);
  const Harness h(sc, model);
  const double t_end = sc.simulation.duration;
  const double dt_out = sc.simulation.output_interval;
  const int n = model.modes();
  const double target_rtf = n == 0 ? 20000.0 : 2000.0;
  const double fd_cost = h.forward_dynamics_cost();

  SimulationOptions base = sc.simulation;
  base.integrator_options.rtol = rtol;
  base.integrator_options.atol = atol;

  SimulationOptions ref_opt = sc.simulation;
  ref_opt.integrator = IntegratorKind::kDopri5;
  ref_opt.integrator_options.rtol = kReferenceRtol;
  ref_opt.integrator_options.atol = kReferenceAtol;
  double ref_wall = 0.0;
  const SimulationResult ref = h.run_once(ref_opt, &ref_wall);
  if (ref.status != SimulationStatus::kFinished)
    throw std::runtime_error(fmt::format("{}: the reference run ended early: {}", path, ref.reason));
  if (!reference_dir.empty()) write_reference(reference_dir, sc, ref);
  const Payload pr(ref.series);
  const int ref_last = ref.series.rows() - 1;

  std::vector<Row> rows;
  auto add = [&](const std::string& integrator, const std::string& settings, SimulationOptions opt) {
    SimulationOptions end_only = opt;
    end_only.output_interval = t_end;
    std::vector<Timed> timed = h.run_timed({opt, end_only}, repeats);
    for (int k = 0; k < 2; ++k) {
      Row r{integrator, settings, k == 0 ? fmt::format("every {} s", dt_out) : "end only",
            std::move(timed[k]), {}};
      r.error = compare(r.timed.result.series, ref.series);
      rows.push_back(std::move(r));
    }
  };

  // dopri5 first: its error is rk4's target.
  SimulationOptions dopri = base;
  dopri.integrator = IntegratorKind::kDopri5;
  const std::string tol = fmt::format("rtol {:g}, atol {:g}", rtol, atol);
  add("dopri5", tol, dopri);
  const double dopri_error = rows.front().error.max_error;

  SimulationOptions dop853 = base;
  dop853.integrator = IntegratorKind::kDop853;
  add("dop853", tol, dop853);

  SimulationOptions rk4 = base;
  rk4.integrator = IntegratorKind::kRk4;
  std::string rk4_note;
  if (rk4_step > 0.0) {
    rk4.integrator_options.fixed_step = rk4_step;
    rk4_note = fmt::format("rk4: fixed step {:g} s as given (--rk4-step).", rk4_step);
  } else {
    const Rk4Calibration c = calibrate_rk4_steps(h, base, ref.series, dopri_error);
    rk4.integrator_options.fixed_step = t_end / static_cast<double>(c.steps);
    rk4_note = c.met ? fmt::format(
                           "rk4: h = T/{} = {:.4g} s, the largest step (to 1 %) whose max payload "
                           "error is <= that of dopri5 at {} ({} calibration runs).",
                           c.steps, rk4.integrator_options.fixed_step, tol, c.trials)
                     : fmt::format(
                           "rk4: h = T/{} = {:.4g} s, the step of least error found ({:.2e} m): no "
                           "step reaches dopri5's {:.2e} m, the error stopped falling as h^4 ({} "
                           "calibration runs).",
                           c.steps, rk4.integrator_options.fixed_step, c.error, dopri_error,
                           c.trials);
  }
  add("rk4", fmt::format("h = {:.4g} s", rk4.integrator_options.fixed_step), rk4);

  // When the stiffest axial mode holds RK4 below one output interval, also RK4 just inside that
  // stability limit: the cheapest RK4 run there is, whatever its error.
  VectorXd omega;
  if (n > 0) omega = axial_frequencies(model, model.hoist_length(h.q0()));
  const double h_max =
      n > 0 ? kRk4StabilityFraction * kRk4ImagLimit / omega.maxCoeff() : std::numeric_limits<double>::infinity();
  if (h_max < dt_out) {
    SimulationOptions rk4s = base;
    rk4s.integrator = IntegratorKind::kRk4;
    rk4s.integrator_options.fixed_step = t_end / std::ceil(t_end / h_max);
    rk4_note += fmt::format(
        "  \nrk4 (stability-limited): h = {:.4g} s, {:g} of RK4's stability limit 2.83 / w_max for "
        "the stiffest axial mode, whatever the error.",
        rk4s.integrator_options.fixed_step, kRk4StabilityFraction);
    add("rk4", fmt::format("h = {:.4g} s (stability)", rk4s.integrator_options.fixed_step), rk4s);
  }

  SimulationOptions cvode = base;
  cvode.integrator = IntegratorKind::kCvodeBdf;
  add("cvode", tol, cvode);

  SimulationOptions rodas = base;
  rodas.integrator = IntegratorKind::kRodas4;
  add("rodas4", tol, rodas);
  // RODAS4 is of order 4 with a 3rd-order estimate: at rtol 1e-8 it resolves what the loose
  // tolerances of the closed-loop scenarios let it step over; the same run at rtol 1e-6 shows it.
  if (rtol < 1e-6) {
    SimulationOptions loose = rodas;
    loose.integrator_options.rtol = 1e-6;
    loose.integrator_options.atol = 1e-8;
    add("rodas4", "rtol 1e-06, atol 1e-08", loose);
  }

  SimulationOptions radau = base;
  radau.integrator = IntegratorKind::kRadau5;
  add("radau5", tol, radau);
  // RADAU5's error test reads 0.1 rtol^(2/3) (46x rtol at 1e-8): the same run at rtol / 100 has the
  // error the other implicit methods reach at rtol.
  if (rtol >= 1e-9) {
    SimulationOptions tight = radau;
    tight.integrator_options.rtol = rtol / 100.0;
    tight.integrator_options.atol = atol / 100.0;
    add("radau5", fmt::format("rtol {:g}, atol {:g}", rtol / 100.0, atol / 100.0), tight);
  }

  for (const auto& [table, table_name] :
       {std::pair{cranelab::ArkodeDirkTable::kArk436L2SA, "ARK436L2SA"},
        std::pair{cranelab::ArkodeDirkTable::kArk548L2SA, "ARK548L2SA"}}) {
    SimulationOptions dirk = base;
    dirk.integrator = IntegratorKind::kArkodeDirk;
    dirk.integrator_options.arkode_table = table;
    add("arkode_dirk", fmt::format("{}, {}", table_name, tol), dirk);
  }

  std::cout << fmt::format("## {} (N = {}, {} s simulated, sampled every {} s)\n\n", sc.name, n,
                           t_end, dt_out);
  std::cout << fmt::format(
      "Reference: dopri5 rtol {:g}, atol {:g}: {} steps, {:.3g} s wall; final payload position "
      "({:.12f}, {:.12f}) m.  \n",
      kReferenceRtol, kReferenceAtol, ref.stats.steps, ref_wall, ref.series.at(ref_last, pr.x),
      ref.series.at(ref_last, pr.y));
  std::cout << rk4_note << "  \n";
  if (n > 0) {
    std::string ws;
    for (int k = 0; k < omega.size(); ++k) ws += fmt::format("{}{:.1f}", k ? ", " : "", omega(k));
    const double mean_step = t_end / static_cast<double>(rows.front().timed.result.stats.steps);
    std::cout << fmt::format(
        "Axial modes at l0 = {:g} m (trolley, winch held): {} rad/s. dopri5's mean step: {:.3g} s "
        "= {:.2f} / w_max; rk4's stability limit: {:.3g} s = 2.83 / w_max.  \n",
        model.hoist_length(h.q0()), ws, mean_step, mean_step * omega.maxCoeff(),
        kRk4ImagLimit / omega.maxCoeff());
  }
  std::cout << fmt::format(
      "One forward_dynamics call here: {:.0f} ns. \"model share\" ~ (RHS evaluations + one validity "
      "check per sample, and per step for arkode_dirk, whose rates at the step's end the "
      "simulator cannot reuse) x that / wall time. Wall: median of {} runs (sampled and end-only "
      "runs interleaved).\n\n",
      fd_cost * 1e9, repeats);
  std::cout << "| integrator | settings | output | wall [ms] | x real time | steps | rejected | RHS "
               "evals | us/step | model share | final payload err [m] | max payload err [m] | "
            << fmt::format(">= {:.0f}x real time", target_rtf) << " |\n";
  std::cout << "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|\n";
  for (const Row& r : rows) {
    const SimulationResult& res = r.timed.result;
    const double wall = r.timed.wall_median;
    const double rtf = t_end / wall;
    // An integrator that holds f at the step's end (Integrator::derivative_at_end) spares the
    // simulator's validity check a model evaluation per step: all but arkode_dirk (cvode from its
    // quadratures' evaluation, and the simulator always declares quadratures).
    const bool reuses_end_rates = r.integrator != "arkode_dirk";
    const long model_calls = res.stats.rhs_evaluations +
                             (reuses_end_rates ? 0 : res.stats.steps) + res.series.rows();
    std::cout << fmt::format(
        "| {}{} | {} | {} | {:.2f} | {:.0f} | {} | {} | {} | {:.2f} | {:.0f} % | {} | {} | {} |\n",
        r.integrator, status_note(res), r.settings, r.output, wall * 1e3, rtf, res.stats.steps,
        res.stats.rejected_steps, res.stats.rhs_evaluations,
        wall / static_cast<double>(std::max<long>(1, res.stats.steps)) * 1e6,
        100.0 * static_cast<double>(model_calls) * fd_cost / wall, sci(r.error.final_error),
        sci(r.error.max_error), rtf >= target_rtf ? "met" : "not met");
    csv.row(sc, n, r, repeats);
  }
  // Sampling cost: sampled minus end-only wall of the same integration.
  std::cout << "\nSampling cost (sampled minus end-only, same steps): ";
  for (size_t i = 0; i + 1 < rows.size(); i += 2) {
    const double ds = rows[i].timed.wall_median - rows[i + 1].timed.wall_median;
    const long samples = rows[i].timed.result.series.rows();
    std::cout << fmt::format("{} {:.2f} ms ({:.2f} us/sample){}", rows[i].integrator, ds * 1e3,
                             ds / static_cast<double>(samples) * 1e6, i + 2 < rows.size() ? "; " : ".\n\n");
  }
  std::cout << std::flush;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"cranelab whole-run benchmark: Simulator::run per scenario and integrator"};
  std::vector<std::string> scenarios;
  int repeats = 7;
  double rk4_step = 0.0;
  double rtol = 1e-8, atol = 1e-10;
  std::string csv_path, reference_dir;
  app.add_option("scenarios", scenarios, "scenario files (TOML)")->required()->check(CLI::ExistingFile);
  app.add_option("--repeats,-r", repeats, "timed runs per case; the median is reported")
      ->check(CLI::Range(1, 1000));
  app.add_option("--rk4-step", rk4_step,
                 "fixed RK4 step [s]; default: calibrated to dopri5's payload error")
      ->check(CLI::PositiveNumber);
  app.add_option("--rtol", rtol, "relative tolerance of dopri5, cvode and arkode_dirk")->check(CLI::Range(1e-14, 0.1));
  app.add_option("--atol", atol, "absolute tolerance of dopri5, cvode and arkode_dirk")->check(CLI::PositiveNumber);
  app.add_option("--csv", csv_path, "also write one CSV row per case to this file");
  app.add_option("--dump-reference", reference_dir,
                 "write DIR/<scenario>.reference.csv (t, payload_x, payload_y of the reference run)");
  CLI11_PARSE(app, argc, argv);

  CsvSink csv;
  if (!csv_path.empty()) {
    csv.out.open(csv_path);
    if (!csv.out) {
      std::cerr << "whole_run: error: cannot write " << csv_path << "\n";
      return 2;
    }
    csv.header();
  }
  try {
    for (const std::string& path : scenarios)
      bench_scenario(path, repeats, rk4_step, rtol, atol, csv, reference_dir);
  } catch (const std::exception& e) {
    std::cerr << "whole_run: error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}

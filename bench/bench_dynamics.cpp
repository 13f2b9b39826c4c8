// Cost of one evaluation of the equations of motion (2.6): CraneModel::forward_dynamics, and its
// parts mass_matrix and nonlinear_forces, for N = 0, 2, 8 axial modes (Section 3.4 crane, 5 m of
// cable, hanging with sway and rates). Two reference kernels are timed in the same run (a 5x5
// Cholesky solve and 100 sin + cos), and the summary prints each median as a multiple of them, a
// figure that moves much less from machine to machine than nanoseconds do.
//
// Targets (docs/performance.md): forward_dynamics <= 0.3 us at N = 0, <= 1 us at N = 2.
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "cranelab/crane_model.h"

namespace {

using cranelab::CraneModel;
using cranelab::CraneParams;
using Eigen::VectorXd;

constexpr int kRepetitions = 10;

// The Section 3.4 crane (CraneParams defaults: L = 5 m, phi = 0 so l = 5 m) with 2 % modal cable
// damping, in a state that touches every term: hanging equilibrium plus sway, and nonzero rates.
class CraneFixture : public benchmark::Fixture {
 public:
  void SetUp(const benchmark::State& state) override {
    CraneParams p;
    p.modes = static_cast<int>(state.range(0));
    p.cable_damping_ratio = p.modes > 0 ? 0.02 : -1.0;
    model_ = std::make_unique<CraneModel>(p);
    ws_ = model_->make_workspace();
    const int d = model_->dof(), n = model_->modes();
    const auto eq = model_->hanging_equilibrium(0.0);
    q_ = eq.q;
    q_(cranelab::coord::kTheta) = 0.1;
    qd_ = VectorXd::Zero(d);
    qd_(cranelab::coord::kXa) = 0.2;
    qd_(cranelab::coord::kPhi) = 0.5;
    qd_(cranelab::coord::kTheta) = 0.05;
    for (int k = 0; k < n; ++k) {
      q_(cranelab::coord::kQe + k) *= 1.0 + 0.1 * (k + 1);
      qd_(cranelab::coord::kQe + k) = 1e-4 / (k + 1);
    }
    u_ = Eigen::Vector2d(10.0, eq.holding_torque);
    qdd_ = VectorXd::Zero(d);
    f_ = VectorXd::Zero(d);
    m_ = Eigen::MatrixXd::Zero(d, d);
  }
  void TearDown(const benchmark::State&) override { model_.reset(); }

 protected:
  std::unique_ptr<CraneModel> model_;
  CraneModel::Workspace ws_;
  VectorXd q_, qd_, qdd_, f_;
  Eigen::Vector2d u_;
  Eigen::MatrixXd m_;
};

BENCHMARK_DEFINE_F(CraneFixture, forward_dynamics)(benchmark::State& state) {
  for (auto _ : state) {
    model_->forward_dynamics(q_, qd_, u_, qdd_, ws_);
    benchmark::DoNotOptimize(qdd_.data());
    benchmark::ClobberMemory();
  }
}

BENCHMARK_DEFINE_F(CraneFixture, mass_matrix)(benchmark::State& state) {
  for (auto _ : state) {
    model_->mass_matrix(q_, m_, ws_);
    benchmark::DoNotOptimize(m_.data());
    benchmark::ClobberMemory();
  }
}

BENCHMARK_DEFINE_F(CraneFixture, nonlinear_forces)(benchmark::State& state) {
  for (auto _ : state) {
    model_->nonlinear_forces(q_, qd_, f_, ws_);
    benchmark::DoNotOptimize(f_.data());
    benchmark::ClobberMemory();
  }
}

#define CRANELAB_REGISTER(name)                                                            \
  BENCHMARK_REGISTER_F(CraneFixture, name)                                                 \
      ->ArgName("N")                                                                       \
      ->Arg(0)                                                                             \
      ->Arg(2)                                                                             \
      ->Arg(8)                                                                             \
      ->Unit(benchmark::kNanosecond)                                                       \
      ->Repetitions(kRepetitions)                                                          \
      ->ReportAggregatesOnly(true)

CRANELAB_REGISTER(forward_dynamics);
CRANELAB_REGISTER(mass_matrix);
CRANELAB_REGISTER(nonlinear_forces);

// Reference 1: solve a fixed-size 5x5 SPD system by Cholesky, the linear algebra of one N = 2
// forward_dynamics call.
void reference_llt5(benchmark::State& state) {
  Eigen::Matrix<double, 5, 5> a;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) a(i, j) = 1.0 / (1.0 + i + j) + (i == j ? 5.0 : 0.0);
  Eigen::Matrix<double, 5, 1> b = Eigen::Matrix<double, 5, 1>::LinSpaced(1.0, 2.0), x;
  for (auto _ : state) {
    benchmark::DoNotOptimize(a.data());  // the compiler must reload a and b: no constant folding
    benchmark::DoNotOptimize(b.data());
    x = a.llt().solve(b);
    benchmark::DoNotOptimize(x.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(reference_llt5)
    ->Unit(benchmark::kNanosecond)
    ->Repetitions(kRepetitions)
    ->ReportAggregatesOnly(true);

// Reference 2: 100 sin + cos of distinct arguments (libm), the scalar-math end of the spectrum.
void reference_sincos100(benchmark::State& state) {
  double x0 = 0.1;
  for (auto _ : state) {
    benchmark::DoNotOptimize(x0);
    double acc = 0.0;
    for (int i = 0; i < 100; ++i) {
      const double x = x0 + 0.01 * i;
      acc += std::sin(x) + std::cos(x);
    }
    benchmark::DoNotOptimize(acc);
  }
}
BENCHMARK(reference_sincos100)
    ->Unit(benchmark::kNanosecond)
    ->Repetitions(kRepetitions)
    ->ReportAggregatesOnly(true);

// The console report as usual, then a summary of the medians: ns, multiples of the references,
// and the targets.
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      const bool single = r.run_type == Run::RT_Iteration && r.repetitions <= 1;
      if (!median && !single) continue;
      repetitions_ = r.repetitions;
      std::string name = r.run_name.function_name;  // e.g. CraneFixture/forward_dynamics
      if (const auto slash = name.find('/'); name.starts_with("CraneFixture/")) name = name.substr(slash + 1);
      if (!r.run_name.args.empty()) name += "/" + r.run_name.args;  // N:2
      medians_ns_[name] = r.GetAdjustedRealTime() * factor_to_ns(r.time_unit);
      order_.push_back(name);
    }
  }

  void Finalize() override {
    ConsoleReporter::Finalize();
    auto& out = GetOutputStream();
    const double llt = lookup("reference_llt5"), sincos = lookup("reference_sincos100");
    out << fmt::format("\nMedians of {} repetitions (real time):\n\n", repetitions_);
    out << "| benchmark | median [ns] | / LLT 5x5 | / 100 sin+cos | target |\n";
    out << "|---|---:|---:|---:|---|\n";
    for (const std::string& name : order_) {
      const double t = medians_ns_[name];
      std::string target = "";
      if (name == "forward_dynamics/N:0") target = verdict(t, 300.0);
      if (name == "forward_dynamics/N:2") target = verdict(t, 1000.0);
      out << fmt::format("| {} | {:.1f} | {:.2f} | {:.3f} | {} |\n", name, t, t / llt, t / sincos,
                         target);
    }
    out << std::flush;
  }

 private:
  static double factor_to_ns(benchmark::TimeUnit unit) {
    switch (unit) {
      case benchmark::kNanosecond: return 1.0;
      case benchmark::kMicrosecond: return 1e3;
      case benchmark::kMillisecond: return 1e6;
      case benchmark::kSecond: return 1e9;
    }
    return 1.0;
  }
  static std::string verdict(double t_ns, double target_ns) {
    return fmt::format("<= {:.0f} ns: {}", target_ns, t_ns <= target_ns ? "met" : "NOT met");
  }
  double lookup(const std::string& name) const {
    const auto it = medians_ns_.find(name);
    return it == medians_ns_.end() ? std::nan("") : it->second;
  }
  std::map<std::string, double> medians_ns_;
  std::vector<std::string> order_;
  long repetitions_ = 0;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}

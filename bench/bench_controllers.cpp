// Cost of one evaluation of each feedback law (Controller::evaluate), built from the thesis
// scenario files exactly as `cranelab simulate` builds it, at a state mid-manoeuvre (the plant
// state off the trajectory, with sway and rates, the controller state off its initial value).
// A reference kernel, the plant's forward_dynamics at the same state, is timed in the same run.
//
// Target (docs/performance.md): <= 1 us per evaluation, no allocation (the latter is a test:
// tests/controllers/test_controller_battery.cpp).
//
//   bench_controllers SOURCE_DIR [google-benchmark flags]
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <benchmark/benchmark.h>

#include "cranelab/controller.h"
#include "cranelab/crane_model.h"
#include "cranelab/scenario.h"

namespace {

using Eigen::VectorXd;

struct Case {
  cranelab::Scenario scenario;
  std::unique_ptr<cranelab::CraneModel> model;
  std::unique_ptr<cranelab::Controller> controller;
  VectorXd q, qd, z, zdot;
};

std::unique_ptr<Case> make_case(const std::filesystem::path& file) {
  auto c = std::make_unique<Case>();
  c->scenario = cranelab::load_scenario(file);
  c->model = std::make_unique<cranelab::CraneModel>(c->scenario.plant);
  c->controller = cranelab::make_controller(c->scenario);
  cranelab::initial_state(c->scenario, *c->model, c->q, c->qd);
  c->q(cranelab::coord::kXa) += 0.05;
  c->q(cranelab::coord::kPhi) += 0.3;
  c->q(cranelab::coord::kTheta) = 0.1;
  c->qd(cranelab::coord::kXa) = 0.4;
  c->qd(cranelab::coord::kPhi) = -2.0;
  c->qd(cranelab::coord::kTheta) = 0.05;
  c->z = VectorXd::Zero(c->controller->state_size());
  c->controller->initialize(0.0, c->q, c->qd, c->z);
  c->z *= 1.01;
  c->zdot = VectorXd::Zero(c->controller->state_size());
  return c;
}

void bench_law(benchmark::State& state, const std::shared_ptr<Case>& c) {
  cranelab::ControlOutput out;
  double t = 8.0;  // mid-segment of every thesis table
  for (auto _ : state) {
    c->controller->evaluate(t, c->q, c->qd, c->z, c->zdot, out);
    benchmark::DoNotOptimize(out.u.data());
    benchmark::ClobberMemory();
  }
}

void bench_plant(benchmark::State& state, const std::shared_ptr<Case>& c) {
  auto ws = c->model->make_workspace();
  VectorXd qdd(c->model->dof());
  const Eigen::Vector2d u(10.0, 500.0);
  for (auto _ : state) {
    c->model->forward_dynamics(c->q, c->qd, u, qdd, ws);
    benchmark::DoNotOptimize(qdd.data());
    benchmark::ClobberMemory();
  }
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s SOURCE_DIR [benchmark flags]\n", argv[0]);
    return 2;
  }
  const std::filesystem::path dir = std::filesystem::path(argv[1]) / "scenarios" / "thesis";
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".toml") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    std::shared_ptr<Case> c = make_case(f);
    const std::string stem = f.stem().string();
    benchmark::RegisterBenchmark(("law/" + stem).c_str(), bench_law, c)->Repetitions(5)->ReportAggregatesOnly(true);
    benchmark::RegisterBenchmark(("plant_forward_dynamics/" + stem).c_str(), bench_plant, c)
        ->Repetitions(5)->ReportAggregatesOnly(true);
  }
  argv[1] = argv[0];
  int n = argc - 1;
  benchmark::Initialize(&n, argv + 1);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

// Helpers shared by the sweep sources: the deterministic random numbers of the design and the
// bootstrap, and the metric names a scenario's runs report.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cranelab/scenario.h"

namespace cranelab {

namespace sweep_detail {
// SplitMix64: a fixed, documented generator, so the design and the bootstrap give the same
// numbers on every platform and standard library (std::uniform_*_distribution do not).
std::uint64_t splitmix64(std::uint64_t& state);
double unit_uniform(std::uint64_t& state);                     // [0, 1), 53 bits
std::uint64_t bounded(std::uint64_t& state, std::uint64_t n);  // [0, n), unbiased
}  // namespace sweep_detail

struct SweepPlan;

// The scenario of `controller` with the factors set to `values` (one per factor); rig noise seeded
// by noise_sample. sweep_scenario is this with a sample's design values. Throws SweepError.
Scenario scenario_with_values(const SweepPlan& plan, int controller, const std::vector<double>& values,
                              const std::string& label, std::uint64_t noise_sample = 0);

// The metric names a closed-loop run of this scenario reports, in order.
std::vector<std::string> closed_loop_metric_names(const Scenario& scenario);

}  // namespace cranelab

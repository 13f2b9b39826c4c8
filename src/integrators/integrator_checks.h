// Checks and step helpers shared by the integrators in this directory (private header, not
// installed).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "cranelab/integrator.h"
#include "cranelab/ode_system.h"

namespace cranelab::integrator_checks {

// Shortest text that reads back to the same double ("1e-20", "0.1"), for error messages.
inline std::string format_number(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

inline void require_initialized(std::string_view integrator, bool initialized) {
  if (!initialized) {
    throw std::logic_error(std::string(integrator) +
                           ": step() or reinitialize() called before initialize()");
  }
}

inline void require_dimension(std::string_view integrator, const OdeSystem& system,
                              const Eigen::VectorXd& x) {
  if (system.dimension() <= 0 || x.size() != system.dimension()) {
    throw std::invalid_argument(std::string(integrator) + ": state has " +
                                std::to_string(x.size()) + " entries but the system dimension is " +
                                std::to_string(system.dimension()));
  }
}

// step() integrates forward to a finite t_stop; one behind time() is a caller bug, not a
// simulation outcome.
inline void require_forward(std::string_view integrator, double t_stop, double t) {
  if (!(t_stop >= t) || !std::isfinite(t_stop)) {
    throw std::invalid_argument(std::string(integrator) +
                                ": step(t_stop = " + format_number(t_stop) +
                                ") is not finite or is behind time() = " + format_number(t));
  }
}

// The start of every adaptive step(): the argument checks (which throw), then the outcomes that
// need no attempt. Returns the status step() returns, or nullopt when a step is to be attempted.
inline std::optional<StepStatus> before_step(std::string_view integrator, bool initialized,
                                             double t_stop, double t, long steps, long max_steps,
                                             bool start_finite) {
  require_initialized(integrator, initialized);
  require_forward(integrator, t_stop, t);
  if (t_stop == t) return StepStatus::kOk;
  if (steps >= max_steps) return StepStatus::kTooManySteps;
  if (!start_finite) return StepStatus::kNonFinite;
  return std::nullopt;
}

// Roundoff slack when testing that t lies in the last step [t0, t1]: callers compute t as
// t0 + s * (t1 - t0), which can miss an end by a few ulps. Same factor as CVODE's tfuzz.
inline bool within_step(double t, double t0, double t1) {
  constexpr double kFuzzUlps = 100.0;
  const double fuzz =
      kFuzzUlps * std::numeric_limits<double>::epsilon() * (std::abs(t1) + (t1 - t0));
  return t >= t0 - fuzz && t <= t1 + fuzz;
}

// A non-finite attempt says nothing about the error: the adaptive methods retry with this fraction
// of the step, as CVODE does after a failed right-hand side (ETACF).
inline constexpr double kNonFiniteShrink = 0.25;

// A rejected attempt of an adaptive step(): counts it, marks that the next accepted step may not
// grow, and sets the step to retry with. True when that step falls below h_floor: the caller
// returns its failure status (kNonFinite or kStepSizeCollapse).
inline bool reject(double h_retry, double h_floor, IntegratorStats& stats, bool& rejected,
                   double& h) {
  ++stats.rejected_steps;
  rejected = true;
  h = h_retry;
  return h < h_floor;
}

// The cases every interpolate() answers without its dense output: a t outside the last step
// [t0, t1] gives NaN (misuse made visible), and before any step the state itself. Returns true
// when it has written x.
inline bool interpolate_without_step(double t, double t0, double t1, bool has_step,
                                     const Eigen::VectorXd& state, Eigen::Ref<Eigen::VectorXd> x) {
  if (!within_step(t, t0, t1)) {
    x.setConstant(std::numeric_limits<double>::quiet_NaN());
    return true;
  }
  if (!has_step) {
    x = state;
    return true;
  }
  return false;
}

// Where an adaptive step of proposed size h from t goes: t + h, or exactly t_stop when the step
// comes within 1 % of it (Hairer stretches the last step rather than leave a sliver before
// t_stop; against max_step only round-off is allowed).
struct StepTarget {
  double t_new;
  bool landing;  // t_new == t_stop
};

inline StepTarget step_target(double t, double h, double t_stop, double max_step) {
  constexpr double kLandingStretch = 1.01;
  constexpr double kMaxStepSlack = 1e-9;
  double reach = kLandingStretch * h;
  if (max_step > 0.0) reach = std::min(reach, (1.0 + kMaxStepSlack) * max_step);
  const bool landing = t + reach >= t_stop;
  return {landing ? t_stop : t + h, landing};
}

// The components the local error test reads (IntegratorOptions::quadrature_error_control): a
// weight of 1 for each, 0 for a declared quadrature left out, and their count. With every weight 1
// a weighted norm is bitwise the unweighted one. A system of quadratures only keeps them all
// (as CVODE then integrates them as its state, under control).
struct ErrorMask {
  Eigen::ArrayXd weight;
  double count = 0.0;
};

inline ErrorMask error_mask(const OdeSystem& system, Eigen::Index n,
                            const IntegratorOptions& options) {
  ErrorMask mask{Eigen::ArrayXd::Ones(n), 0.0};
  if (!options.quadrature_error_control) {
    for (Eigen::Index i = 0; i < n; ++i)
      if (system.is_quadrature(static_cast<int>(i))) mask.weight(i) = 0.0;
  }
  if (mask.weight.sum() == 0.0) mask.weight.setOnes();
  mask.count = std::max(1.0, mask.weight.sum());  // n = 0: no division by 0
  return mask;
}

// Hairer's hinit (Hairer, Norsett & Wanner I, §II.4) with RMS norms: a first step for a method of
// the given order from the sizes of x, f0 = f(t, x) and of one more evaluation, never probing
// beyond t_stop (it may be a discontinuity of f). stage and f1 are scratch of x's size.
inline double initial_step(OdeSystem& system, double t, const Eigen::VectorXd& x,
                           const Eigen::VectorXd& f0, double t_stop,
                           const IntegratorOptions& options, const ErrorMask& mask, int order,
                           Eigen::VectorXd& stage, Eigen::VectorXd& f1, long& rhs_evaluations) {
  double h_max = t_stop - t;
  if (options.max_step > 0.0) h_max = std::min(h_max, options.max_step);
  auto scaled_rms = [&](const auto& v) {
    return std::sqrt(
        (v.array() / (options.atol + options.rtol * x.array().abs()) * mask.weight).square().sum() /
        mask.count);
  };
  const double d0 = scaled_rms(x);
  const double d1 = scaled_rms(f0);
  double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
  h0 = std::min(h0, h_max);
  stage = x + h0 * f0;
  system.derivatives(t + h0, stage, f1);
  ++rhs_evaluations;
  const double d2 = scaled_rms(f1 - f0) / h0;
  const double d12 = std::max(d1, d2);  // a NaN d2 compares false and leaves d1
  const double h1 =
      d12 <= 1e-15 ? std::max(1e-6, h0 * 1e-3) : std::pow(0.01 / d12, 1.0 / order);
  const double h = std::min({100.0 * h0, h1, h_max});
  return (std::isfinite(h) && h > 0.0) ? h : h0;
}

// The cubic Hermite interpolant of (x0, f0) at s = 0 and (x1, f1) at s = 1 on a step of size h:
// a continuous extension of order 3 (local error O(h^4)). No allocation.
inline void hermite_cubic(double s, double h, const Eigen::VectorXd& x0, const Eigen::VectorXd& f0,
                          const Eigen::VectorXd& x1, const Eigen::VectorXd& f1,
                          Eigen::Ref<Eigen::VectorXd> x) {
  const double r = 1.0 - s;
  const double h00 = (1.0 + 2.0 * s) * r * r;
  const double h10 = s * r * r;
  const double h01 = s * s * (3.0 - 2.0 * s);
  const double h11 = -s * s * r;
  x = h00 * x0 + (h10 * h) * f0 + h01 * x1 + (h11 * h) * f1;
}

}  // namespace cranelab::integrator_checks

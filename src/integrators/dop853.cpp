#include "dop853.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "integrator_checks.h"

namespace cranelab {
namespace {

using dop853_tableau::kA;
using dop853_tableau::kBhh;
using dop853_tableau::kC;
using dop853_tableau::kD;
using dop853_tableau::kEr;
using dop853_tableau::kStages;
using dop853_tableau::kStagesDense;

// Controller constants: dop853.f's defaults (safe, fac1 = 0.333, fac2 = 6, beta = 0).
constexpr double kSafety = 0.9;
constexpr double kFactorMin = 1.0 / 6.0;    // h_new <= 6 h
constexpr double kFactorMax = 1.0 / 0.333;  // h_new >= 0.333 h
constexpr double kExponent = 1.0 / 8.0;
// Weight of the 3rd-order estimate in the error norm (dop853.f).
constexpr double kThirdOrderWeight = 0.01;

// out = x + h sum_{j < count} a_j k(j), skipping the tableau's zeros.
template <class StageAt>
void combine(const Eigen::VectorXd& x, double h, const double* a, int count, StageAt k,
             Eigen::VectorXd& out) {
  out = x;
  for (int j = 0; j < count; ++j) {
    if (a[j] != 0.0) out.noalias() += (h * a[j]) * k(j);
  }
}

}  // namespace

Dop853Integrator::Dop853Integrator(const IntegratorOptions& options) : options_(options) {}

void Dop853Integrator::initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) {
  integrator_checks::require_dimension(name(), system, x0);
  system_ = &system;
  const Eigen::Index n = x0.size();
  for (Eigen::VectorXd* v : {&x_, &x_new_, &x_old_, &stage_, &error3_, &dense_stage_}) {
    v->setZero(n);
  }
  for (Stages* stages : {&trial_, &accepted_}) {
    for (Eigen::VectorXd& k : *stages) k.setZero(n);
  }
  for (Eigen::VectorXd& k : extra_) k.setZero(n);
  for (Eigen::VectorXd& d : dense_) d.setZero(n);
  mask_ = integrator_checks::error_mask(system, n, options_);
  stats_ = {};
  steps_since_initialize_ = 0;
  h_ = 0.0;
  rejected_ = false;
  restart(t0, x0);
}

void Dop853Integrator::reinitialize(double t, const Eigen::VectorXd& x) {
  integrator_checks::require_initialized(name(), system_ != nullptr);
  integrator_checks::require_dimension(name(), *system_, x);
  restart(t, x);  // keeps h_ as the hint
}

void Dop853Integrator::restart(double t, const Eigen::VectorXd& x) {
  t_ = t;
  t_previous_ = t;
  x_ = x;
  system_->derivatives(t_, x_,
                       accepted_[kEndStage]);  // the slope from before a discontinuity is stale
  ++stats_.rhs_evaluations;
  trial_[0] = accepted_[kEndStage];
  start_finite_ = x_.allFinite() && trial_[0].allFinite();
  has_step_ = false;
  dense_ready_ = false;
}

double Dop853Integrator::attempt(double h) {
  auto k = [this](int j) -> const Eigen::VectorXd& { return trial_[j]; };
  for (int i = 1; i < kStages; ++i) {
    combine(x_, h, kA[i], i, k, stage_);
    system_->derivatives(t_ + kC[i] * h, stage_, trial_[i]);
  }
  stats_.rhs_evaluations += kStages - 1;
  combine(x_, h, kA[kStages], kStages, k, x_new_);

  // The two estimates, without the factor h (applied to the norm, as in dop853.f).
  stage_.setZero();
  error3_.setZero();
  for (int j = 0; j < kStages; ++j) {
    if (kEr[j] != 0.0) stage_.noalias() += kEr[j] * trial_[j];
    const double w3 = kA[kStages][j] - kBhh[j];
    if (w3 != 0.0) error3_.noalias() += w3 * trial_[j];
  }
  const auto scale = options_.atol + options_.rtol * x_.array().abs().max(x_new_.array().abs());
  const double error5 = (stage_.array() / scale * mask_.weight).square().sum();
  const double error3 = (error3_.array() / scale * mask_.weight).square().sum();
  double denominator = error5 + kThirdOrderWeight * error3;
  if (denominator == 0.0) denominator = 1.0;  // both estimates vanish: the error is 0
  const double error =
      std::abs(h) * error5 / std::sqrt(denominator * mask_.count);
  return x_new_.allFinite() ? error : std::numeric_limits<double>::quiet_NaN();
}

StepStatus Dop853Integrator::step(double t_stop) {
  if (const auto done = integrator_checks::before_step(name(), system_ != nullptr, t_stop, t_,
                                                      steps_since_initialize_, options_.max_steps,
                                                      start_finite_)) {
    return *done;
  }

  if (h_ == 0.0) {
    h_ = options_.initial_step > 0.0
             ? options_.initial_step
             : integrator_checks::initial_step(*system_, t_, x_, trial_[0], t_stop, options_,
                                               mask_, order(), stage_, x_new_,
                                               stats_.rhs_evaluations);
  }
  const double h_floor = options_.min_step * (std::abs(t_) + 1.0);
  h_ = std::max(h_, h_floor);
  for (;;) {
    if (options_.max_step > 0.0) h_ = std::min(h_, options_.max_step);
    const auto [t_new, landing] = integrator_checks::step_target(t_, h_, t_stop, options_.max_step);
    const double h = t_new - t_;

    const double error = attempt(h);
    if (!std::isfinite(error)) {
      if (integrator_checks::reject(integrator_checks::kNonFiniteShrink * h, h_floor, stats_,
                                    rejected_, h_)) {
        return StepStatus::kNonFinite;
      }
      continue;
    }
    const double factor_error = std::pow(error, kExponent);
    if (error > 1.0) {
      if (integrator_checks::reject(h / std::min(kFactorMax, factor_error / kSafety), h_floor,
                                    stats_, rejected_, h_)) {
        return StepStatus::kStepSizeCollapse;
      }
      continue;
    }

    // Accepted.
    double h_next = h / std::clamp(factor_error / kSafety, kFactorMin, kFactorMax);
    if (rejected_) h_next = std::min(h_next, h);
    rejected_ = false;
    // A step cut short to hit t_stop says little about the step the solution allows.
    if (landing) h_next = std::max(h_next, h_);

    system_->derivatives(t_new, x_new_, trial_[kEndStage]);
    ++stats_.rhs_evaluations;
    x_old_.swap(x_);  // swaps storage: no copy, no allocation
    x_.swap(x_new_);
    trial_.swap(accepted_);
    trial_[0] = accepted_[kEndStage];  // FSAL
    dense_ready_ = false;
    t_previous_ = t_;
    t_ = t_new;
    h_ = h_next;
    has_step_ = true;
    ++stats_.steps;
    ++steps_since_initialize_;
    // The end slope may be non-finite although x_ is (a model leaving its domain exactly at the
    // end): the next step reports it.
    start_finite_ = trial_[0].allFinite();
    return StepStatus::kOk;
  }
}

void Dop853Integrator::build_dense_output() const {
  const double h = t_ - t_previous_;
  auto k = [this](int j) -> const Eigen::VectorXd& {
    return j <= kEndStage ? accepted_[j] : extra_[j - kEndStage - 1];
  };
  for (int s = kEndStage + 1; s < kStagesDense; ++s) {
    combine(x_old_, h, kA[s], s, k, dense_stage_);
    system_->derivatives(t_previous_ + kC[s] * h, dense_stage_, extra_[s - kEndStage - 1]);
  }
  stats_.rhs_evaluations += kStagesDense - kEndStage - 1;
  dense_[0] = x_ - x_old_;
  dense_[1] = h * accepted_[0] - dense_[0];
  dense_[2] = dense_[0] - h * accepted_[kEndStage] - dense_[1];
  for (int r = 0; r < 4; ++r) {
    dense_[3 + r].setZero();
    for (int j = 0; j < kStagesDense; ++j) {
      if (kD[r][j] != 0.0) dense_[3 + r].noalias() += (h * kD[r][j]) * k(j);
    }
  }
  dense_ready_ = true;
}

void Dop853Integrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const {
  assert(x.size() == x_.size());
  if (integrator_checks::interpolate_without_step(t, t_previous_, t_, has_step_, x_, x)) return;
  if (!dense_ready_) build_dense_output();
  const double s = (t - t_previous_) / (t_ - t_previous_);
  const double r = 1.0 - s;
  const auto& d = dense_;
  x = x_old_ +
      s * (d[0] + r * (d[1] + s * (d[2] + r * (d[3] + s * (d[4] + r * (d[5] + s * d[6]))))));
}

}  // namespace cranelab

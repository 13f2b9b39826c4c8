#include "rk4.h"

#include <cassert>
#include <limits>
#include <utility>

#include "integrator_checks.h"

namespace cranelab {
namespace {

// A remaining interval shorter than fixed_step * (1 + kLandingSlack) is taken in one step, so that
// roundoff in t_stop or in the grid never leaves a sliver step behind.
constexpr double kLandingSlack = 1e-6;

}  // namespace

Rk4Integrator::Rk4Integrator(const IntegratorOptions& options) : options_(options) {}

void Rk4Integrator::initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) {
  integrator_checks::require_dimension(name(), system, x0);
  system_ = &system;
  const Eigen::Index n = x0.size();
  for (Eigen::VectorXd* v :
       {&x_, &f_, &x_previous_, &f_previous_, &k2_, &k3_, &k4_, &stage_, &x_new_, &f_new_}) {
    v->setZero(n);
  }
  stats_ = {};
  steps_since_initialize_ = 0;
  restart(t0, x0);
}

void Rk4Integrator::reinitialize(double t, const Eigen::VectorXd& x) {
  integrator_checks::require_initialized(name(), system_ != nullptr);
  integrator_checks::require_dimension(name(), *system_, x);
  restart(t, x);
}

void Rk4Integrator::restart(double t, const Eigen::VectorXd& x) {
  t_ = t;
  t_previous_ = t;
  x_ = x;
  system_->derivatives(t_, x_, f_);  // f after a discontinuity must be re-evaluated, not reused
  ++stats_.rhs_evaluations;
  start_finite_ = x_.allFinite() && f_.allFinite();
  has_step_ = false;
  grid_origin_ = t;
  grid_index_ = 0;
}

StepStatus Rk4Integrator::step(double t_stop) {
  integrator_checks::require_initialized(name(), system_ != nullptr);
  integrator_checks::require_forward(name(), t_stop, t_);
  if (t_stop == t_) return StepStatus::kOk;
  if (steps_since_initialize_ >= options_.max_steps) return StepStatus::kTooManySteps;
  if (!start_finite_) return StepStatus::kNonFinite;  // accepted steps are finite by construction

  const double fixed_step = options_.fixed_step;
  double t_new = grid_origin_ + static_cast<double>(grid_index_ + 1) * fixed_step;
  const bool landing = t_new >= t_stop - kLandingSlack * fixed_step;
  if (landing) t_new = t_stop;
  const double h = t_new - t_;
  const double half = 0.5 * h;

  stage_ = x_ + half * f_;
  system_->derivatives(t_ + half, stage_, k2_);
  stage_ = x_ + half * k2_;
  system_->derivatives(t_ + half, stage_, k3_);
  stage_ = x_ + h * k3_;
  system_->derivatives(t_new, stage_, k4_);
  x_new_ = x_ + (h / 6.0) * (f_ + 2.0 * (k2_ + k3_) + k4_);
  system_->derivatives(t_new, x_new_, f_new_);  // next step's first stage and dense-output slope
  stats_.rhs_evaluations += 4;

  if (!x_new_.allFinite() || !f_new_.allFinite()) return StepStatus::kNonFinite;

  x_previous_.swap(x_);  // swaps storage: no copy, no allocation
  x_.swap(x_new_);
  f_previous_.swap(f_);
  f_.swap(f_new_);
  t_previous_ = t_;
  t_ = t_new;
  has_step_ = true;
  if (landing) {
    grid_origin_ = t_stop;
    grid_index_ = 0;
  } else {
    ++grid_index_;
  }
  ++stats_.steps;
  ++steps_since_initialize_;
  return StepStatus::kOk;
}

void Rk4Integrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const {
  assert(x.size() == x_.size());
  if (integrator_checks::interpolate_without_step(t, t_previous_, t_, has_step_, x_, x)) return;
  const double h = t_ - t_previous_;
  integrator_checks::hermite_cubic((t - t_previous_) / h, h, x_previous_, f_previous_, x_, f_, x);
}

}  // namespace cranelab

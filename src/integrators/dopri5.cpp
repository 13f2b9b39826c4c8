#include "dopri5.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "integrator_checks.h"

namespace cranelab {
namespace {

// Dormand & Prince (1980) tableau, as in Hairer's dopri5.f.
constexpr double kC2 = 1.0 / 5.0, kC3 = 3.0 / 10.0, kC4 = 4.0 / 5.0, kC5 = 8.0 / 9.0;
constexpr double kA21 = 1.0 / 5.0;
constexpr double kA31 = 3.0 / 40.0, kA32 = 9.0 / 40.0;
constexpr double kA41 = 44.0 / 45.0, kA42 = -56.0 / 15.0, kA43 = 32.0 / 9.0;
constexpr double kA51 = 19372.0 / 6561.0, kA52 = -25360.0 / 2187.0, kA53 = 64448.0 / 6561.0,
                 kA54 = -212.0 / 729.0;
constexpr double kA61 = 9017.0 / 3168.0, kA62 = -355.0 / 33.0, kA63 = 46732.0 / 5247.0,
                 kA64 = 49.0 / 176.0, kA65 = -5103.0 / 18656.0;
constexpr double kA71 = 35.0 / 384.0, kA73 = 500.0 / 1113.0, kA74 = 125.0 / 192.0,
                 kA75 = -2187.0 / 6784.0, kA76 = 11.0 / 84.0;
// 5th minus 4th order weights.
constexpr double kE1 = 71.0 / 57600.0, kE3 = -71.0 / 16695.0, kE4 = 71.0 / 1920.0,
                 kE5 = -17253.0 / 339200.0, kE6 = 22.0 / 525.0, kE7 = -1.0 / 40.0;
// Dense output (Hairer's d1..d7 for contd5).
constexpr double kD1 = -12715105075.0 / 11282082432.0, kD3 = 87487479700.0 / 32700410799.0,
                 kD4 = -10690763975.0 / 1880347072.0, kD5 = 701980252875.0 / 199316789632.0,
                 kD6 = -1453857185.0 / 822651844.0, kD7 = 69997945.0 / 29380423.0;

// Controller constants: Hairer's defaults.
constexpr double kSafety = 0.9;
constexpr double kMinFactor = 0.2;   // h_new >= 0.2 h
constexpr double kMaxFactor = 10.0;  // h_new <= 10 h
constexpr double kBeta = 0.04;       // PI (Lund) stabilisation
constexpr double kExponent = 0.2 - kBeta * 0.75;
constexpr double kMinErrorOld = 1e-4;

}  // namespace

Dopri5Integrator::Dopri5Integrator(const IntegratorOptions& options) : options_(options) {}

void Dopri5Integrator::initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) {
  integrator_checks::require_dimension(name(), system, x0);
  system_ = &system;
  const Eigen::Index n = x0.size();
  for (Eigen::VectorXd* v : {&x_, &k1_, &k2_, &k3_, &k4_, &k5_, &k6_, &k7_, &stage_, &x_new_,
                             &dense0_, &dense1_, &dense2_, &dense3_, &dense4_}) {
    v->setZero(n);
  }
  mask_ = integrator_checks::error_mask(system, n, options_);
  stats_ = {};
  steps_since_initialize_ = 0;
  h_ = 0.0;
  error_old_ = kMinErrorOld;
  rejected_ = false;
  restart(t0, x0);
}

void Dopri5Integrator::reinitialize(double t, const Eigen::VectorXd& x) {
  integrator_checks::require_initialized(name(), system_ != nullptr);
  integrator_checks::require_dimension(name(), *system_, x);
  restart(t, x);  // keeps h_ as the hint: the order does not restart, unlike a multistep method
}

void Dopri5Integrator::restart(double t, const Eigen::VectorXd& x) {
  t_ = t;
  t_previous_ = t;
  x_ = x;
  system_->derivatives(t_, x_, k1_);  // FSAL stage from before a discontinuity is stale
  ++stats_.rhs_evaluations;
  start_finite_ = x_.allFinite() && k1_.allFinite();
  has_step_ = false;
}

double Dopri5Integrator::attempt(double h, double t_new) {
  const double t = t_;
  stage_ = x_ + (h * kA21) * k1_;
  system_->derivatives(t + kC2 * h, stage_, k2_);
  stage_ = x_ + h * (kA31 * k1_ + kA32 * k2_);
  system_->derivatives(t + kC3 * h, stage_, k3_);
  stage_ = x_ + h * (kA41 * k1_ + kA42 * k2_ + kA43 * k3_);
  system_->derivatives(t + kC4 * h, stage_, k4_);
  stage_ = x_ + h * (kA51 * k1_ + kA52 * k2_ + kA53 * k3_ + kA54 * k4_);
  system_->derivatives(t + kC5 * h, stage_, k5_);
  stage_ = x_ + h * (kA61 * k1_ + kA62 * k2_ + kA63 * k3_ + kA64 * k4_ + kA65 * k5_);
  system_->derivatives(t_new, stage_, k6_);
  x_new_ = x_ + h * (kA71 * k1_ + kA73 * k3_ + kA74 * k4_ + kA75 * k5_ + kA76 * k6_);
  system_->derivatives(t_new, x_new_, k7_);
  stats_.rhs_evaluations += 6;

  // Any NaN/Inf in x_new_ or k7_ (which carry all earlier stages) makes the norm non-finite.
  stage_ = h * (kE1 * k1_ + kE3 * k3_ + kE4 * k4_ + kE5 * k5_ + kE6 * k6_ + kE7 * k7_);
  const double sum = (stage_.array() /
                      (options_.atol + options_.rtol * x_.array().abs().max(x_new_.array().abs())) *
                      mask_.weight)
                         .square()
                         .sum();
  return std::sqrt(sum / mask_.count);
}

void Dopri5Integrator::build_dense_output(double h) {
  // Called before x_/k1_ advance: x_ is the step's start, x_new_ its end, k7_ f at the end.
  dense0_ = x_;
  dense1_ = x_new_ - x_;
  dense2_ = h * k1_ - dense1_;
  dense3_ = dense1_ - h * k7_ - dense2_;
  dense4_ = h * (kD1 * k1_ + kD3 * k3_ + kD4 * k4_ + kD5 * k5_ + kD6 * k6_ + kD7 * k7_);
}

StepStatus Dopri5Integrator::step(double t_stop) {
  if (const auto done = integrator_checks::before_step(name(), system_ != nullptr, t_stop, t_,
                                                      steps_since_initialize_, options_.max_steps,
                                                      start_finite_)) {
    return *done;
  }

  if (h_ == 0.0) {
    h_ = options_.initial_step > 0.0
             ? options_.initial_step
             : integrator_checks::initial_step(*system_, t_, x_, k1_, t_stop, options_, mask_,
                                               order(), stage_, k2_, stats_.rhs_evaluations);
  }
  // Collapse means the error test or a non-finite stage asked for less than this; a small hint
  // (or a step shortened to land on a close t_stop) is not a collapse.
  const double h_floor = options_.min_step * (std::abs(t_) + 1.0);
  h_ = std::max(h_, h_floor);
  for (;;) {
    if (options_.max_step > 0.0) h_ = std::min(h_, options_.max_step);
    const auto [t_new, landing] = integrator_checks::step_target(t_, h_, t_stop, options_.max_step);
    const double h = t_new - t_;

    const double error = attempt(h, t_new);
    if (!std::isfinite(error)) {
      if (integrator_checks::reject(integrator_checks::kNonFiniteShrink * h, h_floor, stats_,
                                    rejected_, h_)) {
        return StepStatus::kNonFinite;
      }
      continue;
    }
    const double factor_error = std::pow(error, kExponent);
    if (error > 1.0) {
      if (integrator_checks::reject(h / std::min(1.0 / kMinFactor, factor_error / kSafety),
                                    h_floor, stats_, rejected_, h_)) {
        return StepStatus::kStepSizeCollapse;
      }
      continue;
    }

    // Accepted. PI controller: h_new = h / fac, fac = err^(0.2 - 0.75 beta) / err_old^beta /
    // safety.
    double factor = factor_error / std::pow(error_old_, kBeta) / kSafety;
    factor = std::clamp(factor, 1.0 / kMaxFactor, 1.0 / kMinFactor);
    double h_next = h / factor;
    error_old_ = std::max(error, kMinErrorOld);
    if (rejected_) h_next = std::min(h_next, h);
    rejected_ = false;
    // A step cut short to hit t_stop says little about the step the solution allows.
    if (landing) h_next = std::max(h_next, h_);

    build_dense_output(h);
    x_.swap(x_new_);  // swaps storage: no copy, no allocation
    k1_.swap(k7_);    // FSAL
    t_previous_ = t_;
    t_ = t_new;
    h_ = h_next;
    has_step_ = true;
    ++stats_.steps;
    ++steps_since_initialize_;
    return StepStatus::kOk;
  }
}

void Dopri5Integrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const {
  assert(x.size() == x_.size());
  if (integrator_checks::interpolate_without_step(t, t_previous_, t_, has_step_, x_, x)) return;
  const double s = (t - t_previous_) / (t_ - t_previous_);
  const double r = 1.0 - s;
  x = dense0_ + s * (dense1_ + r * (dense2_ + s * (dense3_ + r * dense4_)));
}

}  // namespace cranelab

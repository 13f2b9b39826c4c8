#include "rodas4.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>
#include <type_traits>
#include <utility>

#include "integrator_checks.h"

namespace cranelab {
namespace {

using rodas4_tableau::kA;
using rodas4_tableau::kAlpha;
using rodas4_tableau::kC;
using rodas4_tableau::kGamma;
using rodas4_tableau::kGammaSum;

constexpr double kSafety = 0.9;
constexpr double kFactorMin = 1.0 / 6.0;  // h_new <= 6 h
constexpr double kFactorMax = 5.0;        // h_new >= 0.2 h
constexpr double kMinErrorAccepted = 1e-2;

}  // namespace

Rodas4Integrator::Rodas4Integrator(const IntegratorOptions& options) : options_(options) {}

void Rodas4Integrator::initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) {
  integrator_checks::require_dimension(name(), system, x0);
  system_ = &system;
  const int n = static_cast<int>(x0.size());
  jacobian_.initialize(system, n);
  const int nf = jacobian_.feedback_count();
  for (Eigen::VectorXd* v : {&x_, &f0_, &x_new_, &f1_, &stage_, &rhs_, &ft_, &scratch_, &dense_x0_,
                             &dense_f0_, &dense_x1_, &dense_f1_}) {
    v->setZero(n);
  }
  for (Eigen::VectorXd& k : k_) k.setZero(n);
  g_block_.setZero(nf, nf);
  block_k_.setZero(nf);
  lu_ = DenseLu(nf);
  mask_ = integrator_checks::error_mask(system, n, options_);
  stats_ = {};
  steps_since_initialize_ = 0;
  h_ = 0.0;
  restart(t0, x0);
}

void Rodas4Integrator::reinitialize(double t, const Eigen::VectorXd& x) {
  integrator_checks::require_initialized(name(), system_ != nullptr);
  integrator_checks::require_dimension(name(), *system_, x);
  restart(t, x);  // keeps h_ as the hint, as dopri5
}

void Rodas4Integrator::restart(double t, const Eigen::VectorXd& x) {
  t_ = t;
  t_previous_ = t;
  x_ = x;
  system_->derivatives(t_, x_, f0_);
  ++stats_.rhs_evaluations;
  start_finite_ = x_.allFinite() && f0_.allFinite();
  has_step_ = false;
  jacobian_current_ = false;
  h_accepted_ = 0.0;
  rejected_ = false;
}

void Rodas4Integrator::build_jacobian() {
  const long differenced = jacobian_.build(*system_, t_, x_, f0_, scratch_);
  const double dt = DifferenceJacobian::increment(t_);
  system_->derivatives(t_ + dt, x_, scratch_);
  ft_ = (scratch_ - f0_) / dt;
  stats_.rhs_evaluations += differenced + 1;
  ++stats_.jacobian_evaluations;
  jacobian_current_ = true;
}

void Rodas4Integrator::solve(Eigen::VectorXd& r, Eigen::VectorXd& k) {
  const std::vector<int>& feedback = jacobian_.feedback();
  const int nf = jacobian_.feedback_count();
  for (int a = 0; a < nf; ++a) block_k_(a) = r(feedback[a]);
  lu_.solve_in_place(block_k_);
  for (int a = 0; a < nf; ++a) k(feedback[a]) = block_k_(a);
  // Quadrature rows: (1 / (h gamma)) k_q - J_qF k_F = r_q.
  for (int q = 0; q < jacobian_.quadrature_count(); ++q) {
    const int i = jacobian_.quadrature()[q];
    k(i) = (r(i) + jacobian_.jqf().row(q).dot(block_k_)) / gamma_h_inverse_;
  }
}

template <int I>
void Rodas4Integrator::stage_state() {
  const Eigen::Index n = x_.size();
  const double* __restrict x = x_.data();
  const double* k[I];
  for (int j = 0; j < I; ++j) k[j] = k_[j].data();
  double* __restrict out = stage_.data();
  for (Eigen::Index e = 0; e < n; ++e) {
    double s = x[e];
    for (int j = 0; j < I; ++j) s += kA[I][j] * k[j][e];
    out[e] = s;
  }
}

template <int I>
void Rodas4Integrator::stage_rhs(const Eigen::VectorXd& f, double h) {
  const Eigen::Index n = x_.size();
  const double g = kGammaSum[I] * h;
  double c[I > 0 ? I : 1];
  const double* k[I > 0 ? I : 1];
  for (int j = 0; j < I; ++j) {
    c[j] = kC[I][j] / h;
    k[j] = k_[j].data();
  }
  const double* __restrict fd = f.data();
  const double* __restrict ft = ft_.data();
  double* __restrict out = rhs_.data();
  for (Eigen::Index e = 0; e < n; ++e) {
    double s = fd[e] + g * ft[e];
    for (int j = 0; j < I; ++j) s += c[j] * k[j][e];
    out[e] = s;
  }
}

double Rodas4Integrator::attempt(double h, double t_new) {
  gamma_h_inverse_ = 1.0 / (h * kGamma);
  g_block_ = jacobian_.minus_jff();
  g_block_.diagonal().array() += gamma_h_inverse_;
  lu_.factor(g_block_);
  // A singular G (a zero pivot) shows as a non-finite solution below, a nearly singular one as a
  // huge error: both are rejections.
  const auto stage = [&]<int I>(std::integral_constant<int, I>) {
    const Eigen::VectorXd* f = &f0_;
    if constexpr (I > 0) {
      stage_state<I>();
      const double ti = I >= 4 ? t_new : t_ + kAlpha[I] * h;
      system_->derivatives(ti, stage_, scratch_);
      ++stats_.rhs_evaluations;
      f = &scratch_;
    }
    stage_rhs<I>(*f, h);
    solve(rhs_, k_[I]);
  };
  [&]<int... I>(std::integer_sequence<int, I...>) {
    (stage(std::integral_constant<int, I>{}), ...);
  }(std::make_integer_sequence<int, kStages>{});
  x_new_ = stage_ + k_[kStages - 1];  // X_6 + K_6
  // Any NaN/Inf in a stage reaches K_6 and x_new_, hence the norm.
  const double sum =
      (k_[kStages - 1].array() /
       (options_.atol + options_.rtol * x_.array().abs().max(x_new_.array().abs())) *
       mask_.weight)
          .square()
          .sum();
  const double error = std::sqrt(sum / mask_.count);
  return x_new_.allFinite() ? error : std::numeric_limits<double>::quiet_NaN();
}

StepStatus Rodas4Integrator::step(double t_stop) {
  if (const auto done = integrator_checks::before_step(name(), system_ != nullptr, t_stop, t_,
                                                      steps_since_initialize_, options_.max_steps,
                                                      start_finite_)) {
    return *done;
  }

  if (h_ == 0.0) {
    h_ = options_.initial_step > 0.0
             ? options_.initial_step
             : integrator_checks::initial_step(*system_, t_, x_, f0_, t_stop, options_, mask_,
                                               order(), stage_, scratch_, stats_.rhs_evaluations);
  }
  const double h_floor = options_.min_step * (std::abs(t_) + 1.0);
  h_ = std::max(h_, h_floor);
  if (!jacobian_current_) build_jacobian();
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
    double factor = std::clamp(std::pow(error, 0.25) / kSafety, kFactorMin, kFactorMax);
    if (error > 1.0) {
      double h_retry = h / factor;
      // rodas.f: before the first accepted step a rejection cuts the step tenfold.
      if (steps_since_initialize_ == 0) h_retry = std::min(h_retry, 0.1 * h);
      if (integrator_checks::reject(h_retry, h_floor, stats_, rejected_, h_)) {
        return StepStatus::kStepSizeCollapse;
      }
      continue;
    }

    // Accepted. Gustafsson's predictive controller (rodas.f, PRED).
    if (h_accepted_ > 0.0) {
      double gustafsson = (h_accepted_ / h) *
                          std::pow(error * error / error_accepted_, 0.25) / kSafety;
      gustafsson = std::clamp(gustafsson, kFactorMin, kFactorMax);
      factor = std::max(factor, gustafsson);
    }
    h_accepted_ = h;
    error_accepted_ = std::max(kMinErrorAccepted, error);
    double h_next = h / factor;
    if (rejected_) h_next = std::min(h_next, h);
    rejected_ = false;
    if (landing) h_next = std::max(h_next, h_);

    system_->derivatives(t_new, x_new_, f1_);
    ++stats_.rhs_evaluations;
    dense_x0_ = x_;
    dense_f0_ = f0_;
    x_.swap(x_new_);
    f0_.swap(f1_);
    dense_x1_ = x_;
    dense_f1_ = f0_;
    t_previous_ = t_;
    t_ = t_new;
    h_ = h_next;
    has_step_ = true;
    jacobian_current_ = false;
    ++stats_.steps;
    ++steps_since_initialize_;
    // The end slope may be non-finite although x_ is (a model leaving its domain exactly at the
    // end): the next step reports it.
    start_finite_ = f0_.allFinite();
    return StepStatus::kOk;
  }
}

void Rodas4Integrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const {
  assert(x.size() == x_.size());
  if (integrator_checks::interpolate_without_step(t, t_previous_, t_, has_step_, x_, x)) return;
  const double h = t_ - t_previous_;
  integrator_checks::hermite_cubic((t - t_previous_) / h, h, dense_x0_, dense_f0_, dense_x1_,
                                   dense_f1_, x);
}

}  // namespace cranelab

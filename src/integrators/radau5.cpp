#include "radau5.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <complex>
#include <limits>

#include "radau5_tableau.h"

namespace cranelab {
namespace {

namespace tab = radau5_tableau;

constexpr double kEpsilon = std::numeric_limits<double>::epsilon();
constexpr int kMaxNewton = 7;  // radau5.f's NIT
// IntegratorOptions::radau5_patient_newton: the iteration's limit, and the first iteration whose
// contraction is judged.
constexpr int kPatientMaxNewton = 10;
constexpr int kPatientFirstJudged = 4;
constexpr double kSafety = 0.9;
constexpr double kQuotientMin = 1.0 / 8.0;  // h_new <= 8 h
constexpr double kQuotientMax = 5.0;        // h_new >= 0.2 h
constexpr double kMinErrorAccepted = 1e-2;
// THET (IntegratorOptions::radau5_jacobian_reuse): J is kept for the next step when Newton
// contracted this well. radau5.f's default is 0.001 "for small systems"; here a Jacobian costs
// n_feedback evaluations (10 on the N = 2 crane) against 3 per Newton iteration, and the default
// 0.01 measured fastest on held_n2, mu_tip_3_4 and the flexible sliding-mode runs
// (docs/performance.md, eleventh session).
constexpr double kFreezeLow = 1.0;   // QUOT1, QUOT2: keep h (and E1, E2) when h_new / h is
constexpr double kFreezeHigh = 1.2;  // in [QUOT1, QUOT2]
constexpr double kDivergence = 0.99;
constexpr double kSameStep = 1e-12;  // relative: E1 and E2 of a step this close are reused
constexpr double kNewtonFailureShrink = 0.5;
constexpr double kFirstRejectionShrink = 0.1;
// The error estimate is of order 3 (local error h^4): the first step's guess is made for that.
constexpr int kEstimateOrder = 4;

// The last step's collocation polynomial minus x0 at t0 + cq h_last, from its coefficients a
// (radau5.f's CONT).
inline double extrapolated(double cq, double a1, double a2, double a3) {
  return cq * (a1 + (cq - (tab::kC2 - 1.0)) * (a2 + (cq - (tab::kC1 - 1.0)) * a3));
}

// The Newton iteration's vector work, as free functions of restrict-qualified arrays: through the
// members, the six (nine) arrays would need more run-time overlap checks than GCC versions a loop
// for, and the loops would stay scalar.

// The starting values Z at the nodes cq (in units of h_last) from the polynomial's coefficients
// a, and W = T^-1 Z.
void extrapolate_stages(Eigen::Index n, const double (&cq)[3], const double* __restrict a1,
                        const double* __restrict a2, const double* __restrict a3,
                        double* __restrict z1, double* __restrict z2, double* __restrict z3,
                        double* __restrict w1, double* __restrict w2, double* __restrict w3) {
  for (Eigen::Index i = 0; i < n; ++i) {
    const double y1 = extrapolated(cq[0], a1[i], a2[i], a3[i]);
    const double y2 = extrapolated(cq[1], a1[i], a2[i], a3[i]);
    const double y3 = extrapolated(cq[2], a1[i], a2[i], a3[i]);
    z1[i] = y1;
    z2[i] = y2;
    z3[i] = y3;
    w1[i] = tab::kTi[0][0] * y1 + tab::kTi[0][1] * y2 + tab::kTi[0][2] * y3;
    w2[i] = tab::kTi[1][0] * y1 + tab::kTi[1][1] * y2 + tab::kTi[1][2] * y3;
    w3[i] = tab::kTi[2][0] * y1 + tab::kTi[2][1] * y2 + tab::kTi[2][2] * y3;
  }
}

// y <- y - x a over m entries.
void subtract_scaled(int m, double a, const double* __restrict x, double* __restrict y) {
  for (int i = 0; i < m; ++i) y[i] -= x[i] * a;
}

// f_k <- (T^-1 F)_k - (Lambda / h) W over the n components.
void transform_rates(Eigen::Index n, double gamma_h, double alpha_h, double beta_h,
                     double* __restrict f1, double* __restrict f2, double* __restrict f3,
                     const double* __restrict w1, const double* __restrict w2,
                     const double* __restrict w3) {
  for (Eigen::Index i = 0; i < n; ++i) {
    const double a1 = f1[i], a2 = f2[i], a3 = f3[i];
    const double b1 = tab::kTi[0][0] * a1 + tab::kTi[0][1] * a2 + tab::kTi[0][2] * a3;
    const double b2 = tab::kTi[1][0] * a1 + tab::kTi[1][1] * a2 + tab::kTi[1][2] * a3;
    const double b3 = tab::kTi[2][0] * a1 + tab::kTi[2][1] * a2 + tab::kTi[2][2] * a3;
    f1[i] = b1 - gamma_h * w1[i];
    f2[i] = b2 - alpha_h * w2[i] + beta_h * w3[i];
    f3[i] = b3 - beta_h * w2[i] - alpha_h * w3[i];
  }
}

// W += the corrections dW (in f), and Z = T W.
void apply_corrections(Eigen::Index n, const double* __restrict f1, const double* __restrict f2,
                       const double* __restrict f3, double* __restrict w1, double* __restrict w2,
                       double* __restrict w3, double* __restrict z1, double* __restrict z2,
                       double* __restrict z3) {
  for (Eigen::Index i = 0; i < n; ++i) {
    const double v1 = w1[i] + f1[i], v2 = w2[i] + f2[i], v3 = w3[i] + f3[i];
    w1[i] = v1;
    w2[i] = v2;
    w3[i] = v3;
    z1[i] = tab::kT[0][0] * v1 + tab::kT[0][1] * v2 + tab::kT[0][2] * v3;
    z2[i] = tab::kT[1][0] * v1 + tab::kT[1][1] * v2 + tab::kT[1][2] * v3;
    z3[i] = tab::kT[2][0] * v1 + v2;
  }
}

}  // namespace

Radau5Integrator::Radau5Integrator(const IntegratorOptions& options) : options_(options) {
  rtol_ = 0.1 * std::pow(options_.rtol, 2.0 / 3.0);
  atol_ = rtol_ * (options_.atol / options_.rtol);
  newton_tolerance_ = std::max(10.0 * kEpsilon / rtol_, std::min(0.03, std::sqrt(rtol_)));
  max_newton_ = options_.radau5_patient_newton ? kPatientMaxNewton : kMaxNewton;
  first_judged_ = options_.radau5_patient_newton ? kPatientFirstJudged : 2;
}

void Radau5Integrator::initialize(OdeSystem& system, double t0, const Eigen::VectorXd& x0) {
  integrator_checks::require_dimension(name(), system, x0);
  system_ = &system;
  const int n = static_cast<int>(x0.size());
  jacobian_.initialize(system, n);
  const int nf = jacobian_.feedback_count();
  for (Eigen::VectorXd* v : {&x_, &f0_, &stage_, &scratch_, &estimate_, &inverse_scale_}) {
    v->setZero(n);
  }
  for (int k = 0; k < 3; ++k) {
    z_[k].setZero(n);
    w_[k].setZero(n);
    f_[k].setZero(n);
    cont_[k].setZero(n);
  }
  // The kinematic rows (OdeSystem::second_order_count) are eliminated when they are the first
  // 2 d feedback states, q and v.
  second_order_ = system.second_order_count();
  const std::vector<int>& feedback = jacobian_.feedback();
  bool leading = second_order_ > 0 && 2 * second_order_ <= nf;
  for (int a = 0; leading && a < 2 * second_order_; ++a) leading = feedback[a] == a;
  if (!leading) second_order_ = 0;
  const int m = nf - second_order_;
  e1_.setZero(m, m);
  e2_.setZero(m, m);
  clean_block_ = m;
  lu1_ = DenseLu(m);
  lu2_ = ComplexDenseLu(m);
  coupling_.setZero(m, second_order_);
  block_real_.setZero(nf);
  reduced_real_.setZero(m);
  reduced_split_.setZero(2 * m);
  mask_ = integrator_checks::error_mask(system, n, options_);
  stats_ = {};
  steps_since_initialize_ = 0;
  h_ = 0.0;
  restart(t0, x0);
}

void Radau5Integrator::reinitialize(double t, const Eigen::VectorXd& x) {
  integrator_checks::require_initialized(name(), system_ != nullptr);
  integrator_checks::require_dimension(name(), *system_, x);
  restart(t, x);  // keeps h_ as the hint, as dopri5
}

void Radau5Integrator::restart(double t, const Eigen::VectorXd& x) {
  t_ = t;
  t_previous_ = t;
  x_ = x;
  system_->derivatives(t_, x_, f0_);
  ++stats_.rhs_evaluations;
  start_finite_ = x_.allFinite() && f0_.allFinite();
  has_step_ = false;
  jacobian_current_ = false;
  jacobian_fresh_ = false;
  h_factored_ = 0.0;
  h_accepted_ = 0.0;
  faccon_ = 1.0;
  theta_ = 0.0;
  rejected_ = false;
  h_middle_rates_ = 0.0;
}

void Radau5Integrator::build_jacobian(double h) {
  bool built = false;
  if (has_step_) {
    // At the middle node, on the last step's polynomial, and f there: one evaluation more, which
    // the Newton iteration's first evaluation at that node then reuses (the same point, computed
    // as newton() computes it).
    const double cq = tab::kC2 * (h / h_last_);
    for (Eigen::Index i = 0; i < x_.size(); ++i)
      stage_(i) = x_(i) + extrapolated(cq, cont_[0](i), cont_[1](i), cont_[2](i));
    const double t_mid = t_ + tab::kC2 * h;
    system_->derivatives(t_mid, stage_, estimate_);
    ++stats_.rhs_evaluations;
    // Where the prediction leaves f's domain (a non-finite rate), J is taken at the start.
    if (estimate_.allFinite()) {
      stats_.rhs_evaluations += jacobian_.build(*system_, t_mid, stage_, estimate_, scratch_);
      built = true;
      h_middle_rates_ = h;
    }
  }
  if (!built) stats_.rhs_evaluations += jacobian_.build(*system_, t_, x_, f0_, scratch_);
  gather_coupling();
  ++stats_.jacobian_evaluations;
  jacobian_current_ = true;
  jacobian_fresh_ = true;
  h_factored_ = 0.0;
}

// With d kinematic rows, -J = [[0, -I, 0], [M_vq, M_vv, M_vz], [M_zq, M_zv, M_zz]] (M = -J over the
// feedback states q, v, z), and (s I - J) x = r is, with x_q = (r_q + x_v) / s (radau5.f's M1
// form),
//   [[s I + M_vv + M_vq / s, M_vz], [M_zv + M_zq / s, s I + M_zz]] [x_v; x_z]
//     = [r_v - M_vq r_q / s; r_z - M_zq r_q / s],
// a system of size n_feedback - d, whose trailing block is still diagonal where M_zz = 0 (the
// adaptive parameters). With d = 0 it is s I - J itself. (Solving for x_q instead and recovering
// x_v = s x_q - r_q would lose accuracy like 1 / h.)
template <typename Matrix, typename Scalar>
void Radau5Integrator::reduced_matrix(Scalar s, Matrix& e, int skip) const {
  const Eigen::MatrixXd& minus_j = jacobian_.minus_jff();
  const int d = second_order_;
  const int m = static_cast<int>(e.rows());
  const int first = m - skip;  // e's trailing skip x skip block holds zeros off its diagonal
  for (int j = 0; j < m; ++j) {
    auto* column = e.col(j).data();
    const double* source = minus_j.col(j + d).data() + d;
    const int rows = j < first ? m : first;
    for (int i = 0; i < rows; ++i) column[i] = source[i];
    if (j >= first) column[j] = source[j];
  }
  if (d > 0) {
    const Scalar inverse = Scalar(1) / s;
    for (int j = 0; j < d; ++j)
      for (int i = 0; i < m; ++i) e(i, j) += inverse * coupling_(i, j);
  }
  for (int j = 0; j < m; ++j) e(j, j) += s;
}

bool Radau5Integrator::factor(double h) {
  fac1_ = tab::kGamma / h;
  alpha_h_ = tab::kAlpha / h;
  beta_h_ = tab::kBeta / h;
  // Where this J's structural block is inside the one e1 and e2 hold zeros in already, those
  // zeros are not written again.
  const int skip = std::min(structural_block_, clean_block_);
  reduced_matrix(fac1_, e1_, skip);
  reduced_matrix(std::complex<double>(alpha_h_, beta_h_), e2_, skip);
  clean_block_ = structural_block_;
  const bool regular =
      lu1_.factor(e1_, structural_block_) < 0 && lu2_.factor(e2_, structural_block_) < 0;
  h_factored_ = regular ? h : 0.0;
  return regular;
}

void Radau5Integrator::gather_coupling() {
  const Eigen::MatrixXd& minus_j = jacobian_.minus_jff();
  const int d = second_order_;
  const int m = static_cast<int>(coupling_.rows());
  for (int j = 0; j < d; ++j)
    for (int i = 0; i < m; ++i) coupling_(i, j) = minus_j(i + d, j);
  // The trailing block of reduced_matrix(s) that is zero off its diagonal for every s: where
  // minus_j is, and in the first d columns the coupling too.
  const auto zero = [&](int i, int j) {
    return minus_j(i + d, j + d) == 0.0 && (j >= d || coupling_(i, j) == 0.0);
  };
  structural_block_ = 0;
  for (bool clear = true; clear && structural_block_ < m;) {
    const int j = m - structural_block_ - 1;
    for (int i = j + 1; i < m && clear; ++i) clear = zero(i, j) && zero(j, i);
    if (clear) ++structural_block_;
  }
}

template <typename F>
void Radau5Integrator::each_reduced(F&& f) const {
  const int d = second_order_;
  for (const DifferenceJacobian::Run& run : jacobian_.feedback_runs())
    for (int e = std::max(0, d - run.first); e < run.length; ++e)
      f(run.first + e - d, run.state + e);
}

// The vectors are read and written through pointers taken once: through Eigen's operator() in
// these loops the compiler reloaded each vector's data pointer at every entry.
void Radau5Integrator::solve_real(Eigen::VectorXd& r, bool couple_quadratures) {
  double* const x = r.data();
  double* const y = reduced_real_.data();
  const int d = second_order_;
  const int m = static_cast<int>(reduced_real_.size());
  each_reduced([&](int i, int state) { y[i] = x[state]; });
  const double inverse = d > 0 ? 1.0 / fac1_ : 0.0;
  for (int j = 0; j < d; ++j) subtract_scaled(m, inverse * x[j], coupling_.col(j).data(), y);
  lu1_.solve_in_place(reduced_real_);
  for (int j = 0; j < d; ++j) x[j] = inverse * (x[j] + y[j]);
  each_reduced([&](int i, int state) { x[state] = y[i]; });
  // Quadrature rows: fac1 k_q - J_qF k_F = r_q (without J_qF: k_q = r_q / fac1).
  if (couple_quadratures) {
    const std::vector<int>& feedback = jacobian_.feedback();
    for (int a = 0; a < jacobian_.feedback_count(); ++a) block_real_(a) = r(feedback[a]);
  }
  for (int q = 0; q < jacobian_.quadrature_count(); ++q) {
    const int i = jacobian_.quadrature()[q];
    const double coupling = couple_quadratures ? jacobian_.jqf().row(q).dot(block_real_) : 0.0;
    r(i) = (r(i) + coupling) / fac1_;
  }
}

void Radau5Integrator::solve_complex(Eigen::VectorXd& re, Eigen::VectorXd& im,
                                     bool couple_quadratures) {
  // As solve_real, with (alpha + i beta) / h for fac1, on the real and imaginary parts apart (the
  // coupling is real): the numbers of the same solve on complex vectors.
  using Complex = std::complex<double>;
  double* const xr = re.data();
  double* const xi = im.data();
  const int d = second_order_;
  const int m = static_cast<int>(reduced_real_.size());
  double* const yr = reduced_split_.data();
  double* const yi = yr + m;
  each_reduced([&](int i, int state) {
    yr[i] = xr[state];
    yi[i] = xi[state];
  });
  const Complex inverse = d > 0 ? Complex(1) / Complex(alpha_h_, beta_h_) : Complex(0);
  for (int j = 0; j < d; ++j) {
    const Complex a = inverse * Complex(xr[j], xi[j]);
    subtract_scaled(m, a.real(), coupling_.col(j).data(), yr);
    subtract_scaled(m, a.imag(), coupling_.col(j).data(), yi);
  }
  lu2_.solve_in_place(yr, yi);
  for (int j = 0; j < d; ++j) {
    const Complex v = inverse * (Complex(xr[j], xi[j]) + Complex(yr[j], yi[j]));
    xr[j] = v.real();
    xi[j] = v.imag();
  }
  each_reduced([&](int i, int state) {
    xr[state] = yr[i];
    xi[state] = yi[i];
  });
  // Quadrature rows: (alpha + i beta) / h k_q - J_qF k_F = r_q (without J_qF: k_q = r_q / ((alpha
  // + i beta) / h)), divided out in real arithmetic.
  const std::vector<int>& feedback = jacobian_.feedback();
  const int nf = jacobian_.feedback_count();
  const double norm = alpha_h_ * alpha_h_ + beta_h_ * beta_h_;
  for (int q = 0; q < jacobian_.quadrature_count(); ++q) {
    const int i = jacobian_.quadrature()[q];
    double a = re(i), b = im(i);
    if (couple_quadratures) {
      const auto row = jacobian_.jqf().row(q);
      for (int c = 0; c < nf; ++c) {
        a += row(c) * re(feedback[c]);
        b += row(c) * im(feedback[c]);
      }
    }
    re(i) = (a * alpha_h_ + b * beta_h_) / norm;
    im(i) = (b * alpha_h_ - a * beta_h_) / norm;
  }
}

double Radau5Integrator::scaled_rms(const Eigen::VectorXd& v) const {
  return std::sqrt((v.array() * inverse_scale_.array()).square().sum() / mask_.count);
}

Radau5Integrator::Newton Radau5Integrator::newton(double h, double t_new, double& h_retry) {
  const Eigen::Index n = x_.size();
  if (has_step_) {
    // Starting values: the last step's collocation polynomial, extrapolated (radau5.f).
    const double c3q = h / h_last_;
    const double cq[3] = {tab::kC1 * c3q, tab::kC2 * c3q, c3q};
    extrapolate_stages(n, cq, cont_[0].data(), cont_[1].data(), cont_[2].data(), z_[0].data(),
                       z_[1].data(), z_[2].data(), w_[0].data(), w_[1].data(), w_[2].data());
  } else {
    for (int k = 0; k < 3; ++k) {
      z_[k].setZero();
      w_[k].setZero();
    }
  }

  faccon_ = std::pow(std::max(faccon_, kEpsilon), 0.8);
  theta_ = options_.radau5_jacobian_reuse;
  double dyno_old = 0.0, thq_old = 0.0;
  // The collocation equations for this h (the factorisations may be of an h within round-off).
  const double gamma_h = tab::kGamma / h, alpha_h = tab::kAlpha / h, beta_h = tab::kBeta / h;
  // The last node is t_new itself: t_ + h can round past t_stop.
  const double times[3] = {t_ + tab::kC1 * h, t_ + tab::kC2 * h, t_new};
  for (newton_iterations_ = 0;;) {
    if (newton_iterations_ >= max_newton_) return Newton::kFailed;
    for (int k = 0; k < 3; ++k) {
      if (k == 1 && newton_iterations_ == 0 && has_step_ && h == h_middle_rates_) {
        f_[1] = estimate_;  // J's rates at this very point (build_jacobian)
        continue;
      }
      stage_ = x_ + z_[k];
      system_->derivatives(times[k], stage_, f_[k]);
      ++stats_.rhs_evaluations;
    }
    h_middle_rates_ = 0.0;
    // T^-1 F - (Lambda / h) W, in place of F.
    transform_rates(n, gamma_h, alpha_h, beta_h, f_[0].data(), f_[1].data(), f_[2].data(),
                    w_[0].data(), w_[1].data(), w_[2].data());
    solve_real(f_[0], options_.quadrature_error_control);
    solve_complex(f_[1], f_[2], options_.quadrature_error_control);
    ++newton_iterations_;
    double sum = 0.0;
    for (int k = 0; k < 3; ++k) sum += (f_[k].array() * inverse_scale_.array()).square().sum();
    const double dyno = std::sqrt(sum / (3.0 * mask_.count));
    if (!std::isfinite(dyno)) return Newton::kNonFinite;
    if (newton_iterations_ > 1 && newton_iterations_ < max_newton_) {
      const double thq = dyno / dyno_old;
      // radau5.f: the geometric mean of the last two ratios. Patient: the larger of them, so that
      // one sudden drop after a transient does not pass for convergence.
      theta_ = newton_iterations_ == 2            ? thq
               : options_.radau5_patient_newton ? std::max(thq, thq_old)
                                                : std::sqrt(thq * thq_old);
      thq_old = thq;
      if (newton_iterations_ < first_judged_) {
        // Patient: the first iterations need not contract yet. No verdict, and no convergence
        // claimed while theta is that large.
        faccon_ = theta_ < kDivergence ? theta_ / (1.0 - theta_) : 1.0 / kEpsilon;
      } else {
        if (!(theta_ < kDivergence)) return Newton::kFailed;
        faccon_ = theta_ / (1.0 - theta_);
        const int left = max_newton_ - 1 - newton_iterations_;
        const double predicted = faccon_ * dyno * std::pow(theta_, left) / newton_tolerance_;
        if (predicted >= 1.0) {
          const double q = std::clamp(predicted, 1e-4, 20.0);
          h_retry = 0.8 * std::pow(q, -1.0 / (4.0 + left)) * h;
          return Newton::kSlow;
        }
      }
    }
    dyno_old = std::max(dyno, kEpsilon);
    apply_corrections(n, f_[0].data(), f_[1].data(), f_[2].data(), w_[0].data(), w_[1].data(),
                      w_[2].data(), z_[0].data(), z_[1].data(), z_[2].data());
    if (faccon_ * dyno <= newton_tolerance_) return Newton::kConverged;
  }
}

double Radau5Integrator::error_estimate(double h) {
  h_middle_rates_ = 0.0;  // estimate_ is overwritten below
  const double d1 = tab::kD1 / h, d2 = tab::kD2 / h, d3 = tab::kD3 / h;
  // scratch_ = (d1 Z1 + d2 Z2 + d3 Z3) / h, estimate_ = E1^-1 (f0 + scratch_). The quadrature rows
  // are coupled through J_qF only where the norm reads them: out of it, nothing does (no rate
  // depends on a quadrature, so not the filter's evaluation below either).
  const bool couple = options_.quadrature_error_control;
  scratch_ = d1 * z_[0] + d2 * z_[1] + d3 * z_[2];
  estimate_ = f0_ + scratch_;
  solve_real(estimate_, couple);
  double error = scaled_rms(estimate_);
  if (error >= 1.0 && (!has_step_ || rejected_)) {
    // radau5.f: on a first or rejected step, filter once more, through f at x0 + estimate.
    stage_ = x_ + estimate_;
    system_->derivatives(t_, stage_, f_[0]);
    ++stats_.rhs_evaluations;
    estimate_ = f_[0] + scratch_;
    solve_real(estimate_, couple);
    error = scaled_rms(estimate_);
  }
  return std::isfinite(error) ? std::max(error, 1e-10) : std::numeric_limits<double>::quiet_NaN();
}

StepStatus Radau5Integrator::step(double t_stop) {
  if (const auto done = integrator_checks::before_step(name(), system_ != nullptr, t_stop, t_,
                                                       steps_since_initialize_, options_.max_steps,
                                                       start_finite_)) {
    return *done;
  }

  if (h_ == 0.0) {
    h_ = options_.initial_step > 0.0
             ? options_.initial_step
             : integrator_checks::initial_step(*system_, t_, x_, f0_, t_stop, options_, mask_,
                                               kEstimateOrder, stage_, scratch_,
                                               stats_.rhs_evaluations);
  }
  const double h_floor = options_.min_step * (std::abs(t_) + 1.0);
  h_ = std::max(h_, h_floor);
  inverse_scale_ = mask_.weight / (atol_ + rtol_ * x_.array().abs());

  // A rejection: the next attempt's step, and a fresh Jacobian (for that step) unless this one
  // was computed for this step (radau5.f).
  const auto retry = [&](double h_retry) {
    const bool collapsed = integrator_checks::reject(h_retry, h_floor, stats_, rejected_, h_);
    if (!jacobian_fresh_) jacobian_current_ = false;
    return collapsed;
  };
  for (;;) {
    if (options_.max_step > 0.0) h_ = std::min(h_, options_.max_step);
    const auto [t_new, landing] = integrator_checks::step_target(t_, h_, t_stop, options_.max_step);
    const double h = t_new - t_;
    if (!jacobian_current_) build_jacobian(h);

    // A step kept at the same size (below) lands within round-off of it: t_ + h_ - t_ != h_.
    const bool factored = std::abs(h - h_factored_) <= kSameStep * h;
    if (!factored && !factor(h)) {
      if (retry(integrator_checks::kNonFiniteShrink * h)) return StepStatus::kNonFinite;
      continue;
    }
    double h_retry = 0.0;
    const Newton outcome = newton(h, t_new, h_retry);
    if (outcome == Newton::kNonFinite) {
      if (retry(integrator_checks::kNonFiniteShrink * h)) return StepStatus::kNonFinite;
      continue;
    }
    if (outcome != Newton::kConverged) {
      if (outcome == Newton::kFailed) h_retry = kNewtonFailureShrink * h;
      if (retry(h_retry)) return StepStatus::kStepSizeCollapse;
      continue;
    }
    const double error = error_estimate(h);
    if (!std::isfinite(error)) {
      if (retry(integrator_checks::kNonFiniteShrink * h)) return StepStatus::kNonFinite;
      continue;
    }
    const double fac =
        std::min(kSafety, kSafety * (1 + 2 * max_newton_) / (newton_iterations_ + 2 * max_newton_));
    double quotient = std::clamp(std::pow(error, 0.25) / fac, kQuotientMin, kQuotientMax);
    if (error >= 1.0) {
      const double h_next = steps_since_initialize_ == 0 ? kFirstRejectionShrink * h : h / quotient;
      if (retry(h_next)) return StepStatus::kStepSizeCollapse;
      continue;
    }

    // Accepted. Gustafsson's predictive controller (radau5.f, PRED).
    if (h_accepted_ > 0.0) {
      const double gustafsson =
          std::clamp((h_accepted_ / h) * std::pow(error * error / error_accepted_, 0.25) / kSafety,
                     kQuotientMin, kQuotientMax);
      quotient = std::max(quotient, gustafsson);
    }
    h_accepted_ = h;
    error_accepted_ = std::max(kMinErrorAccepted, error);
    double h_next = h / quotient;

    // The collocation polynomial (radau5.f's CONT), then the new point.
    const double c1 = tab::kC1, c2 = tab::kC2;
    for (Eigen::Index i = 0; i < x_.size(); ++i) {
      const double z1 = z_[0](i), z2 = z_[1](i), z3 = z_[2](i);
      cont_[0](i) = (z2 - z3) / (c2 - 1.0);
      const double ak = (z1 - z2) / (c1 - c2);
      const double acont3 = (ak - z1 / c1) / c2;
      cont_[1](i) = (ak - cont_[0](i)) / (c1 - 1.0);
      cont_[2](i) = cont_[1](i) - acont3;
    }
    x_ += z_[2];
    t_previous_ = t_;
    t_ = t_new;
    h_last_ = h;
    system_->derivatives(t_, x_, f0_);
    ++stats_.rhs_evaluations;

    if (rejected_) h_next = std::min(h_next, h);
    rejected_ = false;
    // Reuse (radau5.f): J while Newton contracted fast, and then the step size (so E1 and E2)
    // while the controller would change it by a factor in [1, 1.2] only.
    jacobian_fresh_ = false;
    if (theta_ <= options_.radau5_jacobian_reuse) {
      const double ratio = h_next / h;
      if (ratio >= kFreezeLow && ratio <= kFreezeHigh) h_next = h;
    } else {
      jacobian_current_ = false;
    }
    if (landing) h_next = std::max(h_next, h_);
    h_ = h_next;
    has_step_ = true;
    ++stats_.steps;
    ++steps_since_initialize_;
    // The end slope may be non-finite although x_ is: the next step reports it.
    start_finite_ = f0_.allFinite();
    return StepStatus::kOk;
  }
}

void Radau5Integrator::interpolate(double t, Eigen::Ref<Eigen::VectorXd> x) const {
  assert(x.size() == x_.size());
  if (integrator_checks::interpolate_without_step(t, t_previous_, t_, has_step_, x_, x)) return;
  // radau5.f's CONTR5: s in [-1, 0] from the step's end.
  const double s = (t - t_) / h_last_;
  const double c1m1 = tab::kC1 - 1.0, c2m1 = tab::kC2 - 1.0;
  x = x_ + s * (cont_[0] + (s - c2m1) * (cont_[1] + (s - c1m1) * cont_[2]));
}

}  // namespace cranelab

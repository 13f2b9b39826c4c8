#include "difference_jacobian.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace cranelab {

double DifferenceJacobian::increment(double v) {
  return std::sqrt(std::numeric_limits<double>::epsilon() * std::max(1e-5, std::abs(v)));
}

void DifferenceJacobian::initialize(const OdeSystem& system, int n) {
  feedback_.clear();
  quadrature_.clear();
  for (int i = 0; i < n; ++i) (system.is_quadrature(i) ? quadrature_ : feedback_).push_back(i);
  const int nf = feedback_count();
  runs_.clear();
  for (int a = 0; a < nf; ++a) {
    if (runs_.empty() || feedback_[a] != runs_.back().state + runs_.back().length)
      runs_.push_back({a, feedback_[a], 0});
    ++runs_.back().length;
  }
  jacobian_.setZero(n, nf);
  // The exact columns as feedback columns c (feedback_ is ascending): a contiguous run.
  const OdeSystem::ColumnRange range = system.exact_jacobian_columns();
  exact_first_ = 0;
  exact_count_ = 0;
  if (range.count > 0) {
    const auto first = std::find(feedback_.begin(), feedback_.end(), range.first);
    const auto c = static_cast<int>(first - feedback_.begin());
    const bool contiguous = first != feedback_.end() && c + range.count <= nf &&
                            feedback_[c + range.count - 1] == range.first + range.count - 1;
    if (contiguous) {
      exact_first_ = c;
      exact_count_ = range.count;
    }
  }
  minus_jff_.setZero(nf, nf);
  jqf_.setZero(quadrature_count(), nf);
}

long DifferenceJacobian::build(OdeSystem& system, double t, Eigen::VectorXd& x,
                               const Eigen::VectorXd& f, Eigen::VectorXd& scratch) {
  // Where the system declines, the columns it may have written are differenced over below.
  const int n_exact = exact_count_;
  const bool exact =
      n_exact > 0 && system.jacobian_columns(t, x, f, jacobian_.middleCols(exact_first_, n_exact));
  long differenced = 0;
  const int nf = feedback_count();
  for (int c = 0; c < nf; ++c) {
    if (exact && c >= exact_first_ && c < exact_first_ + n_exact) continue;
    ++differenced;
    const int j = feedback_[c];
    const double saved = x(j);
    const double delta = increment(saved);
    x(j) = saved + delta;
    system.derivatives(t, x, scratch);
    x(j) = saved;
    jacobian_.col(c) = (scratch - f) / delta;
  }
  for (int b = 0; b < nf; ++b) {
    const double* column = jacobian_.col(b).data();
    double* out = minus_jff_.col(b).data();
    for (const Run& r : runs_)
      for (int i = 0; i < r.length; ++i) out[r.first + i] = -column[r.state + i];
  }
  for (int q = 0; q < quadrature_count(); ++q) jqf_.row(q) = jacobian_.row(quadrature_[q]);
  return differenced;
}

}  // namespace cranelab

#include "closed_loop_system.h"

#include <algorithm>
#include <cmath>

namespace cranelab::detail {

OdeSystem::ColumnRange CraneOde::exact_jacobian_columns() const {
  if (source_.kind() != InputSource::Kind::kContinuous) return {};
  return {source_.z_offset(), source_.controller_states()};
}

bool CraneOde::jacobian_columns(double t, const Eigen::Ref<const VectorXd>& x,
                                const Eigen::Ref<const VectorXd>& f,
                                Eigen::Ref<Eigen::MatrixXd> columns) {
  const int d = model_.dof();
  const auto q = x.head(d);
  const auto qd = x.segment(d, d);
  const double ti = clock_.input_time(t);
  const Eigen::Vector2d u = source_.evaluate(ti, x, zdot_scratch_, out_);  // applied (limited)
  if (!source_.input_state_slope(ti, x, out_.u, du_dz_)) return false;
  for (int j = 0; j < 2; ++j) {
    const double delta = 1.0 + std::abs(u(j));
    Eigen::Vector2d probe = u;
    probe(j) += delta;
    model_.forward_dynamics(q, qd, probe, qddot_scratch_, ws_);
    g_.col(j) = (qddot_scratch_ - f.segment(d, d)) / delta;
  }
  // Column by column (at these sizes Eigen's expression set-up would cost more than the
  // arithmetic): the qddot rows G du/dz, W_in's, f^2's and tau^2's; every other row 0.
  const int k = 2 * d + 2 + source_.controller_states();
  for (Eigen::Index c = 0; c < columns.cols(); ++c) {
    double* col = columns.col(c).data();
    std::fill(col, col + columns.rows(), 0.0);
    const double du0 = du_dz_(0, c), du1 = du_dz_(1, c);
    for (int i = 0; i < d; ++i) col[d + i] = g_(i, 0) * du0 + g_(i, 1) * du1;
    col[2 * d] = qd(0) * du0 + qd(1) * du1;
    col[k + 1] = 2.0 * u(0) * du0;
    col[k + 2] = 2.0 * u(1) * du1;
  }
  return true;
}

int CraneOde::dimension() const {
  return model_.state_size() + 2 +
         (source_.kind() == InputSource::Kind::kContinuous ? source_.controller_states() + 3 : 0);
}

bool CraneOde::is_quadrature(int i) const {
  const int d = model_.dof();
  if (i == 2 * d || i == 2 * d + 1) return true;
  if (source_.kind() != InputSource::Kind::kContinuous) return false;
  return i >= 2 * d + 2 + source_.controller_states();
}

void CraneOde::derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                           Eigen::Ref<VectorXd> xdot) {
  const int d = model_.dof();
  const auto q = x.head(d);
  const auto qd = x.segment(d, d);
  const double ti = clock_.input_time(t);
  const bool continuous = source_.kind() == InputSource::Kind::kContinuous;
  const int nz = source_.controller_states();
  const Eigen::Vector2d u = continuous
                                ? source_.evaluate(ti, x, xdot.segment(2 * d + 2, nz), out_)
                                : source_.evaluate(ti, x, zdot_scratch_, out_);
  model_.forward_dynamics(q, qd, u, xdot.segment(d, d), ws_);  // qddot, in place
  xdot.head(d) = qd;
  xdot(2 * d) = model_.input_power(qd, u);
  xdot(2 * d + 1) = model_.dissipation_power(qd);
  if (continuous) {
    const int k = 2 * d + 2 + nz;
    xdot(k) = out_.passive_output.dot(out_.passive_input);
    xdot(k + 1) = u(0) * u(0);
    xdot(k + 2) = u(1) * u(1);
  }
}

}  // namespace cranelab::detail

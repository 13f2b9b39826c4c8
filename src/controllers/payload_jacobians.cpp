#include "cranelab/controllers/payload_jacobians.h"

#include <cassert>
#include <cmath>

#include "cranelab/ritz_basis.h"
#include "rigid_jacobian_trig.h"

namespace cranelab {

Eigen::Matrix2d rigid_jacobian(double winch_radius, double theta) {
  return detail::jacobian_from_trig(winch_radius, std::sin(theta), std::cos(theta));
}

Eigen::Matrix2d rigid_jacobian_rate(double winch_radius, double theta, double theta_dot) {
  return detail::jacobian_rate_from_trig(winch_radius, std::sin(theta), std::cos(theta), theta_dot);
}

Eigen::Matrix2d rigid_jacobian_inverse(double winch_radius, double theta) {
  return detail::jacobian_inverse_from_trig(winch_radius, theta, std::cos(theta));
}

PayloadJacobians::PayloadJacobians(const CraneParams& params)
    : radius_(params.winch_radius), length_(params.nominal_length) {
  params.validate();
  psi_tip_ = RitzBasis(params.modes, params.basis).psi_tip();
}

double PayloadJacobians::tip_stretch(const VectorRef& q) const {
  assert(q.size() == 3 + modes());
  return modes() == 0 ? 0.0 : psi_tip_.dot(q.tail(modes()));
}

// The payload's sway lever arm r phi - (L + Psi_l q_e) = -P_l, scaled: mu (...) in the consistent
// form, r phi - mu (L + Psi_l q_e) = mu (r phi / mu - ...) in the printed one.
double PayloadJacobians::sway_arm(const VectorRef& q, double mu, FlexJacobianForm form) const {
  const double stretch = tip_stretch(q);
  return form == FlexJacobianForm::kConsistent ? mu * (radius_ * q(1) - length_ - stretch)
                                               : radius_ * q(1) - mu * (length_ + stretch);
}

void PayloadJacobians::scaled_flex(const VectorRef& q, double mu, FlexJacobianForm form,
                                   FlexJacobian& out) const {
  assert(q.size() == 3 + modes());
  const int n = modes();
  const double s = std::sin(q(2)), c = std::cos(q(2));
  const double arm = sway_arm(q, mu, form);
  out.resize(2, 1 + n);
  out(0, 0) = c * arm;
  out(1, 0) = s * arm;
  out.block(0, 1, 1, n) = -mu * s * psi_tip_;
  out.block(1, 1, 1, n) = mu * c * psi_tip_;
}

void PayloadJacobians::scaled_flex_rate(const VectorRef& q, const VectorRef& qdot, double mu,
                                        FlexJacobianForm form, FlexJacobian& out) const {
  assert(q.size() == 3 + modes() && qdot.size() == q.size());
  const int n = modes();
  const double s = std::sin(q(2)), c = std::cos(q(2)), thd = qdot(2);
  const double stretch_dot = n == 0 ? 0.0 : psi_tip_.dot(qdot.tail(n));
  const double arm = sway_arm(q, mu, form);
  const double arm_dot = form == FlexJacobianForm::kConsistent
                             ? mu * (radius_ * qdot(1) - stretch_dot)
                             : radius_ * qdot(1) - mu * stretch_dot;
  out.resize(2, 1 + n);
  out(0, 0) = -s * thd * arm + c * arm_dot;
  out(1, 0) = c * thd * arm + s * arm_dot;
  out.block(0, 1, 1, n) = -mu * c * thd * psi_tip_;
  out.block(1, 1, 1, n) = -mu * s * thd * psi_tip_;
}

Eigen::Vector2d PayloadJacobians::mu_tip_rate(const VectorRef& q, const VectorRef& qdot, double mu,
                                              FlexJacobianForm form) const {
  assert(q.size() == 3 + modes() && qdot.size() == 3 + modes());
  // rigid(q) qdot_a + scaled_flex(q) [thetadot, q_e_dot] written out, with one sin and cos (the
  // product with the dynamic-width FlexJacobian is a call into Eigen's matrix-vector kernel).
  const int n = modes();
  const double s = std::sin(q(2)), c = std::cos(q(2));
  const double arm = sway_arm(q, mu, form);
  double tip_rate = 0.0;  // Psi_l q_e_dot
  for (int k = 0; k < n; ++k) tip_rate += psi_tip_(k) * qdot(3 + k);
  const double thd = qdot(2), phid = qdot(1);
  return {qdot(0) + radius_ * s * phid + c * arm * thd - mu * s * tip_rate,
          -radius_ * c * phid + s * arm * thd + mu * c * tip_rate};
}

}  // namespace cranelab

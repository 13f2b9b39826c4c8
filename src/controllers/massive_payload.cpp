#include "cranelab/controllers/massive_payload.h"

#include <cassert>
#include <cmath>

#include "cranelab/controllers/payload_jacobians.h"
#include "cranelab/ritz_basis.h"
#include "rigid_jacobian_trig.h"

namespace cranelab {

MassivePayload::MassivePayload(const CraneParams& design) {
  design.validate();
  m1_ = design.trolley_mass;
  m2_ = design.payload_mass;
  mw_ = design.winch_mass;
  jm_ = design.winch_inertia;
  r_ = design.winch_radius;
  length_ = design.nominal_length;
  g_ = design.gravity;
  mu_ = design.cable_mass_per_length();
  ea_ = design.cable_youngs_modulus * design.cable_area();
  const RitzBasis basis(design.modes, design.basis);
  lambda1_ = basis.lambda1();
  lambda2_ = basis.lambda2();
  lambda11_ = basis.lambda11();
  lambda33_ = basis.lambda33();
}

void MassivePayload::rigid_terms(const VectorRef& q, const VectorRef& qdot, RigidTerms& out) const {
  const int n = modes();
  assert(q.size() == 3 + n && qdot.size() == 3 + n);
  const double s = std::sin(q(2)), c = std::cos(q(2));
  out.theta = q(2);
  out.sin_theta = s;
  out.cos_theta = c;
  const double l = length_ - r_ * q(1);
  const double phid = qdot(1), thd = qdot(2);
  double l1q = 0.0, l2q = 0.0, q11q = 0.0, q33q = 0.0;
  if (n > 0) {
    const auto qe = q.tail(n);
    l1q = lambda1_.dot(qe);
    l2q = lambda2_.dot(qe);
    q11q = qe.dot(lambda11_.lazyProduct(qe));  // coefficient-wise: no matrix-vector kernel call
    q33q = qe.dot(lambda33_.lazyProduct(qe));
  }
  const double a1 = m2_ + mu_ * (l + l1q);  // from M12 = r s A_1
  const double a2 = m2_ + mu_ * (l + l2q);  // dM13/dphi = r c A_2, and the weight in G_r

  out.mass(0, 0) = m1_ + mw_ + m2_ + mu_ * length_;
  out.mass(0, 1) = out.mass(1, 0) = r_ * s * a1;
  out.mass(1, 1) = r_ * r_ * (0.5 * mw_ + m2_ + mu_ * (length_ + 2.0 * l1q + q11q / l)) + jm_;

  // dM/dphi = -r dM/dl; dM/dtheta. Entries: dM12/dphi = -r^2 mu s, dM12/dtheta = r c A_1,
  // dM13/dphi = r c A_2, dM22/dphi = r^3 mu q11q / l^2, dM22/dtheta = 0; M11 is constant.
  const double dm12_dphi = -r_ * r_ * mu_ * s, dm12_dth = r_ * c * a1;
  const double dm13_dphi = r_ * c * a2;
  const double dm22_dphi = r_ * r_ * r_ * mu_ * q11q / (l * l);
  out.mass_rate(0, 0) = 0.0;
  out.mass_rate(0, 1) = out.mass_rate(1, 0) = dm12_dphi * phid + dm12_dth * thd;
  out.mass_rate(1, 1) = dm22_dphi * phid;

  // Christoffel C_ij = sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qdot_k, k in {x_a, phi,
  // theta}, and C_r = -C (x_a is cyclic, so every d/dx_a vanishes).
  Eigen::Matrix2d christoffel;
  christoffel(0, 0) = 0.0;
  christoffel(0, 1) = dm12_dphi * phid + 0.5 * (dm12_dth + dm13_dphi) * thd;
  christoffel(1, 0) = 0.5 * (dm12_dth - dm13_dphi) * thd;
  christoffel(1, 1) = 0.5 * dm22_dphi * phid;
  out.coriolis = -christoffel;

  out.gravity(0) = 0.0;
  out.gravity(1) = -g_ * r_ * c * a2 - r_ * ea_ * q33q / (2.0 * l * l);
}

void MassivePayload::payload_terms(const RigidTerms& rigid, double theta, double theta_dot,
                                   PayloadTerms& out) const {
  // J_rigid, its inverse and its rate with one sin and cos, rigid_terms' at the same angle.
  const bool same = theta == rigid.theta;
  const double s = same ? rigid.sin_theta : std::sin(theta);
  const double c = same ? rigid.cos_theta : std::cos(theta);
  out.jacobian = detail::jacobian_from_trig(r_, s, c);
  out.jacobian_inverse = detail::jacobian_inverse_from_trig(r_, theta, c);
  const Eigen::Matrix2d& ji = out.jacobian_inverse;
  // d(J^-1)/dt = -J^-1 Jdot J^-1.
  out.jacobian_inverse_rate = -ji * detail::jacobian_rate_from_trig(r_, s, c, theta_dot) * ji;
  const Eigen::Matrix2d& dji = out.jacobian_inverse_rate;
  out.mass = ji.transpose() * rigid.mass * ji;
  out.mass_rate = dji.transpose() * rigid.mass * ji + ji.transpose() * rigid.mass_rate * ji +
                  ji.transpose() * rigid.mass * dji;
  out.coriolis = ji.transpose() * (rigid.coriolis * ji - rigid.mass * dji);
  out.gravity = ji.transpose() * rigid.gravity;
}

void MassivePayload::payload_terms(const VectorRef& q, const VectorRef& qdot,
                                   PayloadTerms& out) const {
  RigidTerms rigid;
  rigid_terms(q, qdot, rigid);
  payload_terms(rigid, q(2), qdot(2), out);
}

Eigen::Matrix2d MassivePayload::printed_payload_coriolis(const RigidTerms& rigid,
                                                         const PayloadTerms& p) {
  const Eigen::Matrix2d& ji = p.jacobian_inverse;
  return ji.transpose() * rigid.coriolis * ji - ji.transpose() * rigid.mass_rate * ji;
}

}  // namespace cranelab

// Private: J_rigid of (3.1), its rate and its inverse from sin and cos of theta already computed,
// for callers that need several of them at one angle (MassivePayload::payload_terms). The public
// rigid_jacobian, rigid_jacobian_rate and rigid_jacobian_inverse (payload_jacobians.h) are these
// with s = sin(theta), c = cos(theta).
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace cranelab::detail {

inline Eigen::Matrix2d jacobian_from_trig(double r, double s, double c) {
  Eigen::Matrix2d j;
  j << 1.0, r * s, 0.0, -r * c;
  return j;
}

inline Eigen::Matrix2d jacobian_rate_from_trig(double r, double s, double c, double theta_dot) {
  Eigen::Matrix2d j;
  j << 0.0, r * c * theta_dot, 0.0, r * s * theta_dot;
  return j;
}

// tan(theta) itself rather than s / c, as the public function has always computed it.
inline Eigen::Matrix2d jacobian_inverse_from_trig(double r, double theta, double c) {
  Eigen::Matrix2d j;
  j << 1.0, std::tan(theta), 0.0, -1.0 / (r * c);
  return j;
}

}  // namespace cranelab::detail

#include "cranelab/rigid_reduction.h"

#include <cmath>

#include "sin_cos.h"

namespace cranelab {

RigidReduction rigid_reduction(const CraneParams& p, double phi, double theta,
                               const Eigen::Vector3d& qdot) {
  const double r = p.winch_radius, m2 = p.payload_mass, g = p.gravity;
  const double mu = p.cable_mass_per_length();
  const double l = p.nominal_length - r * phi;
  double s, c;
  detail::sin_cos(theta, s, c);
  const double phd = qdot(1), thd = qdot(2);
  const double a = m2 + mu * l;
  const double b = m2 * l + 0.5 * mu * l * l;

  RigidReduction out;
  out.mass << p.trolley_mass + p.winch_mass + m2 + mu * p.nominal_length, r * s * a, -c * b,
      r * s * a, r * r * (0.5 * p.winch_mass + m2 + mu * p.nominal_length) + p.winch_inertia, 0.0,
      -c * b, 0.0, m2 * l * l + mu * l * l * l / 3.0;
  out.c_non << 0.0, r * r * mu * s * phd, -s * b * thd - 2.0 * r * c * a * phd,
      0.0, 0.0, -r * b * thd,
      0.0, r * b * thd, r * b * phd;
  out.g_non << 0.0, -g * r * c * a, -g * s * b;

  // Eliminate qdd_u with (4.3): M_33 qdd_u = -M_ua qdd_a + C_ua qd_a + (C_33 - c_theta) qd_u + G_u.
  const Eigen::Vector2d m_au = out.mass.block<2, 1>(0, 2);
  const double m33 = out.mass(2, 2);
  out.m_bar = out.mass.topLeftCorner<2, 2>() - m_au * m_au.transpose() / m33;
  out.b_bar = -out.c_non.topLeftCorner<2, 2>() + m_au * out.c_non.block<1, 2>(2, 0) / m33;
  out.c_bar = -out.c_non.block<2, 1>(0, 2) + m_au * (out.c_non(2, 2) - p.sway_damping) / m33;
  out.g_bar = m_au * out.g_non(2) / m33 - out.g_non.head<2>();
  return out;
}

}  // namespace cranelab

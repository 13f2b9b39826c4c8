// The rigid-cable model of thesis Section 4.2 (q_e = 0, K = 0) and its reduction (4.4) to the
// actuated coordinates q_a = [x_a, phi] with q_u = theta eliminated through (4.3):
//
//   M_bar(q) qdd_a + B_bar(q, qd) qd_a + C_bar(q, qd) qd_u + G_bar(q) = U = [f, tau].
//
// The printed (4.4) has the sign of G_bar wrong and the appendix C_n entries it is built from are
// misprinted (docs/model.md, errata); this follows the derivation in docs/model.md. The
// factorisation f_non = C_non qdot + G_non is not unique; the one chosen here is
//   C_n12 = r^2 mu s phid,          C_n13 = -s B thd - 2 r c A phid,
//   C_n23 = -r B thd,  C_n32 = r B thd,  C_n33 = r B phid,   all others 0,
//   G_non = [0, -g r c A, -g s B],   A = m2 + mu l,  B = m2 l + mu l^2 / 2,  mu = rho_c pi r_c^2.
#pragma once

#include <Eigen/Core>

#include "cranelab/crane_params.h"

namespace cranelab {

struct RigidReduction {
  Eigen::Matrix3d mass;    // M of the rigid cable, q = [x_a, phi, theta]
  Eigen::Matrix3d c_non;   // C_non, f_non = C_non qdot + G_non
  Eigen::Vector3d g_non;
  Eigen::Matrix2d m_bar;   // (4.4)
  Eigen::Matrix2d b_bar;
  Eigen::Vector2d c_bar;
  Eigen::Vector2d g_bar;
};

// Uses the plant's masses, r, L, g, c_theta and rho_c A; ignores its axial modes.
RigidReduction rigid_reduction(const CraneParams& params, double phi, double theta,
                               const Eigen::Vector3d& qdot);

}  // namespace cranelab

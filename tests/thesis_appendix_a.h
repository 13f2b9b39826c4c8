// Transcription of the thesis' printed equations of motion, for the errata audit
// (tests/test_thesis_errata.cpp, docs/model.md, Errata). Test-only code: nothing here is used by
// the library.
//
// Sources (thesis text /work/shared/thesis/000_141b7ecda09653a8.txt):
//   Section 2.4.1  M_cw               -> section241_m_cw()
//   Section 2.4.2  M_y1w              -> section242_m_y1w()
//   Section 2.4.3  M_y2w              -> section243_m_y2w()
//   Appendix A.1   M_ij               -> appendix_a(...).M
//   Appendix A.2   C_n,ij, G_n,i      -> appendix_a(...).C_non, .G_non
//   Section 4.2.2  (4.4) M_bar, B_bar, C_bar, G_bar        -> reduction_44()
//   Section 4.2.3  M_ij at q_e = 0 and the closed-form M_bar -> section423()
//
// Conventions are the project's (include/cranelab/crane_model.h): q = [x_a, phi, theta, q_e],
// l = L - r phi, l_dot = -r phi_dot, rho A = rho_c pi r_c^2, a2 down. Block indices used below:
// 1 = x_a, 2 = phi, 3 = theta, 4 = q_e (N wide), as in the thesis' C_n,ij.
//
// appendix_a(..., fixes) evaluates Appendix A with a chosen subset of the errata corrected: fixes = 0
// is the text exactly as printed, kAllFixes is the form derived by hand from the Section 2.4
// energies (stated next to each bit in thesis_appendix_a.cpp). Everything else in Appendix A is
// used as printed in both forms.
#pragma once

#include <cmath>
#include <cstdint>

#include <Eigen/Core>

#include "cranelab/crane_params.h"
#include "cranelab/ritz_basis.h"

namespace thesis {

// The constant matrices of Section 2.4.1 (and Lambda_33, Psi_l). Taken from the project's RitzBasis
// by from_basis(); the generic-Lambda test fills them with arbitrary values (Lambda_11, Lambda_22,
// Lambda_33 symmetric) to check that the corrected forms do not rely on basis identities such as
// Lambda_1 = Lambda_2.
struct Lambdas {
  Eigen::RowVectorXd l1, l2, l21, psi_l;   // 1 x N
  Eigen::MatrixXd l11, l12, l22, l33;      // N x N
  int modes() const { return static_cast<int>(l1.size()); }
  static Lambdas from_basis(const cranelab::RitzBasis& b);
};

// One bit per erratum of Appendix A (see thesis_appendix_a.cpp for printed vs corrected forms).
enum Fix : std::uint32_t {
  kFixM13 = 1u << 0,       // M_13: sign of rho A l Lambda_2 q_e
  kFixM14 = 1u << 1,       // M_14: Psi_l missing its factor m_2
  kFixM33 = 1u << 2,       // M_33: sign of 2 rho A l^2 Lambda_21 q_e
  kFixC12 = 1u << 3,       // C_n,12: thetadot term
  kFixC13 = 1u << 4,       // C_n,13: phidot term
  kFixC14 = 1u << 5,       // C_n,14: phidot term
  kFixC21Theta = 1u << 6,  // C_n,21: thetadot term
  kFixC21Qe = 1u << 7,     // C_n,21: q_e-dot term
  kFixC22 = 1u << 8,       // C_n,22: factor -3/2 of the phidot term
  kFixC24Phi = 1u << 9,    // C_n,24: factor 2 in the phidot term
  kFixC24Qe = 1u << 10,    // C_n,24: q_e-dot term
  kFixC31 = 1u << 11,      // C_n,31
  kFixC41 = 1u << 12,      // C_n,41
  kFixC42C44 = 1u << 13,   // C_n,42 (q_e-dot term) and C_n,44: the two factors 1/2 of Lambda_12
  kFixG3 = 1u << 14,       // G_n,3: sign of the cable term
};
inline constexpr std::uint32_t kPrinted = 0;
inline constexpr std::uint32_t kAllFixes = (1u << 15) - 1;

// M qddot + D qdot + K q = f + C_non qdot + G_non, as (2.6).
struct Eom {
  Eigen::MatrixXd M, C_non;
  Eigen::VectorXd G_non;
  Eigen::VectorXd f_non(const Eigen::VectorXd& qdot) const { return C_non * qdot + G_non; }
};

// Appendix A exactly as printed (the deliverable's entry point).
Eom thesis_appendix_a(const cranelab::CraneParams& p, const cranelab::RitzBasis& basis,
                      const Eigen::VectorXd& q, const Eigen::VectorXd& qdot);
// Appendix A with the errata in `fixes` corrected.
Eom appendix_a(const cranelab::CraneParams& p, const Lambdas& lam, const Eigen::VectorXd& q,
               const Eigen::VectorXd& qdot, std::uint32_t fixes);

// ---- Section 2.4 mass matrices, templated on the scalar so the tests can complex-step them. -----
// Loops rather than Eigen mixed-scalar products; no conjugation anywhere (complex-step safe).
template <class S>
using MatS = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
template <class S>
using VecS = Eigen::Matrix<S, Eigen::Dynamic, 1>;

namespace detail {
template <class S>
S rowdot(const Eigen::RowVectorXd& a, const VecS<S>& x, int off) {  // a x
  S s(0.0);
  for (int k = 0; k < a.size(); ++k) s += a(k) * x(off + k);
  return s;
}
template <class S>
S quad(const Eigen::MatrixXd& a, const VecS<S>& x, int off) {  // x' A x
  S s(0.0);
  for (int i = 0; i < a.rows(); ++i)
    for (int j = 0; j < a.cols(); ++j) s += x(off + i) * a(i, j) * x(off + j);
  return s;
}
template <class S>
S colsum(const Eigen::MatrixXd& a, const VecS<S>& x, int off, int j) {  // (x' A)_j
  S s(0.0);
  for (int i = 0; i < a.rows(); ++i) s += x(off + i) * a(i, j);
  return s;
}
}  // namespace detail

// Section 2.4.1:
//   M_cw = rho_c A [ l      M12   M13   M14     ]
//                  [ *      M22   0     M24     ]
//                  [ *      *     M33   0       ]
//                  [ *      *     *     l L22   ]
//   M12 = r sin(th) (l + L1 qe)            M22 = r^2 (l + 2 L1 qe + qe L11/l qe)
//   M13 = -cos(th) (l^2/2 + l L2 qe)       M24 = -r (l L2 + qe' L12)
//   M14 = -sin(th) l L2                    M33 = l^3/3 + 2 l^2 L21 qe + qe' l L22 qe
// Printed "qe L11/l qe" (row times row) is read as qe' L11 qe / l.
template <class S>
MatS<S> section241_m_cw(const cranelab::CraneParams& p, const Lambdas& lam, const VecS<S>& q) {
  using std::cos;
  using std::sin;
  using namespace detail;
  const int n = lam.modes(), d = 3 + n;
  const double mu = p.cable_mass_per_length(), r = p.winch_radius;
  const S l = p.nominal_length - r * q(1), s = sin(q(2)), c = cos(q(2));
  MatS<S> m = MatS<S>::Zero(d, d);
  m(0, 0) = l;
  m(0, 1) = r * s * (l + rowdot(lam.l1, q, 3));
  m(0, 2) = -c * (l * l / 2.0 + l * rowdot(lam.l2, q, 3));
  m(1, 1) = r * r * (l + 2.0 * rowdot(lam.l1, q, 3) + quad(lam.l11, q, 3) / l);
  m(2, 2) = l * l * l / 3.0 + 2.0 * l * l * rowdot(lam.l21, q, 3) + l * quad(lam.l22, q, 3);
  for (int k = 0; k < n; ++k) {
    m(0, 3 + k) = -s * l * lam.l2(k);
    m(1, 3 + k) = -r * (l * lam.l2(k) + colsum(lam.l12, q, 3, k));
    for (int j = 0; j < n; ++j) m(3 + k, 3 + j) = l * lam.l22(k, j);
  }
  for (int i = 0; i < d; ++i)
    for (int j = i + 1; j < d; ++j) m(j, i) = m(i, j);
  return mu * m;
}

// Section 2.4.2: M_y1w = diag{m1 + mw + rho_c A r phi, mw r^2/2 + rho_c A r^3 phi, 0} ("0" read as
// the zero block of theta and q_e).
template <class S>
MatS<S> section242_m_y1w(const cranelab::CraneParams& p, int modes, const VecS<S>& q) {
  const double mu = p.cable_mass_per_length(), r = p.winch_radius;
  MatS<S> m = MatS<S>::Zero(3 + modes, 3 + modes);
  m(0, 0) = p.trolley_mass + p.winch_mass + mu * r * q(1);
  m(1, 1) = 0.5 * p.winch_mass * r * r + mu * r * r * r * q(1);
  return m;
}

// Section 2.4.3:
//   M_y2w = m2 [ 1   r sin   -cos (l + Psi_l qe)   -sin Psi_l    ]
//              [ *   r^2     0                      -r Psi_l      ]
//              [ *   *       (l + Psi_l qe)^2       0             ]
//              [ *   *       *                      Psi_l' Psi_l  ]
template <class S>
MatS<S> section243_m_y2w(const cranelab::CraneParams& p, const Lambdas& lam, const VecS<S>& q) {
  using std::cos;
  using std::sin;
  const int n = lam.modes(), d = 3 + n;
  const double r = p.winch_radius;
  const S l = p.nominal_length - r * q(1), s = sin(q(2)), c = cos(q(2));
  const S pl = l + detail::rowdot(lam.psi_l, q, 3);
  MatS<S> m = MatS<S>::Zero(d, d);
  m(0, 0) = S(1.0);
  m(0, 1) = r * s;
  m(0, 2) = -c * pl;
  m(1, 1) = S(r * r);
  m(2, 2) = pl * pl;
  for (int k = 0; k < n; ++k) {
    m(0, 3 + k) = -s * lam.psi_l(k);
    m(1, 3 + k) = S(-r * lam.psi_l(k));
    for (int j = 0; j < n; ++j) m(3 + k, 3 + j) = S(lam.psi_l(k) * lam.psi_l(j));
  }
  for (int i = 0; i < d; ++i)
    for (int j = i + 1; j < d; ++j) m(j, i) = m(i, j);
  return p.payload_mass * m;
}

// Section 2.4.4: M = M_cw + M_y1w + M_y2w.
template <class S>
MatS<S> section24_mass(const cranelab::CraneParams& p, const Lambdas& lam, const VecS<S>& q) {
  return section241_m_cw(p, lam, q) + section242_m_y1w(p, lam.modes(), q) +
         section243_m_y2w(p, lam, q);
}

// Section 2.4: V_cs = 1/2 qe' (E A Lambda_33 / l) qe.
template <class S>
S section24_strain_energy(const cranelab::CraneParams& p, const Lambdas& lam, const VecS<S>& q) {
  const double ea = p.cable_youngs_modulus * p.cable_area();
  const S l = p.nominal_length - p.winch_radius * q(1);
  return 0.5 * ea / l * detail::quad(lam.l33, q, 3);
}

// Section 2.4: V_g = V_cg + V_y2w = -rho_c A g cos(th) (l^2/2 + l L2 qe) - m2 g cos(th) (l + Psi_l qe).
template <class S>
S section24_gravity_potential(const cranelab::CraneParams& p, const Lambdas& lam,
                              const VecS<S>& q) {
  using std::cos;
  const double mu = p.cable_mass_per_length(), r = p.winch_radius, g = p.gravity;
  const S l = p.nominal_length - r * q(1), c = cos(q(2));
  const S pl = l + detail::rowdot(lam.psi_l, q, 3);
  const S vcg = -mu * g * c * (l * l / 2.0 + l * detail::rowdot(lam.l2, q, 3));
  const S vy2 = -p.payload_mass * g * c * pl;
  return vcg + vy2;
}

// ---- Section 4.2: the rigid-cable reduction (4.4), N = 0. -----------------------------------------
struct RigidReduction {
  Eigen::Matrix2d M_bar, B_bar;
  Eigen::Vector2d C_bar, G_bar;
  // Residual of (4.4): M_bar qa_dd + B_bar qa_d + C_bar qu_d + G_bar - U.
  Eigen::Vector2d residual(const Eigen::Vector3d& qdot, const Eigen::Vector3d& qddot,
                           const Eigen::Vector2d& u) const {
    return M_bar * qddot.head<2>() + B_bar * qdot.head<2>() + C_bar * qdot(2) + G_bar - u;
  }
};
// (4.4) built from the 3 x 3 (N = 0) M, C_non, G_non of `eom` (printed or corrected C_n entries).
// printed_g_sign = true uses G_bar_i = -M_i3/M_33 G_n,3 - G_n,i as printed; false uses the sign
// that follows from substituting (4.3) into (4.1): G_bar_i = +M_i3/M_33 G_n,3 - G_n,i.
RigidReduction reduction_44(const Eom& eom, double c_theta, bool printed_g_sign);

// Section 4.2.3: the M_ij listed at q_e = 0 and the closed form of M_bar printed after them.
struct Section423 {
  double M11, M12, M13, M22, M23, M33;
  Eigen::Matrix2d M_bar_closed_form;
};
Section423 section423(const cranelab::CraneParams& p, double phi, double theta);

// Section 3.4's D_ee as printed.
Eigen::Matrix2d section34_d_ee();

}  // namespace thesis

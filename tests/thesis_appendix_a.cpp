// Appendix A of the thesis transcribed term by term (see thesis_appendix_a.h). Each erratum shows
// the printed form (used when its Fix bit is clear) and the form derived by hand from the Section
// 2.4 energies (used when the bit is set). The corrected forms are written for arbitrary Lambda
// matrices: they do not use Lambda_1 = Lambda_2 or Lambda_12 + Lambda_12' = Lambda_22, which hold
// for the project's (material-derivative) basis; test_thesis_errata.cpp checks them against a
// Lagrangian built from generic Lambdas as well as against the project's model.
//
// Notation: mu = rho A = rho_c pi r_c^2, s = sin(theta), c = cos(theta), l = L - r phi,
// ld = l_dot = -r phidot, Pl = l + Psi_l qe, a1 = L1 qe, a2 = L2 qe, a21 = L21 qe,
// Q11 = qe' L11 qe, Q22 = qe' L22 qe. "Printed" = Appendix A verbatim.
#include "thesis_appendix_a.h"

#include <cmath>

namespace thesis {

using Eigen::MatrixXd;
using Eigen::RowVectorXd;
using Eigen::VectorXd;

Lambdas Lambdas::from_basis(const cranelab::RitzBasis& b) {
  Lambdas lam;
  lam.l1 = b.lambda1();
  lam.l2 = b.lambda2();
  lam.l21 = b.lambda21();
  lam.psi_l = b.psi_tip();
  lam.l11 = b.lambda11();
  lam.l12 = b.lambda12();
  lam.l22 = b.lambda22();
  lam.l33 = b.lambda33();
  return lam;
}

Eom thesis_appendix_a(const cranelab::CraneParams& p, const cranelab::RitzBasis& basis,
                      const VectorXd& q, const VectorXd& qdot) {
  return appendix_a(p, Lambdas::from_basis(basis), q, qdot, kPrinted);
}

Eom appendix_a(const cranelab::CraneParams& p, const Lambdas& lam, const VectorXd& q,
               const VectorXd& qdot, std::uint32_t fixes) {
  const auto fixed = [fixes](Fix f) { return (fixes & f) != 0; };
  const int n = lam.modes(), d = 3 + n, e = 3;  // e: first q_e index
  const double mu = p.cable_mass_per_length();  // rho A
  const double r = p.winch_radius, m1 = p.trolley_mass, m2 = p.payload_mass, mw = p.winch_mass;
  const double L = p.nominal_length, g = p.gravity;
  const double ea = p.cable_youngs_modulus * p.cable_area();
  const double l = L - r * q(1), s = std::sin(q(2)), c = std::cos(q(2));
  const double phd = qdot(1), thd = qdot(2), ld = -r * phd;
  const VectorXd qe = q.tail(n), qed = qdot.tail(n);
  const RowVectorXd& L1 = lam.l1;
  const RowVectorXd& L2 = lam.l2;
  const RowVectorXd& L21 = lam.l21;
  const RowVectorXd& Pv = lam.psi_l;  // Psi_l
  const MatrixXd& L11 = lam.l11;
  const MatrixXd& L12 = lam.l12;
  const MatrixXd& L22 = lam.l22;
  const MatrixXd& L33 = lam.l33;
  const double a1 = L1.dot(qe), a2 = L2.dot(qe), a21 = L21.dot(qe), pq = Pv.dot(qe);
  const double Q11 = qe.dot(L11 * qe), Q22 = qe.dot(L22 * qe);
  const double Pl = l + pq;

  Eom out;
  MatrixXd& M = out.M;
  MatrixXd& C = out.C_non;
  VectorXd& G = out.G_non;
  M.setZero(d, d);
  C.setZero(d, d);
  G.setZero(d);

  // ---------------------------------------------------------------- A.1 mass matrix
  // M11 = m1 + m2 + mw + rho_c A L
  M(0, 0) = m1 + m2 + mw + mu * L;
  // M12 = r sin(th) (m2 + rho_c A (l + L1 qe))
  M(0, 1) = r * s * (m2 + mu * (l + a1));
  // M13 printed:   -cos(th) (m2 (l + Psi_l qe) + rho_c A l (l/2 - L2 qe))
  // M13 corrected: -cos(th) (m2 (l + Psi_l qe) + rho_c A l (l/2 + L2 qe))
  //   (T_cw has -xdot thdot cos(th) int_0^l (x_hat + Psi qe) dx_hat = ... (l^2/2 + l L2 qe); Section
  //   2.4.1's M13^cw and V_cg carry the + sign.)
  M(0, 2) = -c * (m2 * Pl + mu * l * (l / 2.0 + (fixed(kFixM13) ? a2 : -a2)));
  // M14 printed:   -sin(th) (Psi_l + rho_c A l L2)          (Psi_l dimensionless next to kg/m * m)
  // M14 corrected: -sin(th) (m2 Psi_l + rho_c A l L2)       (M_y2w gives -m2 sin(th) Psi_l)
  M.block(0, e, 1, n) = -s * ((fixed(kFixM14) ? m2 : 1.0) * Pv + mu * l * L2);
  // M22 = r^2 (mw/2 + m2 + rho_c A (L + 2 L1 qe + qe' L11/l qe))
  M(1, 1) = r * r * (mw / 2.0 + m2 + mu * (L + 2.0 * a1 + Q11 / l));
  // M23 = 0
  M(1, 2) = 0.0;
  // M24 = -r (m2 Psi_l + rho_c A (l L2 + qe' L12))
  M.block(1, e, 1, n) = -r * (m2 * Pv + mu * (l * L2 + qe.transpose() * L12));
  // M33 printed:   m2 (l^2 + 2 l Psi_l qe + qe' Psi_l' Psi_l qe) + rho_c A (l^3/3 - 2 l^2 L21 qe + l Q22)
  // M33 corrected: ... + rho_c A (l^3/3 + 2 l^2 L21 qe + l Q22)
  //   (int_0^l (x_hat + Psi qe)^2 dx_hat = l^3/3 + 2 l^2 L21 qe + l Q22, as Section 2.4.1's M33^cw.)
  M(2, 2) = m2 * (l * l + 2.0 * l * pq + pq * pq) +
            mu * (l * l * l / 3.0 + (fixed(kFixM33) ? 2.0 : -2.0) * l * l * a21 + l * Q22);
  // M34 = 0
  // M44 = m2 Psi_l' Psi_l + rho_c A l L22
  M.block(e, e, n, n) = m2 * Pv.transpose() * Pv + mu * l * L22;
  for (int i = 0; i < d; ++i)
    for (int j = i + 1; j < d; ++j) M(j, i) = M(i, j);

  // ---------------------------------------------------------------- A.2 C_non
  // C_n,11 = 0
  C(0, 0) = 0.0;

  // C_n,22 printed:   phd (-3/2 rho A r^3 qe' L11/l^2 qe) + (-rho A r^2 (L1 + qe' L11/l)) qed
  // C_n,22 corrected: phd (-1/2 rho A r^3 qe' L11/l^2 qe) + (unchanged)
  //   (phd^2 in row 2: -Mdot_22 phd gives -r^3 mu Q11/l^2, dT/dphi = -r dT/dl gives +1/2 of it.)
  C(1, 1) = phd * ((fixed(kFixC22) ? -0.5 : -1.5) * mu * r * r * r * Q11 / (l * l)) +
            (-mu * r * r * (L1 + qe.transpose() * L11 / l)).dot(qed);

  // C_n,33 = -m2 (l + Psi_l qe)(ld + Psi_l qed) - rho A (l^2 L21 + l qe' L22) qed
  //          - 1/2 rho A ld (l^2 + 4 l L21 qe + qe' L22 qe)
  C(2, 2) = -m2 * Pl * (ld + Pv.dot(qed)) -
            mu * (l * l * L21 + l * qe.transpose() * L22).dot(qed) -
            0.5 * mu * ld * (l * l + 4.0 * l * a21 + Q22);

  // C_n,44 printed:   phd (rho A r (-L12/2 + L22))
  // C_n,44 corrected: phd (rho A r (-L12 + L22))      [with C_n,42 below, fix kFixC42C44]
  //   (row 4, phd qed: -Mdot_42 phd -> mu r L12' qed, -Mdot_44 qed -> mu r L22 qed,
  //    d(phd M24 qed)/dqe -> -mu r L12 qed; sum mu r (L12' - L12 + L22) qed.)
  C.block(e, e, n, n) = phd * (mu * r * ((fixed(kFixC42C44) ? -1.0 : -0.5) * L12 + L22));

  // C_n,12 printed:   phd (rho A r^2 s) + thd (rho A r c (L2 - L1) qe) + (-rho A r s L2) qed
  // C_n,12 corrected: phd (rho A r^2 s) + thd (-r c (m2 + rho A (l + L1 qe))) + (-rho A r s L2) qed
  //   (row 1 needs -r c (2 m2 + mu (2 l + a1 + a2)) phd thd from -Mdot_12 phd - Mdot_13 thd; the
  //    printed (L2 - L1) and (L1 - L2) terms of C_n,12 and C_n,13 cancel and the m2, mu l parts are
  //    missing; they are split here as -Mdot_12|_thd and -Mdot_13|_phd.)
  {
    const double th_term =
        fixed(kFixC12) ? -r * c * (m2 + mu * (l + a1)) : mu * r * c * (a2 - a1);
    C(0, 1) = phd * (mu * r * r * s) + thd * th_term + (-mu * r * s * L2).dot(qed);
  }

  // C_n,21 printed:   thd (-m2 r c - rho A r c (l + (L2 - L1) qe)) + (rho A r s L2) qed
  // C_n,21 corrected: thd (rho A r c (L2 - L1) qe) + (rho A r s (L2 - L1)) qed
  //   (row 2's xdot terms: -Mdot_12 xd + xd dT/dphi|_xd; the m2 and mu l parts cancel exactly
  //    between -Mdot_12 and -r dM13/dl, leaving mu r c (a2 - a1) xd thd + mu r s (L2 - L1) qed xd.)
  {
    const double th_term =
        fixed(kFixC21Theta) ? mu * r * c * (a2 - a1) : -m2 * r * c - mu * r * c * (l + (a2 - a1));
    const RowVectorXd qe_term = fixed(kFixC21Qe) ? RowVectorXd(mu * r * s * (L2 - L1))
                                                 : RowVectorXd(mu * r * s * L2);
    C(1, 0) = thd * th_term + qe_term.dot(qed);
  }

  // C_n,13 printed:   phd (rho A r c (L1 - L2) qe) + (m2 c Psi_l + rho A c l L2) qed
  //                   + thd (-m2 s (l + Psi_l qe) - rho A s (l^2/2 + l L2 qe))
  // C_n,13 corrected: phd (-r c (m2 + rho A (l + L2 qe))) + (unchanged) + (unchanged)
  {
    const double ph_term =
        fixed(kFixC13) ? -r * c * (m2 + mu * (l + a2)) : mu * r * c * (a1 - a2);
    C(0, 2) = phd * ph_term + (m2 * c * Pv + mu * c * l * L2).dot(qed) +
              thd * (-m2 * s * Pl - mu * s * (l * l / 2.0 + l * a2));
  }

  // C_n,31 printed:   phd (-m2 r c - rho A r c (l + L1 qe))
  // C_n,31 corrected: phd (rho A r c (L1 - L2) qe)
  //   (row 3's xdot terms: -Mdot_13 xd + dT/dtheta|_xd; only mu r c (a1 - a2) xd phd survives. The
  //    printed C_n,31 is the term missing from row 1, transposed.)
  C(2, 0) = phd * (fixed(kFixC31) ? mu * r * c * (a1 - a2) : -m2 * r * c - mu * r * c * (l + a1));

  // C_n,14 printed:   phd (rho A r s (L2 - L1)) + thd (m2 c Psi_l + rho A c l L2)
  // C_n,14 corrected: phd (-rho A r s L1) + (unchanged)
  //   (row 1, phd qed: -Mdot_12 phd -> -mu r s L1 qed, -Mdot_14 qed -> -mu r s L2 qed; with the
  //    printed -rho A r s L2 of C_n,12 this leaves -rho A r s L1 for C_n,14.)
  {
    const RowVectorXd ph_term =
        fixed(kFixC14) ? RowVectorXd(-mu * r * s * L1) : RowVectorXd(mu * r * s * (L2 - L1));
    C.block(0, e, 1, n) = phd * ph_term + thd * (m2 * c * Pv + mu * c * l * L2);
  }

  // C_n,41 printed:   phd (rho A r s L1')
  // C_n,41 corrected: phd (rho A r s (L1 - L2)')
  //   (row 4's xd phd: d(xd phd M12)/dqe -> mu r s L1', -Mdot_41 xd -> -mu r s L2'.)
  C.block(e, 0, n, 1) =
      phd * mu * r * s * (fixed(kFixC41) ? VectorXd((L1 - L2).transpose()) : VectorXd(L1.transpose()));

  // C_n,23 = thd (-m2 r (l + Psi_l qe) - rho A r (l^2/2 + 2 l L21 qe + qe' L22/2 qe))
  C(1, 2) = thd * (-m2 * r * Pl - mu * r * (l * l / 2.0 + 2.0 * l * a21 + Q22 / 2.0));
  // C_n,32 = -C_n,23'
  C(2, 1) = -C(1, 2);

  // C_n,24 printed:   phd (-rho A r^2 (L1 + 2 qe' L11'/l)) + qed' (rho A r L12/2)
  // C_n,24 corrected: phd (-rho A r^2 (L1 + qe' L11'/l)) + qed' (rho A r (L12 - L22/2))
  //   (row 2, phd qed: -Mdot_22 phd -> -2 mu r^2 (L1 + qe' L11/l) qed, of which C_n,22 holds half;
  //    row 2, qed qed: -Mdot_24 qed -> mu r qed' L12 qed, dT/dphi -> -r/2 mu qed' L22 qed.)
  {
    const RowVectorXd ph_term =
        -mu * r * r * (L1 + (fixed(kFixC24Phi) ? 1.0 : 2.0) * qe.transpose() * L11.transpose() / l);
    const RowVectorXd qe_term = fixed(kFixC24Qe)
                                    ? RowVectorXd(qed.transpose() * (mu * r * (L12 - 0.5 * L22)))
                                    : RowVectorXd(qed.transpose() * (mu * r * L12 / 2.0));
    C.block(1, e, 1, n) = phd * ph_term + qe_term;
  }

  // C_n,42 printed:   phd (rho A r^2 (L1' - L2' + L11/l qe)) + (rho A r L12'/2) qed
  // C_n,42 corrected: phd (unchanged) + (rho A r L12') qed          [fix kFixC42C44]
  {
    const VectorXd ph_term = mu * r * r * ((L1 - L2).transpose() + L11 * qe / l);
    const VectorXd qe_term = (fixed(kFixC42C44) ? 1.0 : 0.5) * mu * r * L12.transpose() * qed;
    C.block(e, 1, n, 1) = phd * ph_term + qe_term;
  }

  // C_n,34 = thd (-m2 (l + Psi_l qe) Psi_l - rho A (l^2 L21 + l qe' L22'))
  C.block(2, e, 1, n) = thd * (-m2 * Pl * Pv - mu * (l * l * L21 + l * qe.transpose() * L22.transpose()));
  // C_n,43 = -C_n,34'
  C.block(e, 2, n, 1) = -C.block(2, e, 1, n).transpose();

  // ---------------------------------------------------------------- A.2 G_non
  // G_n,1 = 0
  G(0) = 0.0;
  // G_n,2 = -1/2 E A r qe' L33/l^2 qe - g r c (m2 + rho A (l + L2 qe))
  G(1) = -0.5 * ea * r * qe.dot(L33 * qe) / (l * l) - g * r * c * (m2 + mu * (l + a2));
  // G_n,3 printed:   -g s (m2 (l + Psi_l qe) - rho A (l^2/2 + l L2 qe))
  // G_n,3 corrected: -g s (m2 (l + Psi_l qe) + rho A (l^2/2 + l L2 qe))   (= -dV_g/dtheta)
  G(2) = -g * s * (m2 * Pl + (fixed(kFixG3) ? 1.0 : -1.0) * mu * (l * l / 2.0 + l * a2));
  // G_n,4 = g c (m2 Psi_l' + rho A l L2')
  G.tail(n) = g * c * (m2 * Pv + mu * l * L2).transpose();
  return out;
}

RigidReduction reduction_44(const Eom& eom, double c_theta, bool printed_g_sign) {
  const MatrixXd& M = eom.M;
  const MatrixXd& C = eom.C_non;
  const VectorXd& G = eom.G_non;
  const double m11 = M(0, 0), m12 = M(0, 1), m13 = M(0, 2), m22 = M(1, 1), m23 = M(1, 2),
               m33 = M(2, 2);
  RigidReduction red;
  // M_bar = [M11 - M13^2/M33, M12 - M23 M13/M33; *, M22 - M23^2/M33]
  red.M_bar << m11 - m13 * m13 / m33, m12 - m23 * m13 / m33, m12 - m23 * m13 / m33,
      m22 - m23 * m23 / m33;
  // B_bar = [-C11 + M13 C31/M33, -C12 + M13 C32/M33; -C21 + M23 C31/M33, -C22 + M23 C32/M33]
  red.B_bar << -C(0, 0) + m13 * C(2, 0) / m33, -C(0, 1) + m13 * C(2, 1) / m33,
      -C(1, 0) + m23 * C(2, 0) / m33, -C(1, 1) + m23 * C(2, 1) / m33;
  // C_bar = [-C13 + M13/M33 (C33 - c_theta); -C23 + M23/M33 (C33 - c_theta)]
  red.C_bar << -C(0, 2) + m13 / m33 * (C(2, 2) - c_theta), -C(1, 2) + m23 / m33 * (C(2, 2) - c_theta);
  // G_bar printed:   [-M13/M33 G3 - G1; -M23/M33 G3 - G2]
  // G_bar corrected: [+M13/M33 G3 - G1; +M23/M33 G3 - G2]
  //   ((4.1) minus [M13; M23] times (4.3) puts +[M13; M23]/M33 G3 on the left.)
  const double sg = printed_g_sign ? -1.0 : 1.0;
  red.G_bar << sg * m13 / m33 * G(2) - G(0), sg * m23 / m33 * G(2) - G(1);
  return red;
}

Section423 section423(const cranelab::CraneParams& p, double phi, double theta) {
  const double mu = p.cable_mass_per_length(), r = p.winch_radius, m1 = p.trolley_mass,
               m2 = p.payload_mass, mw = p.winch_mass, L = p.nominal_length;
  const double l = L - r * phi, s = std::sin(theta), c = std::cos(theta);
  Section423 out;
  out.M11 = m1 + m2 + mw + mu * L;
  out.M12 = r * s * (m2 + mu * l);
  out.M13 = -c * (m2 * l + 0.5 * mu * l * l);
  out.M22 = r * r * (0.5 * mw + m2 + mu * L);
  out.M23 = 0.0;
  out.M33 = l * l * (m2 + mu * l / 3.0);
  // M_bar = [m1 + mw + m2 + rho_c A L - cos^2 (m2 + rho_c A l/2)^2 / (m2 + rho_c A l/3),
  //          r sin (m2 + rho_c A l); *, r^2 (mw/2 + m2 + rho_c A L)]
  const double b11 = m1 + mw + m2 + mu * L -
                     c * c * (m2 + 0.5 * mu * l) * (m2 + 0.5 * mu * l) / (m2 + mu * l / 3.0);
  const double b12 = r * s * (m2 + mu * l);
  out.M_bar_closed_form << b11, b12, b12, r * r * (0.5 * mw + m2 + mu * L);
  return out;
}

Eigen::Matrix2d section34_d_ee() {
  Eigen::Matrix2d d;
  d << 12.4842, 11.5019, 0.5751, 1.2484;
  return d;
}

}  // namespace thesis

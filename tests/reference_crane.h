// An independent reference for the energies of the 2 DOF crane with a flexible hoist cable, built
// from first principles (thesis Section 2.4) and NOT from the model's closed forms or Appendix A.
//
// Kinematics (thesis (2.2)): a material element of the cable, material coordinate x in [r phi, L],
// sits at x_hat = x - r phi on the free span of length l = L - r phi; relative to w, resolved in F_a
// (a2 down),
//     r(x; q) = [x_a - sin(theta) P,  cos(theta) P],   P = x_hat + Psi(x_hat, l) q_e,
//     Psi_k(x_hat, l) = sin(k pi x_hat / (2 l)).
// The payload is the material point x = L. Velocities are d/dt r(x; q + t qdot) at t = 0 with x held
// fixed, computed by forward-mode automatic differentiation (Eigen's AutoDiffScalar), so they are
// exact: nothing about dPsi/dt or the Lambda matrices is assumed.
//
// Energies:
//   T = 1/2 rho A int_{r phi}^{L} |v|^2 dx              free span (Gauss-Legendre in x)
//     + 1/2 rho A r phi xdot_a^2 + 1/2 rho A r^3 phi phidot^2   cable wound on the drum
//     + 1/2 (mw r^2 / 2) phidot^2 + 1/2 (m1 + mw) xdot_a^2      drum disc, trolley + winch
//     + 1/2 m2 |v(L)|^2                                  payload
//   V_e = 1/2 E A int_0^l (dP/dx - 1)^2 dx_hat           (dP/dx by AD in x at fixed q)
//   V_g = -g (m2 r_2(L) + rho A int r_2 dx)
// Derivatives with respect to q (dT/dq, Mdot, dV/dq) are taken by a second, outer AD layer that also
// moves the quadrature nodes with the free span (the integration domain [r phi, L] depends on q).
//
// Every returned quantity also carries an "abs" companion: the sum of the magnitudes of the terms
// that make it up (for the inner products of M and dM/ds, their Cauchy-Schwarz bounds, which do not
// collapse where an integrand happens to vanish). That is the scale round-off errors are relative
// to, and tests use it as the size of the largest term.
#pragma once

#include <random>

#include <Eigen/Core>

#include "cranelab/crane_params.h"

namespace cranelab::reference {

// Gauss-Legendre nodes and weights on [0, 1] by Golub-Welsch (eigen-decomposition of the Jacobi
// matrix), polished by Newton on the three-term recurrence. Independent of the library's rule.
void gauss_legendre_01(int n, Eigen::VectorXd& nodes, Eigen::VectorXd& weights);

class ReferenceCrane {
 public:
  // 80 Gauss points integrate the |v|^2, strain and gravity integrands (entire functions whose
  // highest frequency is N pi for N <= 16 modes) to round-off.
  explicit ReferenceCrane(const CraneParams& p, int quad_nodes = 80);

  int modes() const { return n_; }
  int dof() const { return 3 + n_; }
  double mu() const { return mu_; }  // rho_c A
  double ea() const { return ea_; }  // E A

  Eigen::Vector2d position(const Eigen::VectorXd& q, double x) const;
  Eigen::Vector2d velocity(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot, double x) const;

  // Direct quadrature of T from |v|^2 (no mass matrix involved).
  double kinetic_energy(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot) const;

  // M(q + s d) and its s-derivative at s = 0, M_ij from the bilinear form of T (polarization at the
  // integrand level: M_ij = rho A int J_i . J_j + ..., J_i = d r / d q_i at fixed x).
  struct MassDirectional {
    Eigen::MatrixXd m, dm;          // M, dM/ds
    Eigen::MatrixXd m_abs, dm_abs;  // Cauchy-Schwarz bounds of |M_ij|, |dM_ij/ds|
  };
  MassDirectional mass_matrix_directional(const Eigen::VectorXd& q, const Eigen::VectorXd& d) const;
  Eigen::MatrixXd mass_matrix(const Eigen::VectorXd& q) const;

  struct Energy {
    double value = 0.0, abs = 0.0;
    Eigen::VectorXd grad, grad_abs;  // dV/dq and its scale
  };
  Energy gravity_energy(const Eigen::VectorXd& q) const;
  Energy elastic_energy(const Eigen::VectorXd& q) const;
  // d^2 V_e / dq_e^2 = E A int eps_i eps_j (N x N).
  Eigen::MatrixXd elastic_hessian(const Eigen::VectorXd& q) const;

  // Everything Lagrange's equation M qdd + Mdot qd - dT/dq + dV/dq = B u - D qd needs.
  struct Lagrange {
    Eigen::MatrixXd m, m_abs, mdot, mdot_abs;
    Eigen::VectorXd mdot_qdot, mdot_qdot_abs;
    Eigen::VectorXd dtdq, dtdq_abs;
    Eigen::VectorXd dvdq, dvdq_abs;
    Eigen::VectorXd kq;     // [0 0 0 dV_e/dq_e]: K q with K the Hessian of V_e in q_e
    Eigen::VectorXd f_non;  // -Mdot qd + dT/dq - dV/dq + K q
    Eigen::VectorXd f_non_abs;
  };
  Lagrange lagrange(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot) const;

 private:
  int n_;
  double m1_, m2_, mw_, jm_, r_, e_, rho_, area_, L_, g_;
  double mu_, ea_;
  Eigen::VectorXd xi_, w_;
};

// A random valid state: theta in (-1.4, 1.4), l in (0.2 L, L), |q_ek| in [1e-3, 1e-2] m with random
// sign, rates xdot_a, r phidot in +-2 m/s, thetadot in +-1.5 rad/s, q_edot in +-0.2 m/s.
struct RandomState {
  Eigen::VectorXd q, qdot;
};
RandomState random_state(std::mt19937& rng, const CraneParams& p);

}  // namespace cranelab::reference

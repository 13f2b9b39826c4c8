// The massive-payload rigid equations of motion, thesis (3.3) in eta = [x_a, phi] and (3.4) in the
// payload coordinates rho, evaluated on the current q (including q_e) of a design crane with N
// axial modes:
//
//   (3.3)  M_rr etaddot = f_hat + C_r etadot + G_r,
//   (3.4)  M_rhorho rhoddot - C_rho rhodot - G_rho = tau_hat_c,   tau_hat_c = J^-T f_hat,
//
// J = J_rigid(theta). The thesis leaves C_r as "C_non restricted to eta with qdot_e = 0" without a
// factorisation; here C_r = -(Christoffel matrix of the full M restricted to rows/columns eta),
// summed over the rates [xdot_a, phidot, thetadot] (qdot_e = 0), so 2 C_r + Mdot_rr is skew with
// Mdot_rr taken along the same rates. With A_k = m2 + mu (l + Lambda_k q_e), mu = rho_c A:
//
//   M_rr = [[m1 + mw + m2 + mu L,  r s A_1], [r s A_1,  r^2 (mw/2 + m2 + mu (L + 2 Lambda_1 q_e
//                                                                 + q_e' Lambda_11 q_e / l))]]
//   C_r  = [[0,  r^2 mu s phidot - r c (A_1 + A_2) thetadot / 2],
//           [-r c mu (Lambda_1 - Lambda_2) q_e thetadot / 2,  -r^3 mu q_e' Lambda_11 q_e phidot / (2 l^2)]]
//   G_r  = -dV/deta = [0,  -g r c A_2 - r E A q_e' Lambda_33 q_e / (2 l^2)]
//
// Substituting etadot = J^-1 rhodot, etaddot = J^-1 rhoddot + d(J^-1)/dt rhodot into (3.3) gives
//
//   M_rhorho = J^-T M_rr J^-1,   C_rho = J^-T C_r J^-1 - J^-T M_rr d(J^-1)/dt,   G_rho = J^-T G_r,
//
// and 2 C_rho + Mdot_rhorho is skew. The thesis prints C_rho = J^-T C_r J^-1 - J^-T Mdot_rr J^-1,
// for which neither holds (docs/controllers/mu_tip.md, errata; printed_payload_coriolis() keeps it
// for the test that shows this).
#pragma once

#include <Eigen/Core>

#include "cranelab/crane_model.h"
#include "cranelab/crane_params.h"

namespace cranelab {

// (3.3) at one (q, qdot); the rates used are [xdot_a, phidot, thetadot] (qdot_e is ignored).
struct RigidTerms {
  Eigen::Matrix2d mass = Eigen::Matrix2d::Zero();       // M_rr [kg, kg m, kg m^2]
  Eigen::Matrix2d mass_rate = Eigen::Matrix2d::Zero();  // Mdot_rr along the same rates
  Eigen::Matrix2d coriolis = Eigen::Matrix2d::Zero();   // C_r
  Eigen::Vector2d gravity = Eigen::Vector2d::Zero();    // G_r [N, N m]
  // The sway angle these were computed at and its sine and cosine, which payload_terms reuses at
  // the same angle.
  double theta = 0.0, sin_theta = 0.0, cos_theta = 1.0;
};

// (3.4) at one (q, qdot).
struct PayloadTerms {
  Eigen::Matrix2d mass = Eigen::Matrix2d::Zero();       // M_rhorho [kg]
  Eigen::Matrix2d mass_rate = Eigen::Matrix2d::Zero();  // Mdot_rhorho [kg/s]
  Eigen::Matrix2d coriolis = Eigen::Matrix2d::Zero();   // C_rho [kg/s]
  Eigen::Vector2d gravity = Eigen::Vector2d::Zero();    // G_rho [N]
  Eigen::Matrix2d jacobian = Eigen::Matrix2d::Zero();   // J_rigid; f_hat = J' tau_hat_c
  Eigen::Matrix2d jacobian_inverse = Eigen::Matrix2d::Zero();       // J^-1
  Eigen::Matrix2d jacobian_inverse_rate = Eigen::Matrix2d::Zero();  // d(J^-1)/dt
};

class MassivePayload {
 public:
  // Validates params (std::invalid_argument).
  explicit MassivePayload(const CraneParams& design);

  int modes() const { return static_cast<int>(lambda1_.size()); }

  // q, qdot of size 3 + modes() (asserted). No heap allocation.
  void rigid_terms(const VectorRef& q, const VectorRef& qdot, RigidTerms& out) const;
  void payload_terms(const VectorRef& q, const VectorRef& qdot, PayloadTerms& out) const;
  // The same from rigid terms already computed at (q, qdot).
  void payload_terms(const RigidTerms& rigid, double theta, double theta_dot,
                     PayloadTerms& out) const;

  // The printed C_rho of (3.4), J^-T C_r J^-1 - J^-T Mdot_rr J^-1 (erratum; tests only).
  static Eigen::Matrix2d printed_payload_coriolis(const RigidTerms& rigid, const PayloadTerms& p);

 private:
  using Row = Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, kMaxModes>;
  using Square = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxModes, kMaxModes>;
  double m1_, m2_, mw_, jm_, r_, length_, g_, mu_, ea_;  // jm_: winch_inertia
  Row lambda1_, lambda2_;
  Square lambda11_, lambda33_;
};

}  // namespace cranelab

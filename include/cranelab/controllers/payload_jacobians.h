// Payload kinematics split into rigid and flexible parts, thesis (3.1), (3.2) and the mu-tip rate
// (3.6):
//
//   rhodot    = J_rigid(theta) etadot + J_flex|mu=1 qbar_e_dot,   eta = [x_a, phi],
//   rhodot_mu = J_rigid(theta) etadot + mu J_flex qbar_e_dot,     qbar_e = [theta, q_e],
//
//   J_rigid = [[1, r s], [0, -r c]]                                       (2 x 2)
//   J_flex|mu=1 = [[c (r phi - L - Psi_l q_e), -s Psi_l],
//                  [s (r phi - L - Psi_l q_e),  c Psi_l]]                 (2 x (1 + N))
//
// with s = sin(theta), c = cos(theta), Psi_l = [1, 0, -1, 0, ...] (the basis (2.1) at the tip). The
// thesis prints r phi / mu in the first column of J_flex; with it the two lines of (3.6) disagree
// and mu = 0 is not the collocated rate J_rigid etadot the text describes (docs/controllers/
// mu_tip.md, errata). kConsistent uses J_flex|mu=1 in both lines; kPrinted is kept to show the
// erratum. Both return mu J_flex, finite at mu = 0.
#pragma once

#include <Eigen/Core>

#include "cranelab/crane_model.h"
#include "cranelab/crane_params.h"

namespace cranelab {

// Form of J_flex in the mu-tip rate (3.6). The printed J_flex has r phi / mu in its first column,
// which makes the two lines of (3.6) disagree and mu = 0 not collocated (docs/controllers/mu_tip.md,
// errata); kConsistent is J_flex|mu=1 in both lines.
enum class FlexJacobianForm { kConsistent, kPrinted };

// mu J_flex: columns [theta, q_e1 .. q_eN].
using FlexJacobian = Eigen::Matrix<double, 2, Eigen::Dynamic, 0, 2, 1 + kMaxModes>;

// J_rigid(r, theta) of (3.1); invertible for |theta| < pi/2 (det = -r cos(theta)).
Eigen::Matrix2d rigid_jacobian(double winch_radius, double theta);
// dJ_rigid/dt = [[0, r c thetadot], [0, r s thetadot]].
Eigen::Matrix2d rigid_jacobian_rate(double winch_radius, double theta, double theta_dot);
// J_rigid^{-1} = [[1, s / c], [0, -1 / (r c)]].
Eigen::Matrix2d rigid_jacobian_inverse(double winch_radius, double theta);

// The cable geometry the Jacobians need (r, L, Psi_l) for a crane with N axial modes.
class PayloadJacobians {
 public:
  explicit PayloadJacobians(const CraneParams& params);

  int modes() const { return static_cast<int>(psi_tip_.size()); }
  double winch_radius() const { return radius_; }
  double nominal_length() const { return length_; }
  // Psi_l q_e [m].
  double tip_stretch(const VectorRef& q) const;

  Eigen::Matrix2d rigid(const VectorRef& q) const { return rigid_jacobian(radius_, q(2)); }
  Eigen::Matrix2d rigid_rate(const VectorRef& q, const VectorRef& qdot) const {
    return rigid_jacobian_rate(radius_, q(2), qdot(2));
  }
  // q, qdot = [x_a, phi, theta, q_e] of size 3 + modes() (asserted). No heap allocation.
  // mu J_flex at q:
  //   kConsistent: mu [[-c P_l, -s Psi_l], [-s P_l, c Psi_l]],  P_l = L - r phi + Psi_l q_e;
  //   kPrinted:    first column [c, s] (r phi - mu (L + Psi_l q_e)), second as kConsistent.
  void scaled_flex(const VectorRef& q, double mu, FlexJacobianForm form, FlexJacobian& out) const;
  // d(mu J_flex)/dt along qdot.
  void scaled_flex_rate(const VectorRef& q, const VectorRef& qdot, double mu, FlexJacobianForm form,
                        FlexJacobian& out) const;
  // (3.6): J_rigid etadot + mu J_flex qbar_e_dot. mu = 1 with kConsistent is the payload velocity
  // (2.5); mu = 0 with kConsistent is J_rigid etadot.
  Eigen::Vector2d mu_tip_rate(const VectorRef& q, const VectorRef& qdot, double mu,
                              FlexJacobianForm form) const;

 private:
  // The first column's lever arm of mu J_flex (divided by [c, s]) in the given form.
  double sway_arm(const VectorRef& q, double mu, FlexJacobianForm form) const;

  double radius_ = 0.0, length_ = 0.0;
  Eigen::Matrix<double, 1, Eigen::Dynamic, Eigen::RowMajor, 1, kMaxModes> psi_tip_;
};

}  // namespace cranelab

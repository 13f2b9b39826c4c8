// Linearisation of the crane's equations of motion (2.6) about a state and input, and the trolley /
// winch boundary conditions used by the modal and positive-realness analyses (docs/analysis.md).
//
// Second-order form: with F(q, qd, u) = M^-1 (B u - D qd - dV/dq + Q(q, qd)), V = V_e + V_g the
// potential and Q the forces quadratic in qd (Q = f_non(q, qd) - f_non(q, 0)),
//   M0 dq'' + C_lin dq' + K_lin dq = B du,
//   K_lin = H_V + [dM/dq_i qdd0]_i - dQ/dq,   C_lin = D - dQ/dqd,
// H_V the Hessian of V (closed form, potential_hessian()), dM/dq_i from CraneModel::
// mass_matrix_rate along e_i (exact), dQ/dqd by polarisation of the quadratic Q (exact up to
// rounding), dQ/dq from the closed-form second derivatives of M (CraneModel::
// mass_matrix_second_rate): dQ_l/dq_m = -[M2(qd, e_m) qd]_l + 1/2 qd' M2(e_l, e_m) qd. No term is
// a finite difference; at qd = 0 (every analysis here) dQ/dq vanishes.
//
// Boundary conditions, per actuated coordinate (trolley x_a, winch phi):
//   kFree:    the coordinate moves under its input (f or tau), which stays in the input vector;
//   kHeld:    the coordinate's motion is prescribed (an ideal servo): its acceleration replaces its
//             force as the input, and it stays in the state (a double integrator, observable);
//   kClamped: the coordinate is removed (dq_i = 0), with its input (it only meets the reaction).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "cranelab/crane_model.h"

namespace cranelab {

enum class BoundaryCondition { kFree, kHeld, kClamped };
std::string to_string(BoundaryCondition bc);
BoundaryCondition boundary_condition_from_string(const std::string& name);  // throws

struct SecondOrderLinearization {
  Eigen::MatrixXd mass, damping, stiffness;  // M0, C_lin, K_lin (dof x dof)
  Eigen::MatrixXd input;                     // B (dof x 2)
  Eigen::VectorXd qddot;                     // qdd0 = F(q0, qd0, u0)
};

// Hessian of V = V_e + V_g at q (closed form; docs/analysis.md).
Eigen::MatrixXd potential_hessian(const CraneModel& model, const VectorRef& q);

SecondOrderLinearization linearize_second_order(const CraneModel& model, const VectorRef& q,
                                                const VectorRef& qdot, const Eigen::Vector2d& u);

// First-order model x' = A x + B w about (q0, qd0, u0) under the boundary conditions.
struct LinearModel {
  Eigen::MatrixXd a, b;
  std::vector<std::string> states;  // e.g. "x_a", "phi", ..., "xdot_a", ...
  std::vector<std::string> inputs;  // "f", "tau", "xddot_a", "phiddot"
  std::vector<int> coordinates;     // the retained generalised coordinates (indices into q)
  BoundaryCondition trolley = BoundaryCondition::kFree, winch = BoundaryCondition::kFree;
};

// Full state x = [q, qd], input [f, tau] (both free).
LinearModel linearize(const CraneModel& model, const VectorRef& q, const VectorRef& qdot,
                      const Eigen::Vector2d& u);
LinearModel linearize(const CraneModel& model, const VectorRef& q, const VectorRef& qdot,
                      const Eigen::Vector2d& u, BoundaryCondition trolley, BoundaryCondition winch);
// The same reduction applied to a given second-order linearisation.
LinearModel apply_boundary_conditions(const SecondOrderLinearization& lin, BoundaryCondition trolley,
                                      BoundaryCondition winch);

}  // namespace cranelab

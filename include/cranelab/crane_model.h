// The 2 DOF tower crane with a flexible, length-varying hoist cable (thesis Ch. 2), derived from the
// energies of Section 2.4 (not transcribed from Appendix A; see docs/model.md for the errata).
//
// Generalised coordinates (the one place the order is written down):
//   q = [x_a, phi, theta, q_e1 .. q_eN]       dof() = 3 + N
//   x = [q, qdot]                             state_size() = 2 dof()
//   u = [f, tau]                              trolley force [N], winch torque [N m]
// x_a trolley position [m] (+a1); phi winch angle [rad], positive reels cable in, so the free length
// is l = L - r phi; theta sway [rad], clockwise about a3, payload at x_a - l sin(theta); q_e [m]
// axial Ritz coordinates on the basis (2.1). a2 points down (gravity +a2).
//
// Equations of motion (2.6):  M(q) qddot + D qdot + K(q) q = B u + f_non(q, qdot),
//   f_non = -Mdot qdot + (dT/dq)^T - (dV/dq)^T + K q,   B = [I_2; 0].
// The model is stateless: parameters only; evaluations keep their temporaries on the stack.
#pragma once

#include <cmath>
#include <memory>

#include <Eigen/Core>

#include "cranelab/crane_params.h"
#include "cranelab/ritz_basis.h"

namespace cranelab {

namespace detail {
class DynamicsKernel;
}

namespace coord {
inline constexpr int kXa = 0;
inline constexpr int kPhi = 1;
inline constexpr int kTheta = 2;
inline constexpr int kQe = 3;  // first axial coordinate
}  // namespace coord

using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

struct CableTension {
  double winch;    // [N] at the drum end of the free span (x_hat = 0)
  double payload;  // [N] at the payload (x_hat = l), from the payload's momentum balance
};

// What a sample row shows at one state and input (CraneModel::observe). Each field equals the
// function of the same name; observe computes them from one kernel evaluation and one sin/cos.
struct ModelSnapshot {
  Eigen::Vector2d payload_position;  // [m]
  Eigen::Vector2d payload_velocity;  // [m/s]
  CableTension tension;              // [N]
  double hoist_length;               // [m]
  double kinetic_energy;             // [J]
  double potential_energy;           // [J]
};

struct HangingEquilibrium {
  Eigen::VectorXd q;      // [x_a = 0, phi, theta = 0, static stretch q_e]
  double holding_torque;  // tau that keeps it at rest [N m]
  double payload_tension; // [N]
};

class CraneModel {
 public:
  // Per-thread scratch passed to the evaluations. They now keep their temporaries in fixed-size or
  // bounded stack storage (src/dynamics_kernel.cpp), so it carries no state; the parameter stays
  // so that callers keep one per thread if an evaluation needs heap scratch again.
  struct Workspace {
    Eigen::MatrixXd mass;  // dof x dof, unused by the current kernels
  };

  // Validates the parameters (throws std::invalid_argument) and builds the basis.
  explicit CraneModel(CraneParams params);
  ~CraneModel();
  CraneModel(const CraneModel& other);
  CraneModel& operator=(const CraneModel& other);
  CraneModel(CraneModel&&) noexcept;
  CraneModel& operator=(CraneModel&&) noexcept;

  const CraneParams& params() const { return params_; }
  const RitzBasis& basis() const { return basis_; }
  int modes() const { return params_.modes; }
  int dof() const { return 3 + params_.modes; }
  int state_size() const { return 2 * dof(); }
  Workspace make_workspace() const;

  double hoist_length(const VectorRef& q) const;  // l = L - r phi [m]
  double mass_per_length() const { return mu_; }  // rho_c A [kg/m]
  double axial_stiffness() const { return ea_; }  // E A [N]

  // M(q), symmetric positive definite.
  void mass_matrix(const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> m, Workspace& ws) const;
  // dM/dt along qdot.
  void mass_matrix_rate(const VectorRef& q, const VectorRef& qdot, Eigen::Ref<Eigen::MatrixXd> md,
                        Workspace& ws) const;
  // The second derivative of M along v and w, sum_ij d^2M/dq_i dq_j v_i w_j (symmetric in v, w;
  // closed form, for the linearisation at moving states).
  void mass_matrix_second_rate(const VectorRef& q, const VectorRef& v, const VectorRef& w,
                               Eigen::Ref<Eigen::MatrixXd> m2) const;
  // K(q) = diag(0, 0, 0, E A Lambda_33 / l).
  void stiffness_matrix(const VectorRef& q, Eigen::Ref<Eigen::MatrixXd> k) const;
  // D = diag(0, 0, c_theta, D_ee), constant.
  const Eigen::MatrixXd& damping_matrix() const { return damping_; }
  // f_non(q, qdot) of (2.6).
  void nonlinear_forces(const VectorRef& q, const VectorRef& qdot, Eigen::Ref<Eigen::VectorXd> f,
                        Workspace& ws) const;
  // qddot from (2.6) with input u = [f, tau]. No heap allocation.
  void forward_dynamics(const VectorRef& q, const VectorRef& qdot, const Eigen::Vector2d& u,
                        Eigen::Ref<Eigen::VectorXd> qddot, Workspace& ws) const;

  double kinetic_energy(const VectorRef& q, const VectorRef& qdot, Workspace& ws) const;
  double elastic_energy(const VectorRef& q) const;  // 1/2 q' K q
  double gravity_energy(const VectorRef& q) const;  // V_g, zero at the trolley's height
  double potential_energy(const VectorRef& q) const { return elastic_energy(q) + gravity_energy(q); }
  double input_power(const VectorRef& qdot, const Eigen::Vector2d& u) const;  // f xdot + tau phidot
  double dissipation_power(const VectorRef& qdot) const;                      // qdot' D qdot

  Eigen::Vector2d payload_position(const VectorRef& q) const;  // (2.4), [horizontal, down]
  Eigen::Vector2d payload_velocity(const VectorRef& q, const VectorRef& qdot) const;  // (2.5)
  // Needs the accelerations (from forward_dynamics) for the payload's momentum balance.
  CableTension tension(const VectorRef& q, const VectorRef& qdot, const VectorRef& qddot) const;
  // forward_dynamics and everything of ModelSnapshot at once, for the simulator's sample rows.
  void observe(const VectorRef& q, const VectorRef& qdot, const Eigen::Vector2d& u,
               Eigen::Ref<Eigen::VectorXd> qddot, ModelSnapshot& out) const;

  // Static hanging equilibrium at winch angle phi (theta = 0, trolley at 0).
  HangingEquilibrium hanging_equilibrium(double phi) const;
  // D_ee giving damping ratio zeta to every axial mode of the cable with trolley and winch held,
  // theta = 0, at free length l: D_ee = M_ee V diag(2 zeta w_k) V' M_ee with K_ee V = M_ee V W^2.
  Eigen::MatrixXd modal_damping_matrix(double zeta, double free_length) const;

 private:
  CraneParams params_;
  RitzBasis basis_;
  Eigen::MatrixXd damping_;
  double mu_ = 0.0;   // rho_c A
  double ea_ = 0.0;   // E A
  double m_total_ = 0.0;  // m1 + mw + m2 + rho_c A L
  std::unique_ptr<detail::DynamicsKernel> kernel_;
  void build_kernel();

  // sin and cos of the sway, computed once by observe for all that needs them.
  struct SwayTrig {
    double s, c;
  };
  static SwayTrig sway_trig(const VectorRef& q) {
    const double th = q(coord::kTheta);
    return {std::sin(th), std::cos(th)};
  }
  double gravity_energy_with(const VectorRef& q, double cos_theta) const;
  Eigen::Vector2d payload_position_with(const VectorRef& q, SwayTrig sc) const;
  Eigen::Vector2d payload_velocity_with(const VectorRef& q, const VectorRef& qdot,
                                        SwayTrig sc) const;
  CableTension tension_with(const VectorRef& q, const VectorRef& qdot, const VectorRef& qddot,
                            SwayTrig sc) const;
};

}  // namespace cranelab

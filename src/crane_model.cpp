// The model's public face; the equations of motion themselves are in dynamics_kernel.cpp.
#include "cranelab/crane_model.h"

#include "dynamics_kernel.h"

#include <atomic>
#include <cassert>
#include <cmath>
#include <iostream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace cranelab {

using Eigen::MatrixXd;
using Eigen::VectorXd;


namespace {

// Validated before the basis is built from it (an orthonormal basis of too many modes would not
// be computable).
CraneParams validated(CraneParams p) {
  p.validate();
  return p;
}

}  // namespace

CraneModel::CraneModel(CraneParams params)
    : params_(validated(std::move(params))), basis_(params_.modes, params_.basis) {
  const int n = params_.modes;
  mu_ = params_.cable_mass_per_length();
  ea_ = params_.cable_youngs_modulus * params_.cable_area();
  m_total_ = params_.trolley_mass + params_.winch_mass + params_.payload_mass +
             mu_ * params_.nominal_length;
  damping_ = MatrixXd::Zero(dof(), dof());
  damping_(coord::kTheta, coord::kTheta) = params_.sway_damping;
  if (n > 0) {
    if (params_.cable_damping_ratio >= 0.0) {
      damping_.bottomRightCorner(n, n) =
          modal_damping_matrix(params_.cable_damping_ratio, params_.cable_damping_length > 0.0
                                                                ? params_.cable_damping_length
                                                                : params_.nominal_length);
    } else if (params_.cable_damping.size() != 0) {
      damping_.bottomRightCorner(n, n) = params_.cable_damping;
      // Once per process: a run builds the plant and the controller's design model, a sweep
      // thousands of them, and the user opted in already.
      static std::atomic<bool> warned{false};
      if (params_.allow_indefinite_damping && min_symmetric_eigenvalue(params_.cable_damping) < 0 &&
          !warned.exchange(true)) {
        std::cerr << "cranelab: warning: plant.cable_damping is indefinite (symmetric part has "
                     "eigenvalue "
                  << min_symmetric_eigenvalue(params_.cable_damping)
                  << " < 0); it can feed energy into the cable\n";
      }
    }
  }
  build_kernel();
}

CraneModel::~CraneModel() = default;
CraneModel::CraneModel(CraneModel&&) noexcept = default;
CraneModel& CraneModel::operator=(CraneModel&&) noexcept = default;
CraneModel::CraneModel(const CraneModel& other)
    : params_(other.params_),
      basis_(other.basis_),
      damping_(other.damping_),
      mu_(other.mu_),
      ea_(other.ea_),
      m_total_(other.m_total_) {
  build_kernel();
}
CraneModel& CraneModel::operator=(const CraneModel& other) {
  if (this != &other) {
    CraneModel copy(other);
    *this = std::move(copy);
  }
  return *this;
}

void CraneModel::build_kernel() {
  const int n = modes();
  const detail::KernelParams kp{m_total_,
                                params_.payload_mass,
                                0.5 * params_.winch_mass * params_.winch_radius *
                                        params_.winch_radius + params_.winch_inertia,
                                params_.winch_radius,
                                params_.nominal_length,
                                params_.gravity,
                                mu_,
                                ea_,
                                params_.sway_damping};
  kernel_ = detail::make_kernel(kp, basis_, damping_.bottomRightCorner(n, n));
}

CraneModel::Workspace CraneModel::make_workspace() const {
  Workspace ws;
  ws.mass.setZero(dof(), dof());
  return ws;
}

double CraneModel::hoist_length(const VectorRef& q) const {
  return params_.nominal_length - params_.winch_radius * q(coord::kPhi);
}

void CraneModel::mass_matrix(const VectorRef& q, Eigen::Ref<MatrixXd> m, Workspace&) const {
  kernel_->mass_matrix(q.data(), m);
}

void CraneModel::mass_matrix_rate(const VectorRef& q, const VectorRef& qdot,
                                  Eigen::Ref<MatrixXd> md, Workspace&) const {
  kernel_->mass_matrix_rate(q.data(), qdot.data(), md);
}

void CraneModel::mass_matrix_second_rate(const VectorRef& q, const VectorRef& v, const VectorRef& w,
                                         Eigen::Ref<MatrixXd> m2) const {
  kernel_->mass_matrix_second_rate(q.data(), v.data(), w.data(), m2);
}

void CraneModel::stiffness_matrix(const VectorRef& q, Eigen::Ref<MatrixXd> k) const {
  const int n = modes();
  k.setZero();
  if (n > 0) k.bottomRightCorner(n, n) = (ea_ / hoist_length(q)) * basis_.lambda33();
}

void CraneModel::nonlinear_forces(const VectorRef& q, const VectorRef& qdot,
                                  Eigen::Ref<VectorXd> f, Workspace&) const {
  kernel_->nonlinear_forces(q.data(), qdot.data(), f.data());
}

void CraneModel::forward_dynamics(const VectorRef& q, const VectorRef& qdot,
                                  const Eigen::Vector2d& u, Eigen::Ref<VectorXd> qddot,
                                  Workspace&) const {
  kernel_->forward_dynamics(q.data(), qdot.data(), u.data(), qddot.data(), nullptr);
}

double CraneModel::kinetic_energy(const VectorRef& q, const VectorRef& qdot, Workspace&) const {
  return kernel_->kinetic_energy(q.data(), qdot.data());
}

double CraneModel::elastic_energy(const VectorRef& q) const {
  const int n = modes();
  if (n == 0) return 0.0;
  const auto qe = q.tail(n);
  return 0.5 * ea_ / hoist_length(q) * qe.dot(basis_.lambda33().lazyProduct(qe));
}

double CraneModel::gravity_energy(const VectorRef& q) const {
  return gravity_energy_with(q, std::cos(q(coord::kTheta)));
}

double CraneModel::gravity_energy_with(const VectorRef& q, double c) const {
  const int n = modes();
  const auto qe = q.tail(n);
  const double l = hoist_length(q);
  const double pl = l + basis_.psi_tip().dot(qe);
  return -params_.gravity * c *
         (params_.payload_mass * pl + mu_ * (0.5 * l * l + l * basis_.lambda2().dot(qe)));
}

double CraneModel::input_power(const VectorRef& qdot, const Eigen::Vector2d& u) const {
  return u(0) * qdot(coord::kXa) + u(1) * qdot(coord::kPhi);
}

double CraneModel::dissipation_power(const VectorRef& qdot) const {
  assert(qdot.size() == dof());
  return kernel_->dissipation_power(qdot.data());  // fixed sizes for N <= 4
}

Eigen::Vector2d CraneModel::payload_position(const VectorRef& q) const {
  return payload_position_with(q, sway_trig(q));
}

Eigen::Vector2d CraneModel::payload_position_with(const VectorRef& q, SwayTrig sc) const {
  const double pl = hoist_length(q) + basis_.psi_tip().dot(q.tail(modes()));
  return {q(coord::kXa) - sc.s * pl, sc.c * pl};
}

Eigen::Vector2d CraneModel::payload_velocity(const VectorRef& q, const VectorRef& qdot) const {
  return payload_velocity_with(q, qdot, sway_trig(q));
}

Eigen::Vector2d CraneModel::payload_velocity_with(const VectorRef& q, const VectorRef& qdot,
                                                  SwayTrig sc) const {
  const int n = modes();
  const double pl = hoist_length(q) + basis_.psi_tip().dot(q.tail(n));
  const double pld = -params_.winch_radius * qdot(coord::kPhi) + basis_.psi_tip().dot(qdot.tail(n));
  const double thd = qdot(coord::kTheta), s = sc.s, c = sc.c;
  return {qdot(coord::kXa) - c * thd * pl - s * pld, -s * thd * pl + c * pld};
}

CableTension CraneModel::tension(const VectorRef& q, const VectorRef& qdot,
                                 const VectorRef& qddot) const {
  return tension_with(q, qdot, qddot, sway_trig(q));
}

CableTension CraneModel::tension_with(const VectorRef& q, const VectorRef& qdot,
                                      const VectorRef& qddot, SwayTrig sc) const {
  const int n = modes();
  const double r = params_.winch_radius, g = params_.gravity;
  const double l = hoist_length(q);
  const double thd = qdot(coord::kTheta), s = sc.s, c = sc.c;
  const double pl = l + basis_.psi_tip().dot(q.tail(n));
  const double pldd = -r * qddot(coord::kPhi) + basis_.psi_tip().dot(qddot.tail(n));
  const double xdd = qddot(coord::kXa);
  CableTension t;
  // Payload: m2 a . e = m2 g . e - T along e = [-sin, cos] (trolley to payload).
  t.payload = params_.payload_mass * (g * c + s * xdd - pldd + pl * thd * thd);
  if (n > 0) {
    // Elastic tension E A du/dx_hat at the drum, from the Ritz field.
    t.winch = ea_ / l * basis_.dpsi_root().dot(q.tail(n));
  } else {
    // Rigid span: momentum balance of the straight cable between drum and payload.
    t.winch = t.payload +
              mu_ * (l * (g * c + s * xdd + r * qddot(coord::kPhi)) + 0.5 * l * l * thd * thd);
  }
  return t;
}

void CraneModel::observe(const VectorRef& q, const VectorRef& qdot, const Eigen::Vector2d& u,
                         Eigen::Ref<VectorXd> qddot, ModelSnapshot& out) const {
  kernel_->forward_dynamics(q.data(), qdot.data(), u.data(), qddot.data(), &out.kinetic_energy);
  const SwayTrig sc = sway_trig(q);
  out.hoist_length = hoist_length(q);
  out.payload_position = payload_position_with(q, sc);
  out.payload_velocity = payload_velocity_with(q, qdot, sc);
  out.tension = tension_with(q, qdot, qddot, sc);
  out.potential_energy = elastic_energy(q) + gravity_energy_with(q, sc.c);
}

HangingEquilibrium CraneModel::hanging_equilibrium(double phi) const {
  const int n = modes();
  const double r = params_.winch_radius, g = params_.gravity, m2 = params_.payload_mass;
  HangingEquilibrium eq;
  eq.q = VectorXd::Zero(dof());
  eq.q(coord::kPhi) = phi;
  const double l = hoist_length(eq.q);
  if (n > 0) {
    // K_ee q_e = g (m2 Psi_l + rho_c A l Lambda_2)^T
    const VectorXd load = g * (m2 * basis_.psi_tip() + mu_ * l * basis_.lambda2()).transpose();
    eq.q.tail(n) = (l / ea_) * basis_.lambda33().llt().solve(load);
  }
  const auto qe = eq.q.tail(n);
  eq.holding_torque = 0.5 * ea_ * r * qe.dot(basis_.lambda33() * qe) / (l * l) +
                      g * r * (m2 + mu_ * (l + basis_.lambda2().dot(qe)));
  eq.payload_tension = m2 * g;
  return eq;
}

MatrixXd CraneModel::modal_damping_matrix(double zeta, double free_length) const {
  const int n = modes();
  if (n == 0) return MatrixXd(0, 0);
  const double m2 = params_.payload_mass;
  const MatrixXd m_ee =
      m2 * basis_.psi_tip().transpose() * basis_.psi_tip() + mu_ * free_length * basis_.lambda22();
  const MatrixXd k_ee = (ea_ / free_length) * basis_.lambda33();
  Eigen::GeneralizedSelfAdjointEigenSolver<MatrixXd> es(k_ee, m_ee);  // V' M V = I
  const VectorXd omega = es.eigenvalues().cwiseMax(0.0).cwiseSqrt();
  const MatrixXd mv = m_ee * es.eigenvectors();
  MatrixXd d = mv * (2.0 * zeta * omega).asDiagonal() * mv.transpose();
  return 0.5 * (d + d.transpose());
}

}  // namespace cranelab

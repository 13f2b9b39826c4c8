// Derivation: docs/model.md, Section "Equations of motion". Every entry below comes from
// T = 1/2 rho_c A int_0^l |v|^2 dx_hat + T_winch+trolley + T_payload and V = V_e + V_g of thesis
// Section 2.4, differentiated by hand; tests/test_lagrangian.cpp rebuilds them numerically.
#include "cranelab/crane_model.h"

#include <cmath>
#include <iostream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace cranelab {

using Eigen::MatrixXd;
using Eigen::VectorXd;

namespace {
void symmetrize_from_upper(Eigen::Ref<MatrixXd> m) {
  for (Eigen::Index j = 0; j < m.cols(); ++j)
    for (Eigen::Index i = j + 1; i < m.rows(); ++i) m(i, j) = m(j, i);
}
}  // namespace

CraneModel::CraneModel(CraneParams params) : params_(std::move(params)), basis_(params_.modes) {
  params_.validate();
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
          modal_damping_matrix(params_.cable_damping_ratio, params_.nominal_length);
    } else if (params_.cable_damping.size() != 0) {
      damping_.bottomRightCorner(n, n) = params_.cable_damping;
      if (params_.allow_indefinite_damping && min_symmetric_eigenvalue(params_.cable_damping) < 0) {
        std::cerr << "cranelab: warning: plant.cable_damping is indefinite (symmetric part has "
                     "eigenvalue "
                  << min_symmetric_eigenvalue(params_.cable_damping)
                  << " < 0); it can feed energy into the cable\n";
      }
    }
  }
}

CraneModel::Workspace CraneModel::make_workspace() const {
  const int n = modes(), d = dof();
  Workspace ws;
  ws.mass.setZero(d, d);
  ws.mass_rate.setZero(d, d);
  ws.llt = Eigen::LLT<MatrixXd>(d);
  ws.rhs.setZero(d);
  ws.f_non.setZero(d);
  ws.dtdq.setZero(d);
  ws.l11q.setZero(n);
  ws.l22q.setZero(n);
  ws.l12qd.setZero(n);
  ws.l11qd.setZero(n);
  ws.l22qd.setZero(n);
  ws.l33q.setZero(n);
  ws.row.setZero(n);
  return ws;
}

double CraneModel::hoist_length(const VectorRef& q) const {
  return params_.nominal_length - params_.winch_radius * q(coord::kPhi);
}

void CraneModel::mass_matrix(const VectorRef& q, Eigen::Ref<MatrixXd> m, Workspace& ws) const {
  const int n = modes();
  const double r = params_.winch_radius, m2 = params_.payload_mass, mw = params_.winch_mass;
  const double l = hoist_length(q), s = std::sin(q(coord::kTheta)), c = std::cos(q(coord::kTheta));
  const auto qe = q.tail(n);
  const RitzBasis& b = basis_;
  const double l1q = b.lambda1().dot(qe), l2q = b.lambda2().dot(qe), l21q = b.lambda21().dot(qe);
  ws.l11q.noalias() = b.lambda11() * qe;
  ws.l22q.noalias() = b.lambda22() * qe;
  const double pl = l + b.psi_tip().dot(qe);

  m(0, 0) = m_total_;
  m(0, 1) = r * s * (m2 + mu_ * (l + l1q));
  m(0, 2) = -c * (m2 * pl + mu_ * (0.5 * l * l + l * l2q));
  m(1, 1) = r * r * (0.5 * mw + m2 + mu_ * (params_.nominal_length + 2.0 * l1q + qe.dot(ws.l11q) / l));
  m(1, 2) = 0.0;
  m(2, 2) = m2 * pl * pl + mu_ * (l * l * l / 3.0 + 2.0 * l * l * l21q + l * qe.dot(ws.l22q));
  if (n > 0) {
    m.block(0, 3, 1, n) = -s * (m2 * b.psi_tip() + mu_ * l * b.lambda2());
    ws.row.noalias() = qe.transpose() * b.lambda12();
    m.block(1, 3, 1, n) = -r * (m2 * b.psi_tip() + mu_ * (l * b.lambda2() + ws.row));
    m.block(2, 3, 1, n).setZero();
    m.bottomRightCorner(n, n).noalias() = m2 * b.psi_tip().transpose() * b.psi_tip();
    m.bottomRightCorner(n, n) += mu_ * l * b.lambda22();
  }
  symmetrize_from_upper(m);
}

void CraneModel::mass_matrix_rate(const VectorRef& q, const VectorRef& qdot,
                                  Eigen::Ref<MatrixXd> md, Workspace& ws) const {
  const int n = modes();
  const double r = params_.winch_radius, m2 = params_.payload_mass;
  const double l = hoist_length(q), ld = -r * qdot(coord::kPhi);
  const double th = q(coord::kTheta), thd = qdot(coord::kTheta);
  const double s = std::sin(th), c = std::cos(th);
  const auto qe = q.tail(n);
  const auto qed = qdot.tail(n);
  const RitzBasis& b = basis_;
  const double l1q = b.lambda1().dot(qe), l2q = b.lambda2().dot(qe), l21q = b.lambda21().dot(qe);
  const double l1qd = b.lambda1().dot(qed), l2qd = b.lambda2().dot(qed),
               l21qd = b.lambda21().dot(qed);
  ws.l11q.noalias() = b.lambda11() * qe;
  ws.l22q.noalias() = b.lambda22() * qe;
  const double pl = l + b.psi_tip().dot(qe), pld = ld + b.psi_tip().dot(qed);
  const double q11q = qe.dot(ws.l11q), q22q = qe.dot(ws.l22q);

  md(0, 0) = 0.0;
  md(0, 1) = r * (c * thd * (m2 + mu_ * (l + l1q)) + s * mu_ * (ld + l1qd));
  md(0, 2) = s * thd * (m2 * pl + mu_ * (0.5 * l * l + l * l2q)) -
             c * (m2 * pld + mu_ * (l * ld + ld * l2q + l * l2qd));
  md(1, 1) = r * r * mu_ * (2.0 * l1qd + 2.0 * qed.dot(ws.l11q) / l - q11q * ld / (l * l));
  md(1, 2) = 0.0;
  md(2, 2) = 2.0 * m2 * pl * pld +
             mu_ * (l * l * ld + 4.0 * l * ld * l21q + 2.0 * l * l * l21qd + ld * q22q +
                    2.0 * l * qed.dot(ws.l22q));
  if (n > 0) {
    md.block(0, 3, 1, n) =
        -c * thd * (m2 * b.psi_tip() + mu_ * l * b.lambda2()) - s * mu_ * ld * b.lambda2();
    ws.row.noalias() = qed.transpose() * b.lambda12();
    md.block(1, 3, 1, n) = -r * mu_ * (ld * b.lambda2() + ws.row);
    md.block(2, 3, 1, n).setZero();
    md.bottomRightCorner(n, n) = mu_ * ld * b.lambda22();
  }
  symmetrize_from_upper(md);
}

void CraneModel::stiffness_matrix(const VectorRef& q, Eigen::Ref<MatrixXd> k) const {
  const int n = modes();
  k.setZero();
  if (n > 0) k.bottomRightCorner(n, n) = (ea_ / hoist_length(q)) * basis_.lambda33();
}

void CraneModel::nonlinear_forces(const VectorRef& q, const VectorRef& qdot,
                                  Eigen::Ref<VectorXd> f, Workspace& ws) const {
  const int n = modes();
  const double r = params_.winch_radius, m2 = params_.payload_mass, g = params_.gravity;
  const double l = hoist_length(q);
  const double th = q(coord::kTheta);
  const double s = std::sin(th), c = std::cos(th);
  const double xd = qdot(coord::kXa), phd = qdot(coord::kPhi), thd = qdot(coord::kTheta);
  const auto qe = q.tail(n);
  const auto qed = qdot.tail(n);
  const RitzBasis& b = basis_;

  // -Mdot qdot (mass_matrix_rate also fills ws.l11q, ws.l22q for q_e).
  mass_matrix_rate(q, qdot, ws.mass_rate, ws);
  f.noalias() = -ws.mass_rate * qdot;

  const double l1q = b.lambda1().dot(qe), l2q = b.lambda2().dot(qe), l21q = b.lambda21().dot(qe);
  const double pl = l + b.psi_tip().dot(qe);
  const double q11q = qe.dot(ws.l11q), q22q = qe.dot(ws.l22q);
  const double gp = m2 * pl + mu_ * (0.5 * l * l + l * l2q);  // int of P dm over span + payload
  const double psil2_qed = (m2 * b.psi_tip() + mu_ * l * b.lambda2()).dot(qed);
  ws.l22qd.noalias() = b.lambda22() * qed;
  ws.l33q.noalias() = b.lambda33() * qe;

  // dT/dtheta
  const double dt_dth = xd * phd * r * c * (m2 + mu_ * (l + l1q)) + xd * thd * s * gp +
                        xd * (-c) * psil2_qed;
  // dT/dl, then dT/dphi = -r dT/dl
  const double dt_dl = xd * phd * r * s * mu_ + xd * thd * (-c) * (m2 + mu_ * (l + l2q)) +
                       xd * (-s) * mu_ * b.lambda2().dot(qed) +
                       0.5 * phd * phd * (-r * r * mu_ * q11q / (l * l)) +
                       phd * (-r * mu_) * b.lambda2().dot(qed) +
                       0.5 * thd * thd * (2.0 * m2 * pl + mu_ * (l * l + 4.0 * l * l21q + q22q)) +
                       0.5 * mu_ * qed.dot(ws.l22qd);
  f(coord::kPhi) += -r * dt_dl;
  f(coord::kTheta) += dt_dth;

  // Gravity and the length-dependence of the strain energy: -(dV/dq) + K q.
  f(coord::kPhi) += -0.5 * ea_ * r * qe.dot(ws.l33q) / (l * l) -
                    g * r * c * (m2 + mu_ * (l + l2q));
  f(coord::kTheta) += -g * s * gp;

  if (n > 0) {
    // dT/dq_e
    ws.l12qd.noalias() = b.lambda12() * qed;
    auto fe = f.tail(n);
    fe += (xd * phd * r * s * mu_) * b.lambda1().transpose();
    fe += (-xd * thd * c) * (m2 * b.psi_tip() + mu_ * l * b.lambda2()).transpose();
    fe += (phd * phd * r * r * mu_) * (b.lambda1().transpose() + ws.l11q / l);
    fe += (-r * mu_ * phd) * ws.l12qd;
    fe += (thd * thd) * (m2 * pl * b.psi_tip().transpose() +
                         mu_ * (l * l * b.lambda21().transpose() + l * ws.l22q));
    fe += (g * c) * (m2 * b.psi_tip() + mu_ * l * b.lambda2()).transpose();
  }
}

void CraneModel::forward_dynamics(const VectorRef& q, const VectorRef& qdot,
                                  const Eigen::Vector2d& u, Eigen::Ref<VectorXd> qddot,
                                  Workspace& ws) const {
  const int n = modes();
  nonlinear_forces(q, qdot, ws.rhs, ws);
  ws.rhs(coord::kXa) += u(0);
  ws.rhs(coord::kPhi) += u(1);
  ws.rhs(coord::kTheta) -= params_.sway_damping * qdot(coord::kTheta);
  if (n > 0) {
    ws.rhs.tail(n).noalias() -= damping_.bottomRightCorner(n, n) * qdot.tail(n);
    ws.rhs.tail(n) -= (ea_ / hoist_length(q)) * ws.l33q;  // K q; l33q set by nonlinear_forces
  }
  mass_matrix(q, ws.mass, ws);
  ws.llt.compute(ws.mass);
  qddot = ws.rhs;
  ws.llt.solveInPlace(qddot);
}

double CraneModel::kinetic_energy(const VectorRef& q, const VectorRef& qdot, Workspace& ws) const {
  mass_matrix(q, ws.mass, ws);
  ws.rhs.noalias() = ws.mass.selfadjointView<Eigen::Upper>() * qdot;
  return 0.5 * qdot.dot(ws.rhs);
}

double CraneModel::elastic_energy(const VectorRef& q) const {
  const int n = modes();
  if (n == 0) return 0.0;
  const auto qe = q.tail(n);
  return 0.5 * ea_ / hoist_length(q) * qe.dot(basis_.lambda33() * qe);
}

double CraneModel::gravity_energy(const VectorRef& q) const {
  const int n = modes();
  const auto qe = q.tail(n);
  const double l = hoist_length(q);
  const double pl = l + basis_.psi_tip().dot(qe);
  return -params_.gravity * std::cos(q(coord::kTheta)) *
         (params_.payload_mass * pl + mu_ * (0.5 * l * l + l * basis_.lambda2().dot(qe)));
}

double CraneModel::input_power(const VectorRef& qdot, const Eigen::Vector2d& u) const {
  return u(0) * qdot(coord::kXa) + u(1) * qdot(coord::kPhi);
}

double CraneModel::dissipation_power(const VectorRef& qdot) const {
  const int n = modes();
  double p = params_.sway_damping * qdot(coord::kTheta) * qdot(coord::kTheta);
  if (n > 0) {
    const auto qed = qdot.tail(n);
    p += qed.dot(damping_.bottomRightCorner(n, n) * qed);
  }
  return p;
}

Eigen::Vector2d CraneModel::payload_position(const VectorRef& q) const {
  const double pl = hoist_length(q) + basis_.psi_tip().dot(q.tail(modes()));
  const double th = q(coord::kTheta);
  return {q(coord::kXa) - std::sin(th) * pl, std::cos(th) * pl};
}

Eigen::Vector2d CraneModel::payload_velocity(const VectorRef& q, const VectorRef& qdot) const {
  const int n = modes();
  const double pl = hoist_length(q) + basis_.psi_tip().dot(q.tail(n));
  const double pld = -params_.winch_radius * qdot(coord::kPhi) + basis_.psi_tip().dot(qdot.tail(n));
  const double th = q(coord::kTheta), thd = qdot(coord::kTheta);
  const double s = std::sin(th), c = std::cos(th);
  return {qdot(coord::kXa) - c * thd * pl - s * pld, -s * thd * pl + c * pld};
}

CableTension CraneModel::tension(const VectorRef& q, const VectorRef& qdot,
                                 const VectorRef& qddot) const {
  const int n = modes();
  const double r = params_.winch_radius, g = params_.gravity;
  const double l = hoist_length(q);
  const double th = q(coord::kTheta), thd = qdot(coord::kTheta);
  const double s = std::sin(th), c = std::cos(th);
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

#include "cranelab/analysis/linearize.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/LU>
#include <fmt/format.h>

namespace cranelab {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

std::string coordinate_name(int i, bool rate) {
  static const char* const kNames[] = {"x_a", "phi", "theta"};
  static const char* const kRates[] = {"xdot_a", "phidot", "thetadot"};
  if (i < 3) return rate ? kRates[i] : kNames[i];
  return rate ? fmt::format("qdot_e{}", i - 2) : fmt::format("q_e{}", i - 2);
}

// Q(q, qd) = f_non(q, qd) - f_non(q, 0): the forces quadratic in qd.
VectorXd quadratic_forces(const CraneModel& model, const VectorXd& q, const VectorXd& qd,
                          CraneModel::Workspace& ws) {
  VectorXd f(model.dof()), f0(model.dof());
  model.nonlinear_forces(q, qd, f, ws);
  model.nonlinear_forces(q, VectorXd::Zero(model.dof()), f0, ws);
  return f - f0;
}

}  // namespace

std::string to_string(BoundaryCondition bc) {
  switch (bc) {
    case BoundaryCondition::kFree: return "free";
    case BoundaryCondition::kHeld: return "held";
    case BoundaryCondition::kClamped: return "clamped";
  }
  return "?";
}

BoundaryCondition boundary_condition_from_string(const std::string& name) {
  if (name == "free") return BoundaryCondition::kFree;
  if (name == "held") return BoundaryCondition::kHeld;
  if (name == "clamped") return BoundaryCondition::kClamped;
  throw std::invalid_argument(
      fmt::format("boundary condition '{}': allowed are free, held, clamped", name));
}

MatrixXd potential_hessian(const CraneModel& model, const VectorRef& q) {
  const CraneParams& p = model.params();
  const int n = model.modes(), nd = model.dof();
  const double r = p.winch_radius, g = p.gravity, m2 = p.payload_mass;
  const double mu = model.mass_per_length(), ea = model.axial_stiffness();
  const double l = model.hoist_length(q);
  const double s = std::sin(q(coord::kTheta)), c = std::cos(q(coord::kTheta));
  const RitzBasis& basis = model.basis();
  const VectorXd qe = q.tail(n);
  const VectorXd lam_qe = basis.lambda33() * qe;
  const double lam2_qe = n > 0 ? basis.lambda2().dot(qe) : 0.0;
  const double psi_qe = n > 0 ? basis.psi_tip().dot(qe) : 0.0;
  // V_g = -g c G(l, q_e),  G = m2 (l + Psi_l q_e) + mu (l^2/2 + l Lambda_2 q_e);
  // V_e = EA q_e' Lambda_33 q_e / (2 l);  dl/dphi = -r.
  const double G = m2 * (l + psi_qe) + mu * (0.5 * l * l + l * lam2_qe);
  const double dG_dl = m2 + mu * (l + lam2_qe);

  MatrixXd h = MatrixXd::Zero(nd, nd);
  const int ph = coord::kPhi, th = coord::kTheta, e0 = coord::kQe;
  h(ph, ph) = -g * c * mu * r * r + ea * r * r * qe.dot(lam_qe) / (l * l * l);
  h(ph, th) = h(th, ph) = -g * s * r * dG_dl;
  h(th, th) = g * c * G;
  if (n > 0) {
    const VectorXd h_pe = (g * c * r * mu) * basis.lambda2().transpose() + (ea * r / (l * l)) * lam_qe;
    const VectorXd h_te = g * s * (m2 * basis.psi_tip() + mu * l * basis.lambda2()).transpose();
    h.block(ph, e0, 1, n) = h_pe.transpose();
    h.block(e0, ph, n, 1) = h_pe;
    h.block(th, e0, 1, n) = h_te.transpose();
    h.block(e0, th, n, 1) = h_te;
    h.block(e0, e0, n, n) = (ea / l) * basis.lambda33();
  }
  return h;
}

SecondOrderLinearization linearize_second_order(const CraneModel& model, const VectorRef& q_in,
                                                const VectorRef& qd_in, const Eigen::Vector2d& u) {
  const int nd = model.dof();
  if (q_in.size() != nd || qd_in.size() != nd)
    throw std::invalid_argument(fmt::format("linearize: q and qdot need {} entries (3 + modes), got {} and {}",
                                            nd, q_in.size(), qd_in.size()));
  const VectorXd q = q_in, qd = qd_in;
  CraneModel::Workspace ws = model.make_workspace();
  SecondOrderLinearization out;
  out.mass.resize(nd, nd);
  model.mass_matrix(q, out.mass, ws);
  out.qddot.resize(nd);
  model.forward_dynamics(q, qd, u, out.qddot, ws);
  out.input = MatrixXd::Zero(nd, 2);
  out.input(coord::kXa, 0) = 1.0;
  out.input(coord::kPhi, 1) = 1.0;

  out.stiffness = potential_hessian(model, q);
  MatrixXd dm(nd, nd);
  for (int i = 0; i < nd; ++i) {
    model.mass_matrix_rate(q, VectorXd::Unit(nd, i), dm, ws);  // dM/dq_i, exact
    out.stiffness.col(i) += dm * out.qddot;
  }
  out.damping = model.damping_matrix();

  const double qd_scale = qd.cwiseAbs().maxCoeff();
  if (qd_scale > 0.0) {
    // Q is exactly quadratic in qd: central differences of any step are exact up to rounding.
    const double h = std::max(1.0, qd_scale);
    for (int j = 0; j < nd; ++j) {
      const VectorXd e = VectorXd::Unit(nd, j) * h;
      out.damping.col(j) -= (quadratic_forces(model, q, qd + e, ws) - quadratic_forces(model, q, qd - e, ws)) / (2 * h);
    }
    // dQ/dq in closed form: Q = -Mdot qd + 1/2 [qd' dM/dq_l qd]_l, so with M2(v, w) the second
    // derivative of M along v and w (mass_matrix_second_rate),
    //   dQ_l/dq_m = -[M2(qd, e_m) qd]_l + 1/2 qd' M2(e_l, e_m) qd.
    MatrixXd m2(nd, nd);
    for (int m = 0; m < nd; ++m) {
      const VectorXd em = VectorXd::Unit(nd, m);
      model.mass_matrix_second_rate(q, qd, em, m2);
      VectorXd dq_col = -(m2 * qd);
      for (int l = 0; l < nd; ++l) {
        model.mass_matrix_second_rate(q, VectorXd::Unit(nd, l), em, m2);
        dq_col(l) += 0.5 * qd.dot(m2 * qd);
      }
      out.stiffness.col(m) -= dq_col;
    }
  }
  return out;
}

LinearModel apply_boundary_conditions(const SecondOrderLinearization& lin, BoundaryCondition trolley,
                                      BoundaryCondition winch) {
  const int nd = static_cast<int>(lin.mass.rows());
  const BoundaryCondition bc[2] = {trolley, winch};
  LinearModel out;
  out.trolley = trolley;
  out.winch = winch;
  std::vector<int> dyn, held;
  for (int i = 0; i < nd; ++i) {
    const BoundaryCondition b = i < 2 ? bc[i] : BoundaryCondition::kFree;
    if (b == BoundaryCondition::kClamped) continue;
    out.coordinates.push_back(i);
    (b == BoundaryCondition::kHeld ? held : dyn).push_back(i);
  }
  const int nr = static_cast<int>(out.coordinates.size());
  std::vector<int> force_inputs;  // columns of lin.input that remain inputs
  for (int k = 0; k < 2; ++k)
    if (bc[k] == BoundaryCondition::kFree) force_inputs.push_back(k);
  const int nf = static_cast<int>(force_inputs.size()), nh = static_cast<int>(held.size());

  for (int i : out.coordinates) out.states.push_back(coordinate_name(i, false));
  for (int i : out.coordinates) out.states.push_back(coordinate_name(i, true));
  for (int k : force_inputs) out.inputs.push_back(k == 0 ? "f" : "tau");
  for (int i : held) out.inputs.push_back(i == 0 ? "xddot_a" : "phiddot");

  auto pos = [&](int coordinate) {  // index of a coordinate within the retained ones
    for (int k = 0; k < nr; ++k)
      if (out.coordinates[k] == coordinate) return k;
    return -1;
  };
  out.a = MatrixXd::Zero(2 * nr, 2 * nr);
  out.b = MatrixXd::Zero(2 * nr, nf + nh);
  out.a.topRightCorner(nr, nr).setIdentity();
  for (int k = 0; k < nh; ++k) out.b(nr + pos(held[k]), nf + k) = 1.0;

  const int ndyn = static_cast<int>(dyn.size());
  if (ndyn > 0) {
    MatrixXd m_dd(ndyn, ndyn), rhs = MatrixXd::Zero(ndyn, 2 * nr + nf + nh);
    for (int a = 0; a < ndyn; ++a) {
      for (int b = 0; b < ndyn; ++b) m_dd(a, b) = lin.mass(dyn[a], dyn[b]);
      for (int b = 0; b < nr; ++b) {
        rhs(a, b) = -lin.stiffness(dyn[a], out.coordinates[b]);
        rhs(a, nr + b) = -lin.damping(dyn[a], out.coordinates[b]);
      }
      for (int k = 0; k < nf; ++k) rhs(a, 2 * nr + k) = lin.input(dyn[a], force_inputs[k]);
      for (int k = 0; k < nh; ++k) rhs(a, 2 * nr + nf + k) = -lin.mass(dyn[a], held[k]);
    }
    const MatrixXd sol = m_dd.partialPivLu().solve(rhs);
    for (int a = 0; a < ndyn; ++a) {
      const int row = nr + pos(dyn[a]);
      out.a.row(row) = sol.row(a).head(2 * nr);
      out.b.row(row) = sol.row(a).tail(nf + nh);
    }
  }
  return out;
}

LinearModel linearize(const CraneModel& model, const VectorRef& q, const VectorRef& qdot,
                      const Eigen::Vector2d& u, BoundaryCondition trolley, BoundaryCondition winch) {
  return apply_boundary_conditions(linearize_second_order(model, q, qdot, u), trolley, winch);
}

LinearModel linearize(const CraneModel& model, const VectorRef& q, const VectorRef& qdot,
                      const Eigen::Vector2d& u) {
  return linearize(model, q, qdot, u, BoundaryCondition::kFree, BoundaryCondition::kFree);
}

}  // namespace cranelab

#include "cranelab/analysis/positive_real.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <fmt/format.h>

#include "cranelab/analysis/linearize.h"

namespace cranelab {

using Eigen::MatrixXcd;
using Eigen::MatrixXd;

MatrixXcd frequency_response(const StateSpace& sys, std::complex<double> s) {
  const int n = static_cast<int>(sys.a.rows());
  MatrixXcd si_a = -sys.a.cast<std::complex<double>>();
  si_a.diagonal().array() += s;
  MatrixXcd g = sys.c.cast<std::complex<double>>() *
                si_a.partialPivLu().solve(sys.b.cast<std::complex<double>>());
  if (sys.d.size() > 0) g += sys.d.cast<std::complex<double>>();
  (void)n;
  return g;
}

PositiveRealResult check_positive_real(const StateSpace& sys, const PositiveRealOptions& o) {
  if (sys.c.rows() != sys.b.cols())
    throw std::invalid_argument(fmt::format(
        "positive realness needs a square G: {} outputs, {} inputs", sys.c.rows(), sys.b.cols()));
  if (!(o.omega_min > 0.0) || !(o.omega_max > o.omega_min) || o.omega_points < 2)
    throw std::invalid_argument(fmt::format("positive realness: frequency grid [{}, {}] rad/s with {} points "
                                            "needs 0 < omega_min < omega_max and >= 2 points",
                                            o.omega_min, o.omega_max, o.omega_points));
  const Eigen::VectorXcd lam = Eigen::EigenSolver<MatrixXd>(sys.a, false).eigenvalues();
  const double lam_max = lam.size() ? lam.cwiseAbs().maxCoeff() : 1.0;
  double smallest = std::numeric_limits<double>::infinity();
  for (int k = 0; k < lam.size(); ++k)
    if (std::abs(lam(k)) > 1e-9 * lam_max) smallest = std::min(smallest, std::abs(lam(k)));
  if (!std::isfinite(smallest)) smallest = 1.0;
  PositiveRealResult r;
  r.sigma = o.sigma > 0.0 ? o.sigma : 1e-4 * smallest;
  for (int k = 0; k < lam.size(); ++k)
    if (lam(k).real() > 0.5 * r.sigma) r.unstable = true;

  std::vector<double> omegas;
  omegas.push_back(0.0);
  for (int i = 0; i < o.omega_points; ++i)
    omegas.push_back(o.omega_min * std::pow(o.omega_max / o.omega_min, i / (o.omega_points - 1.0)));
  // Near a lightly damped pole the Hermitian part varies on the scale max(sigma, |Re lambda|).
  for (int k = 0; k < lam.size(); ++k) {
    if (lam(k).imag() <= 0.0) continue;
    const double w = lam(k).imag(), width = std::max(r.sigma, std::abs(lam(k).real()));
    for (double f : {0.0, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0}) {
      omegas.push_back(w + f * width);
      if (w - f * width > 0.0) omegas.push_back(w - f * width);
    }
  }
  r.min_eigenvalue = r.min_normalized = std::numeric_limits<double>::infinity();
  for (double w : omegas) {
    const MatrixXcd g = frequency_response(sys, {r.sigma, w});
    const MatrixXcd h = g + g.adjoint();
    const double e = Eigen::SelfAdjointEigenSolver<MatrixXcd>(h, Eigen::EigenvaluesOnly).eigenvalues()(0);
    const double norm = g.norm();
    if (e < r.min_eigenvalue) {
      r.min_eigenvalue = e;
      r.omega_at_min = w;
    }
    const double en = norm > 0.0 ? e / norm : 0.0;
    if (en < r.min_normalized) {
      r.min_normalized = en;
      r.omega_at_min_normalized = w;
    }
  }
  r.positive_real = !r.unstable && r.min_normalized >= -o.tolerance;
  return r;
}

StateSpace mu_tip_linear_map(const CraneModel& model, double phi, double mu, FlexJacobianForm form,
                             bool compensate_gravity) {
  const HangingEquilibrium eq = model.hanging_equilibrium(phi);
  const int nd = model.dof();
  const Eigen::VectorXd qd0 = Eigen::VectorXd::Zero(nd);
  SecondOrderLinearization lin =
      linearize_second_order(model, eq.q, qd0, Eigen::Vector2d(0.0, eq.holding_torque));
  // Gravity compensation u = f_hat - G_r(q), G_r = [0, -dV/dphi] (3.3): the winch row loses the
  // potential's stiffness, dG_r/dq = -[0; H_phi,:].
  if (compensate_gravity) lin.stiffness.row(coord::kPhi) -= potential_hessian(model, eq.q).row(coord::kPhi);
  const PayloadJacobians jac(model.params());
  const Eigen::Matrix2d jr = jac.rigid(eq.q);
  lin.input = lin.input * jr.transpose();  // f_hat = J_rigid' tau_hat_c
  const LinearModel lm = apply_boundary_conditions(lin, BoundaryCondition::kFree, BoundaryCondition::kFree);
  FlexJacobian jf;
  jac.scaled_flex(eq.q, mu, form, jf);
  StateSpace sys;
  sys.a = lm.a;
  sys.b = lm.b;
  sys.c = MatrixXd::Zero(2, 2 * nd);
  sys.c.block(0, nd, 2, 2) = jr;
  sys.c.block(0, nd + 2, 2, nd - 2) = jf;
  sys.d = MatrixXd::Zero(2, 2);
  return sys;
}

MuAnalysis analyze_mu(const CraneModel& model, const MuAnalysisOptions& o) {
  const CraneParams& p = model.params();
  const double lmin = o.min_length > 0.0 ? o.min_length : 0.2 * p.nominal_length;
  if (!(lmin < p.nominal_length) || o.length_points < 1)
    throw std::invalid_argument(fmt::format(
        "mu analysis: min_length = {} m must be in (0, L = {} m), length_points = {} >= 1", lmin,
        p.nominal_length, o.length_points));
  if (o.mu_points < 2)
    throw std::invalid_argument(fmt::format("mu analysis: mu_points = {}: need >= 2", o.mu_points));
  if (!(o.margin >= 0.0 && o.margin < 1.0))
    throw std::invalid_argument(fmt::format("mu analysis: margin = {}: allowed [0, 1)", o.margin));
  MuAnalysis out;
  out.margin = o.margin;
  for (int j = 0; j < o.length_points; ++j) {
    const double l = o.length_points == 1 ? p.nominal_length
                                          : lmin + (p.nominal_length - lmin) * j / (o.length_points - 1.0);
    out.phis.push_back((p.nominal_length - l) / p.winch_radius);
  }
  auto evaluate = [&](double mu) {
    MuScanPoint pt;
    pt.mu = mu;
    pt.min_eigenvalue = pt.min_normalized = std::numeric_limits<double>::infinity();
    pt.positive_real = true;
    for (double phi : out.phis) {
      const PositiveRealResult r = check_positive_real(
          mu_tip_linear_map(model, phi, mu, FlexJacobianForm::kConsistent, o.compensate_gravity), o.pr);
      pt.positive_real = pt.positive_real && r.positive_real;
      pt.min_eigenvalue = std::min(pt.min_eigenvalue, r.min_eigenvalue);
      if (r.min_normalized < pt.min_normalized) {
        pt.min_normalized = r.min_normalized;
        pt.phi_at_min = phi;
        pt.omega_at_min = r.omega_at_min_normalized;
      }
    }
    return pt;
  };
  for (int i = 0; i < o.mu_points; ++i) out.scan.push_back(evaluate(static_cast<double>(i) / (o.mu_points - 1)));
  // mu_max: the end of the first PR run starting at mu = 0, refined by bisection.
  if (!out.scan.front().positive_real) {
    out.mu_max = std::numeric_limits<double>::quiet_NaN();
    out.mu_recommended = std::numeric_limits<double>::quiet_NaN();
    return out;
  }
  std::size_t last = 0;
  while (last + 1 < out.scan.size() && out.scan[last + 1].positive_real) ++last;
  if (last + 1 == out.scan.size()) {
    out.mu_max = 1.0;
  } else {
    double lo = out.scan[last].mu, hi = out.scan[last + 1].mu;
    for (int it = 0; it < 30; ++it) {  // 2^-30 of the grid step
      const double mid = 0.5 * (lo + hi);
      (evaluate(mid).positive_real ? lo : hi) = mid;
    }
    out.mu_max = lo;
  }
  out.mu_recommended = std::max(0.0, out.mu_max - o.margin);
  return out;
}

}  // namespace cranelab

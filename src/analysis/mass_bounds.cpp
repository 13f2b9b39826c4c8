#include "cranelab/analysis/mass_bounds.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>

namespace cranelab {
namespace {

// Ascending eigenvalues of a symmetric 2 x 2 matrix, closed form (no iteration, exact to rounding).
Eigen::Vector2d sym_eig2(const Eigen::Matrix2d& m) {
  const double mean = 0.5 * (m(0, 0) + m(1, 1));
  const double half_diff = 0.5 * (m(0, 0) - m(1, 1));
  const double off = 0.5 * (m(0, 1) + m(1, 0));
  const double rad = std::hypot(half_diff, off);
  return {mean - rad, mean + rad};
}

Eigen::VectorXd interior_grid(double lo, double hi, int n) {
  Eigen::VectorXd g(n);
  for (int i = 0; i < n; ++i) g(i) = lo + (hi - lo) * (i + 1.0) / (n + 1.0);
  return g;
}

struct Box {
  double theta_lo, theta_hi, phi_lo, phi_hi;
};

// Maximises f over the closed box from (theta, phi) by a projected compass search: try +-step along
// each axis, move to the best improvement, halve the steps when none improves. f is smooth except
// where the two eigenvalues cross, where the largest one is still continuous, so this converges to
// a local maximum (or a boundary point) of the continuous function, not only of the grid.
ExtremeEigenvalue compass_max(const std::function<double(double, double)>& f, double theta, double phi,
                              double step_theta, double step_phi, const Box& box, long& evals) {
  double best = f(theta, phi);
  ++evals;
  const double tol_theta = 1e-12 * (box.theta_hi - box.theta_lo);
  const double tol_phi = 1e-12 * (box.phi_hi - box.phi_lo);
  while (step_theta > tol_theta || step_phi > tol_phi) {
    double cand_best = best, cand_t = theta, cand_p = phi;
    const std::array<std::array<double, 2>, 4> dirs{{{1, 0}, {-1, 0}, {0, 1}, {0, -1}}};
    for (const auto& d : dirs) {
      const double t = std::clamp(theta + d[0] * step_theta, box.theta_lo, box.theta_hi);
      const double p = std::clamp(phi + d[1] * step_phi, box.phi_lo, box.phi_hi);
      const double v = f(t, p);
      ++evals;
      if (v > cand_best) {
        cand_best = v;
        cand_t = t;
        cand_p = p;
      }
    }
    if (cand_best > best) {
      best = cand_best;
      theta = cand_t;
      phi = cand_p;
    } else {
      step_theta *= 0.5;
      step_phi *= 0.5;
    }
  }
  return {best, theta, phi};
}

// Maximum of f over the range: its values v(i, j) = f(th(i), ph(j)) on the grid, then refinement
// from the best discrete local maxima.
ExtremeEigenvalue find_max(const std::function<double(double, double)>& f, const Eigen::MatrixXd& v,
                           const Eigen::VectorXd& th, const Eigen::VectorXd& ph, const Box& box,
                           bool refine, long& evals) {
  const int n = static_cast<int>(th.size()), m = static_cast<int>(ph.size());

  struct Cand {
    double value;
    int i, j;
  };
  std::vector<Cand> cands;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) {
      bool is_max = true;
      for (int di = -1; di <= 1 && is_max; ++di)
        for (int dj = -1; dj <= 1; ++dj) {
          const int a = i + di, b = j + dj;
          if ((di || dj) && a >= 0 && a < n && b >= 0 && b < m && v(a, b) > v(i, j)) {
            is_max = false;
            break;
          }
        }
      if (is_max) cands.push_back({v(i, j), i, j});
    }
  std::sort(cands.begin(), cands.end(), [](const Cand& a, const Cand& b) { return a.value > b.value; });

  ExtremeEigenvalue best{cands.front().value, th(cands.front().i), ph(cands.front().j)};
  if (!refine) return best;
  // Each discrete local maximum within the few best is a basin of its own; refining the best four
  // guards against a flat ridge where the grid's best is not the continuum's best.
  constexpr int kRefineStarts = 4;
  const double dt = (box.theta_hi - box.theta_lo) / (n + 1.0);
  const double dp = (box.phi_hi - box.phi_lo) / (m + 1.0);
  for (int k = 0; k < std::min<int>(kRefineStarts, static_cast<int>(cands.size())); ++k) {
    const ExtremeEigenvalue e = compass_max(f, th(cands[k].i), ph(cands[k].j), dt, dp, box, evals);
    if (e.value > best.value) best = e;
  }
  return best;
}

}  // namespace

void MassBoundsOptions::validate() const {
  if (theta_points < 3)
    throw std::invalid_argument(
        fmt::format("mass bounds theta_points = {}: need at least 3 grid points", theta_points));
  if (phi_points < 3)
    throw std::invalid_argument(
        fmt::format("mass bounds phi_points = {}: need at least 3 grid points", phi_points));
}

MassMatrixDerivatives mass_matrix_derivatives(const CraneParams& p, double phi, double theta) {
  const double r = p.winch_radius, m2 = p.payload_mass, mu = p.cable_mass_per_length();
  const double l = p.nominal_length - r * phi;
  const double s = std::sin(theta), c = std::cos(theta);
  const double a = m2 + mu * l;
  // M13^2 / M33 = c^2 (m2 l + mu l^2/2)^2 / (m2 l^2 + mu l^3/3) with the l^2 cancelled, so the
  // form stays exact at l = 0 (cable fully wound).
  const double half = m2 + 0.5 * mu * l, third = m2 + mu * l / 3.0;
  const double m2e = half * half / third;
  // d(m2e)/dl = 2 (a M33 - B^2) B / M33^2 with a M33 - B^2 = l^3 (mu m2/3 + mu^2 l/12), again with
  // the powers of l cancelled (no subtraction of nearly equal numbers).
  const double dm2e_dl = 2.0 * half * (mu * m2 / 3.0 + mu * mu * l / 12.0) / (third * third);
  const double m11 = p.trolley_mass + p.winch_mass + m2 + mu * p.nominal_length;
  const double m22 = r * r * (0.5 * p.winch_mass + m2 + mu * p.nominal_length) + p.winch_inertia;

  MassMatrixDerivatives out;
  out.m_bar << m11 - c * c * m2e, r * s * a, r * s * a, m22;
  out.d_theta << 2.0 * s * c * m2e, r * c * a, r * c * a, 0.0;
  // dl/dphi = -r.
  out.d_phi << r * c * c * dm2e_dl, -r * r * s * mu, -r * r * s * mu, 0.0;
  return out;
}

Eigen::Matrix2d to_rho_coordinates(const Eigen::Matrix2d& m, double winch_radius) {
  const Eigen::Vector2d j_inv(1.0, -1.0 / winch_radius);  // J_ra0^-1 = diag(1, -1/r)
  return j_inv.asDiagonal() * m * j_inv.asDiagonal();
}

MassBoundsPoint mass_bounds_at(const CraneParams& p, double phi, double theta) {
  const MassMatrixDerivatives d = mass_matrix_derivatives(p, phi, theta);
  MassBoundsPoint out;
  out.min_eig_mbar = sym_eig2(d.m_bar)(0);
  out.eig_dmbar_dtheta = sym_eig2(d.d_theta);
  out.eig_dmbar_dphi = sym_eig2(d.d_phi);
  out.eig_dmrho_dtheta = sym_eig2(to_rho_coordinates(d.d_theta, p.winch_radius));
  out.eig_dmrho_dphi = sym_eig2(to_rho_coordinates(d.d_phi, p.winch_radius));
  return out;
}

Eigen::VectorXd mass_bounds_theta_grid(const MassBoundsOptions& o) {
  o.validate();
  return interior_grid(-0.5 * std::numbers::pi, 0.5 * std::numbers::pi, o.theta_points);
}

Eigen::VectorXd mass_bounds_phi_grid(const CraneParams& p, const MassBoundsOptions& o) {
  o.validate();
  return interior_grid(0.0, p.nominal_length / p.winch_radius, o.phi_points);
}

MassBounds compute_mass_bounds(const CraneParams& p, const MassBoundsOptions& o) {
  p.validate();
  o.validate();
  const Eigen::VectorXd th = mass_bounds_theta_grid(o);
  const Eigen::VectorXd ph = mass_bounds_phi_grid(p, o);
  const Box box{-0.5 * std::numbers::pi, 0.5 * std::numbers::pi, 0.0, p.nominal_length / p.winch_radius};

  MassBounds out;
  // Every field on the grid from one pass (the nine extremes below share it); only the
  // refinements evaluate again.
  const int n = static_cast<int>(th.size()), m = static_cast<int>(ph.size());
  std::vector<MassBoundsPoint> grid(static_cast<size_t>(n) * m);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < m; ++j) grid[static_cast<size_t>(i) * m + j] = mass_bounds_at(p, ph(j), th(i));
  long evals = static_cast<long>(n) * m;
  using Getter = std::function<double(const MassBoundsPoint&)>;
  Eigen::MatrixXd values(n, m);
  auto max_of = [&](const Getter& g) {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < m; ++j) values(i, j) = g(grid[static_cast<size_t>(i) * m + j]);
    return find_max([&](double t, double f) { return g(mass_bounds_at(p, f, t)); }, values, th, ph,
                    box, o.refine, evals);
  };
  auto min_of = [&](const Getter& g) {
    ExtremeEigenvalue e = max_of([&](const MassBoundsPoint& x) { return -g(x); });
    e.value = -e.value;
    return e;
  };
  out.min_eig_mbar = min_of([](const MassBoundsPoint& x) { return x.min_eig_mbar; });
  out.max_eig_dmbar_dtheta = max_of([](const MassBoundsPoint& x) { return x.eig_dmbar_dtheta(1); });
  out.min_eig_dmbar_dtheta = min_of([](const MassBoundsPoint& x) { return x.eig_dmbar_dtheta(0); });
  out.max_eig_dmbar_dphi = max_of([](const MassBoundsPoint& x) { return x.eig_dmbar_dphi(1); });
  out.min_eig_dmbar_dphi = min_of([](const MassBoundsPoint& x) { return x.eig_dmbar_dphi(0); });
  out.max_eig_dmrho_dtheta = max_of([](const MassBoundsPoint& x) { return x.eig_dmrho_dtheta(1); });
  out.min_eig_dmrho_dtheta = min_of([](const MassBoundsPoint& x) { return x.eig_dmrho_dtheta(0); });
  out.max_eig_dmrho_dphi = max_of([](const MassBoundsPoint& x) { return x.eig_dmrho_dphi(1); });
  out.min_eig_dmrho_dphi = min_of([](const MassBoundsPoint& x) { return x.eig_dmrho_dphi(0); });

  // s' (dM/dq_i qdot_i) s <= delta_i |qdot_i| |s|^2 for both signs of qdot_i needs
  // delta_i >= max(lambda_max, -lambda_min) (docs/analysis.md).
  auto delta = [](const ExtremeEigenvalue& hi, const ExtremeEigenvalue& lo) {
    return std::max({hi.value, -lo.value, 0.0});
  };
  out.delta_theta = delta(out.max_eig_dmbar_dtheta, out.min_eig_dmbar_dtheta);
  out.delta_phi = delta(out.max_eig_dmbar_dphi, out.min_eig_dmbar_dphi);
  out.delta_theta_rho = delta(out.max_eig_dmrho_dtheta, out.min_eig_dmrho_dtheta);
  out.delta_phi_rho = delta(out.max_eig_dmrho_dphi, out.min_eig_dmrho_dphi);
  out.evaluations = evals;
  return out;
}

}  // namespace cranelab

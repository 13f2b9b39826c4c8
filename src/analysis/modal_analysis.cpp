#include "cranelab/analysis/modal_analysis.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

namespace cranelab {

ModalResult modal_analysis(const LinearModel& model, double zero_tolerance) {
  using Eigen::MatrixXd;
  const int n = static_cast<int>(model.a.rows());
  ModalResult out;
  // Deflate exact zero rows / columns first: a free trolley (x_a appears nowhere) and held
  // coordinates (double integrators) are Jordan blocks at 0, which an eigen-solver would split into
  // spurious +-sqrt(eps |A|) eigenvalues. A zero column i: e_i is an eigenvector (lambda = 0) and the
  // other eigenvalues are those of A without row and column i; a zero row likewise.
  std::vector<int> keep(n);
  for (int i = 0; i < n; ++i) keep[i] = i;
  struct Removed {
    int index;
    bool column;
  };
  std::vector<Removed> removed;
  // Exact zeros: these entries are structural (no x_a dependence, the held rows), computed as 0.
  const double thresh = 0.0;
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t k = 0; k < keep.size(); ++k) {
      const int i = keep[k];
      double row = 0.0, col = 0.0;
      for (int j : keep) {
        row = std::max(row, std::abs(model.a(i, j)));
        col = std::max(col, std::abs(model.a(j, i)));
      }
      if (row <= thresh || col <= thresh) {
        removed.push_back({i, col <= thresh});
        keep.erase(keep.begin() + static_cast<long>(k));
        ++out.zero_eigenvalues;
        changed = true;
        break;
      }
    }
  }
  const int m = static_cast<int>(keep.size());
  if (m == 0) return out;
  MatrixXd a(m, m);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < m; ++j) a(i, j) = model.a(keep[i], keep[j]);
  Eigen::EigenSolver<MatrixXd> es(a);
  if (es.info() != Eigen::Success) throw std::runtime_error("modal analysis: eigen-solver failed");
  const Eigen::VectorXcd lam = es.eigenvalues();
  const double lam_max = lam.cwiseAbs().maxCoeff();
  const double tol = zero_tolerance > 0.0 ? zero_tolerance : 1e-9 * lam_max;
  const int npos = static_cast<int>(model.coordinates.size());
  for (int k = 0; k < m; ++k) {
    const std::complex<double> l = lam(k);
    if (std::abs(l) < tol) {
      ++out.zero_eigenvalues;
      continue;
    }
    // Relative to |lambda|: the solver's rounding of a real pair's imaginary part.
    if (std::abs(l.imag()) <= 1e-12 * std::abs(l)) {
      out.real_poles.push_back(l.real());
      continue;
    }
    if (l.imag() < 0.0) continue;  // one per conjugate pair
    Mode mode;
    mode.eigenvalue = l;
    mode.frequency_rad_s = std::abs(l);
    mode.damping_ratio = -l.real() / std::abs(l);
    // Full eigenvector: removed rows have v_i = 0 (lambda != 0); removed columns are recovered in
    // reverse order from lambda v_i = sum_j A_ij v_j.
    Eigen::VectorXcd v = Eigen::VectorXcd::Zero(n);
    const Eigen::VectorXcd vr = es.eigenvectors().col(k);
    for (int i = 0; i < m; ++i) v(keep[i]) = vr(i);
    for (auto it = removed.rbegin(); it != removed.rend(); ++it) {
      if (!it->column) continue;
      std::complex<double> acc = 0.0;
      for (int j = 0; j < n; ++j) acc += model.a(it->index, j) * v(j);
      v(it->index) = acc / l;
    }
    Eigen::VectorXcd shape = v.head(npos);
    int imax = 0;
    shape.cwiseAbs().maxCoeff(&imax);
    if (std::abs(shape(imax)) > 0.0) shape /= shape(imax);
    mode.shape = shape;
    out.modes.push_back(mode);
  }
  std::sort(out.modes.begin(), out.modes.end(),
            [](const Mode& x, const Mode& y) { return x.frequency_rad_s < y.frequency_rad_s; });
  std::sort(out.real_poles.begin(), out.real_poles.end());
  return out;
}

std::vector<double> axial_continuum_frequencies(const CraneParams& p, double l, int count) {
  if (!(l > 0.0))
    throw std::invalid_argument(fmt::format("continuum bar: free length {} m must be > 0", l));
  const double mu = p.cable_mass_per_length();
  if (!(mu > 0.0))
    throw std::invalid_argument("continuum bar: plant.cable_density must be > 0 (a massless bar has no axial wave)");
  const double alpha = mu * l / p.payload_mass;
  const double wave_speed = std::sqrt(p.cable_youngs_modulus / p.cable_density);
  std::vector<double> out;
  for (int k = 1; k <= count; ++k) {
    // f(beta) = beta sin(beta) - alpha cos(beta): same roots as beta tan(beta) = alpha on the
    // branch, increasing from -alpha (or below) to > 0, no pole. Bisection to the last bit.
    double lo = (k - 1) * std::numbers::pi, hi = lo + 0.5 * std::numbers::pi;
    auto f = [&](double b) { return b * std::sin(b) - alpha * std::cos(b); };
    const double sign_lo = f(lo) < 0 ? -1.0 : 1.0;
    for (int it = 0; it < 200 && hi - lo > 4e-16 * hi; ++it) {
      const double mid = 0.5 * (lo + hi);
      (f(mid) * sign_lo < 0 ? hi : lo) = mid;
    }
    out.push_back(0.5 * (lo + hi) * wave_speed / l);
  }
  return out;
}

}  // namespace cranelab

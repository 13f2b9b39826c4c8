#include "reference_crane.h"

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/AutoDiff>

namespace cranelab::reference {
namespace {

// D1: one directional derivative. D2: a directional derivative of D1 quantities (nested), used as
// inner = time along qdot (or x), outer = along a direction in q.
using D1 = Eigen::AutoDiffScalar<Eigen::Matrix<double, 1, 1>>;
using D2 = Eigen::AutoDiffScalar<Eigen::Matrix<D1, 1, 1>>;

D1 d1(double v, double d) { return D1(v, Eigen::Matrix<double, 1, 1>(d)); }
D2 d2(const D1& v, const D1& d) { return D2(v, Eigen::Matrix<D1, 1, 1>(d)); }
double val(const D1& a) { return a.value(); }
double der(const D1& a) { return a.derivatives()(0); }

struct Geometry {
  double r, L;
  int n;
};

double plain(double a) { return a; }
double plain(const D1& a) { return a.value(); }
double plain(const D2& a) { return a.value().value(); }

// sin(pi y) with the argument reduced exactly by the nearest integer n, sin(pi (n + t)) =
// (-1)^n sin(pi t), so the basis is exactly zero where it should be (Psi_l = 1, 0, -1, 0, ...).
template <class S>
S sin_pi(const S& y) {
  using std::sin;
  const double n = std::round(plain(y));
  const S s = sin(std::numbers::pi * (y - n));
  return (static_cast<long long>(n) % 2 == 0) ? s : S(-s);
}

// Position of the material element x (thesis (2.2)); also returns the elastic displacement u.
template <class S>
void element(const Geometry& g, const std::vector<S>& q, const S& x, S& r1, S& r2, S& u) {
  using std::cos;
  using std::sin;
  const S phi = q[1];
  const S l = g.L - g.r * phi;
  const S xh = x - g.r * phi;
  const S ratio = xh / l;  // exactly 1 at the payload (x = L)
  u = S(0.0 * xh);
  for (int k = 1; k <= g.n; ++k) u = S(u + sin_pi(S((0.5 * k) * ratio)) * q[2 + k]);
  const S P = xh + u;
  r1 = q[0] - sin(q[2]) * P;
  r2 = cos(q[2]) * P;
}

}  // namespace

void gauss_legendre_01(int n, Eigen::VectorXd& nodes, Eigen::VectorXd& weights) {
  // Jacobi matrix of the Legendre recurrence: off-diagonal b_k = k / sqrt(4 k^2 - 1).
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(n, n);
  for (int k = 1; k < n; ++k) {
    const double b = k / std::sqrt(4.0 * k * k - 1.0);
    jac(k, k - 1) = b;
    jac(k - 1, k) = b;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(jac);
  nodes.resize(n);
  weights.resize(n);
  for (int i = 0; i < n; ++i) {
    double z = es.eigenvalues()(i);
    double dp = 1.0;
    for (int it = 0; it < 3; ++it) {  // Newton polish
      double p0 = 1.0, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      if (n == 1) p0 = 1.0;
      dp = n * (p0 - z * p1) / (1.0 - z * z);
      z -= p1 / dp;
    }
    double p0 = 1.0, p1 = z;
    for (int k = 2; k <= n; ++k) {
      const double p2 = ((2.0 * k - 1.0) * z * p1 - (k - 1.0) * p0) / k;
      p0 = p1;
      p1 = p2;
    }
    if (n == 1) p0 = 1.0;
    dp = n * (p0 - z * p1) / (1.0 - z * z);
    nodes(i) = 0.5 * (z + 1.0);
    weights(i) = 0.5 * 2.0 / ((1.0 - z * z) * dp * dp);
  }
}

ReferenceCrane::ReferenceCrane(const CraneParams& p, int quad_nodes)
    : n_(p.modes),
      m1_(p.trolley_mass),
      m2_(p.payload_mass),
      mw_(p.winch_mass),
      jm_(p.winch_inertia),
      r_(p.winch_radius),
      e_(p.cable_youngs_modulus),
      rho_(p.cable_density),
      area_(std::numbers::pi * p.cable_radius * p.cable_radius),
      L_(p.nominal_length),
      g_(p.gravity) {
  mu_ = rho_ * area_;
  ea_ = e_ * area_;
  gauss_legendre_01(quad_nodes, xi_, w_);
}

Eigen::Vector2d ReferenceCrane::position(const Eigen::VectorXd& q, double x) const {
  const Geometry geo{r_, L_, n_};
  std::vector<double> qq(q.data(), q.data() + q.size());
  double r1, r2, u;
  element(geo, qq, x, r1, r2, u);
  return {r1, r2};
}

Eigen::Vector2d ReferenceCrane::velocity(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot,
                                         double x) const {
  const Geometry geo{r_, L_, n_};
  std::vector<D1> qq(dof());
  for (int k = 0; k < dof(); ++k) qq[k] = d1(q(k), qdot(k));
  D1 r1, r2, u;
  element(geo, qq, d1(x, 0.0), r1, r2, u);
  return {der(r1), der(r2)};
}

double ReferenceCrane::kinetic_energy(const Eigen::VectorXd& q, const Eigen::VectorXd& qdot) const {
  const double phi = q(1), l = L_ - r_ * phi;
  double t = 0.0;
  for (int j = 0; j < xi_.size(); ++j) {
    const double x = r_ * phi + l * xi_(j);
    t += 0.5 * mu_ * w_(j) * l * velocity(q, qdot, x).squaredNorm();
  }
  t += 0.5 * m2_ * velocity(q, qdot, L_).squaredNorm();
  t += 0.5 * mu_ * r_ * phi * qdot(0) * qdot(0);
  t += 0.5 * mu_ * r_ * r_ * r_ * phi * qdot(1) * qdot(1);
  t += 0.5 * (0.5 * mw_ * r_ * r_ + jm_) * qdot(1) * qdot(1);
  t += 0.5 * (m1_ + mw_) * qdot(0) * qdot(0);
  return t;
}

ReferenceCrane::MassDirectional ReferenceCrane::mass_matrix_directional(
    const Eigen::VectorXd& q, const Eigen::VectorXd& d) const {
  const int n = dof();
  const Geometry geo{r_, L_, n_};
  std::vector<D1> qs(n);
  for (int k = 0; k < n; ++k) qs[k] = d1(q(k), d(k));
  const D1 phi = qs[1];
  const D1 l = L_ - r_ * phi;
  const D1 x0 = r_ * phi;

  MassDirectional out;
  out.m = out.dm = out.m_abs = out.dm_abs = Eigen::MatrixXd::Zero(n, n);

  // J_i(x) = d r(x; q) / d q_i at fixed x, as D1 (carries the s-derivative along d).
  std::vector<std::array<D1, 2>> jac(n);
  std::vector<D2> qq(n);
  auto jacobian = [&](const D1& x) {
    const D2 xx = d2(x, d1(0.0, 0.0));
    for (int i = 0; i < n; ++i) {
      for (int k = 0; k < n; ++k) qq[k] = d2(qs[k], d1(k == i ? 1.0 : 0.0, 0.0));
      D2 r1, r2, u;
      element(geo, qq, xx, r1, r2, u);
      jac[i] = {r1.derivatives()(0), r2.derivatives()(0)};
    }
  };
  // Cauchy-Schwarz scales: a_i = sum |w| |J_i|^2, b_i = sum |w'| |J_i|^2, c_i = sum |w| |J_i'|^2,
  // so |M_ij| <= sqrt(a_i a_j) and |dM_ij| <= sqrt(b_i b_j) + sqrt(a_i c_j) + sqrt(c_i a_j).
  Eigen::VectorXd a = Eigen::VectorXd::Zero(n), b = a, c = a;
  // Adds weight * J_i . J_j for all pairs.
  auto accumulate = [&](const D1& weight) {
    for (int i = 0; i < n; ++i) {
      const double ni = std::hypot(val(jac[i][0]), val(jac[i][1]));
      const double dni = std::hypot(der(jac[i][0]), der(jac[i][1]));
      a(i) += std::abs(val(weight)) * ni * ni;
      b(i) += std::abs(der(weight)) * ni * ni;
      c(i) += std::abs(val(weight)) * dni * dni;
      for (int j = i; j < n; ++j) {
        const D1 term = weight * (jac[i][0] * jac[j][0] + jac[i][1] * jac[j][1]);
        out.m(i, j) += val(term);
        out.dm(i, j) += der(term);
      }
    }
  };

  for (int jn = 0; jn < xi_.size(); ++jn) {
    const D1 x = x0 + l * xi_(jn);
    jacobian(x);
    accumulate(D1(mu_ * w_(jn) * l));
  }
  jacobian(d1(L_, 0.0));  // payload: the material point x = L
  accumulate(d1(m2_, 0.0));

  // Trolley + winch + wound cable (translation), drum disc + wound cable (rotation): "nodes" whose
  // Jacobian is a unit vector.
  const D1 m00 = (m1_ + mw_) + mu_ * r_ * phi;
  const D1 m11 = 0.5 * mw_ * r_ * r_ + jm_ + mu_ * r_ * r_ * r_ * phi;
  out.m(0, 0) += val(m00);
  out.dm(0, 0) += der(m00);
  a(0) += (m1_ + mw_) + std::abs(mu_ * r_ * val(phi));
  b(0) += std::abs(der(m00));
  out.m(1, 1) += val(m11);
  out.dm(1, 1) += der(m11);
  a(1) += 0.5 * mw_ * r_ * r_ + jm_ + std::abs(mu_ * r_ * r_ * r_ * val(phi));
  b(1) += std::abs(der(m11));
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) {
      out.m_abs(i, j) = std::sqrt(a(i) * a(j));
      out.dm_abs(i, j) = std::sqrt(b(i) * b(j)) + std::sqrt(a(i) * c(j)) + std::sqrt(c(i) * a(j));
    }

  for (Eigen::MatrixXd* a : {&out.m, &out.dm, &out.m_abs, &out.dm_abs}) {
    *a = a->triangularView<Eigen::Upper>();
    a->triangularView<Eigen::StrictlyLower>() = a->transpose().triangularView<Eigen::StrictlyLower>();
  }
  return out;
}

Eigen::MatrixXd ReferenceCrane::mass_matrix(const Eigen::VectorXd& q) const {
  return mass_matrix_directional(q, Eigen::VectorXd::Zero(dof())).m;
}

ReferenceCrane::Energy ReferenceCrane::gravity_energy(const Eigen::VectorXd& q) const {
  const int n = dof();
  const Geometry geo{r_, L_, n_};
  Energy e;
  e.grad = e.grad_abs = Eigen::VectorXd::Zero(n);
  std::vector<D1> qs(n);
  for (int dir = 0; dir < n; ++dir) {
    for (int k = 0; k < n; ++k) qs[k] = d1(q(k), k == dir ? 1.0 : 0.0);
    const D1 phi = qs[1];
    const D1 l = L_ - r_ * phi;
    D1 v = d1(0.0, 0.0);
    double abs = 0.0, dabs = 0.0;
    D1 r1, r2, u;
    for (int j = 0; j < xi_.size(); ++j) {
      const D1 x = r_ * phi + l * xi_(j);
      element(geo, qs, x, r1, r2, u);
      const D1 term = -g_ * mu_ * w_(j) * l * r2;
      v = D1(v + term);
      abs += std::abs(val(term));
      dabs += g_ * mu_ * w_(j) * (std::abs(der(l) * val(r2)) + std::abs(val(l) * der(r2)));
    }
    element(geo, qs, d1(L_, 0.0), r1, r2, u);
    const D1 term = -g_ * m2_ * r2;
    v = D1(v + term);
    abs += std::abs(val(term));
    dabs += std::abs(der(term));
    e.value = val(v);
    e.abs = abs;
    e.grad(dir) = der(v);
    e.grad_abs(dir) = dabs;
  }
  return e;
}

ReferenceCrane::Energy ReferenceCrane::elastic_energy(const Eigen::VectorXd& q) const {
  const int n = dof();
  const Geometry geo{r_, L_, n_};
  Energy e;
  e.grad = e.grad_abs = Eigen::VectorXd::Zero(n);
  std::vector<D1> qs(n);
  std::vector<D2> qq(n);
  for (int dir = 0; dir < n; ++dir) {
    for (int k = 0; k < n; ++k) qs[k] = d1(q(k), k == dir ? 1.0 : 0.0);
    for (int k = 0; k < n; ++k) qq[k] = d2(qs[k], d1(0.0, 0.0));
    const D1 phi = qs[1];
    const D1 l = L_ - r_ * phi;
    D1 v = d1(0.0, 0.0);
    double dabs = 0.0;
    for (int j = 0; j < xi_.size(); ++j) {
      const D1 x = r_ * phi + l * xi_(j);
      D2 r1, r2, u;
      element(geo, qq, d2(x, d1(1.0, 0.0)), r1, r2, u);  // inner derivative: d/dx at fixed q
      const D1 strain = u.derivatives()(0);
      const D1 term = 0.5 * ea_ * w_(j) * l * strain * strain;
      v = D1(v + term);
      dabs += 0.5 * ea_ * w_(j) *
              (std::abs(der(l)) * val(strain) * val(strain) +
               2.0 * val(l) * std::abs(val(strain) * der(strain)));
    }
    e.value = val(v);
    e.abs = val(v);  // a sum of non-negative terms
    e.grad(dir) = der(v);
    e.grad_abs(dir) = dabs;
  }
  return e;
}

Eigen::MatrixXd ReferenceCrane::elastic_hessian(const Eigen::VectorXd& q) const {
  const Geometry geo{r_, L_, n_};
  const double phi = q(1), l = L_ - r_ * phi;
  Eigen::MatrixXd h = Eigen::MatrixXd::Zero(n_, n_);
  std::vector<D1> qq(dof());
  Eigen::VectorXd eps(n_);
  for (int j = 0; j < xi_.size(); ++j) {
    const double x = r_ * phi + l * xi_(j);
    for (int i = 0; i < n_; ++i) {
      for (int k = 0; k < dof(); ++k) qq[k] = d1(k < 3 ? q(k) : (k == 3 + i ? 1.0 : 0.0), 0.0);
      D1 r1, r2, u;
      element(geo, qq, d1(x, 1.0), r1, r2, u);
      eps(i) = der(u);
    }
    h += ea_ * w_(j) * l * eps * eps.transpose();
  }
  return h;
}

ReferenceCrane::Lagrange ReferenceCrane::lagrange(const Eigen::VectorXd& q,
                                                  const Eigen::VectorXd& qdot) const {
  const int n = dof();
  Lagrange out;
  const MassDirectional md = mass_matrix_directional(q, qdot);
  out.m = md.m;
  out.m_abs = md.m_abs;
  out.mdot = md.dm;
  out.mdot_abs = md.dm_abs;
  const Eigen::VectorXd aqd = qdot.cwiseAbs();
  out.mdot_qdot = md.dm * qdot;
  out.mdot_qdot_abs = md.dm_abs * aqd;
  out.dtdq.resize(n);
  out.dtdq_abs.resize(n);
  for (int k = 0; k < n; ++k) {
    const MassDirectional mk = mass_matrix_directional(q, Eigen::VectorXd::Unit(n, k));
    out.dtdq(k) = 0.5 * qdot.dot(mk.dm * qdot);
    out.dtdq_abs(k) = 0.5 * aqd.dot(mk.dm_abs * aqd);
  }
  const Energy vg = gravity_energy(q);
  const Energy ve = elastic_energy(q);
  out.dvdq = vg.grad + ve.grad;
  out.dvdq_abs = vg.grad_abs + ve.grad_abs;
  out.kq = Eigen::VectorXd::Zero(n);
  out.kq.tail(n_) = ve.grad.tail(n_);
  out.f_non = -out.mdot_qdot + out.dtdq - out.dvdq + out.kq;
  out.f_non_abs = out.mdot_qdot_abs + out.dtdq_abs + out.dvdq_abs;
  out.f_non_abs.tail(n_) += ve.grad_abs.tail(n_);
  return out;
}

RandomState random_state(std::mt19937& rng, const CraneParams& p) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u01(rng); };
  const int n = 3 + p.modes;
  RandomState s;
  s.q.resize(n);
  s.qdot.resize(n);
  const double L = p.nominal_length, r = p.winch_radius;
  const double l = uni(0.2 * L, L);
  s.q(0) = uni(-3.0, 3.0);
  s.q(1) = (L - l) / r;
  s.q(2) = uni(-1.4, 1.4);
  s.qdot(0) = uni(-2.0, 2.0);
  s.qdot(1) = uni(-2.0, 2.0) / r;
  s.qdot(2) = uni(-1.5, 1.5);
  for (int k = 3; k < n; ++k) {
    s.q(k) = (u01(rng) < 0.5 ? -1.0 : 1.0) * uni(1e-3, 1e-2);
    s.qdot(k) = uni(-0.2, 0.2);
  }
  return s;
}

}  // namespace cranelab::reference

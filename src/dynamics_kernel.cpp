// The equations of motion (2.6) from the energies of thesis Section 2.4. With mu = rho_c A,
// l = L - r phi, P_l = l + Psi_l q_e, s = sin(theta), c = cos(theta):
//   M11 = m1 + mw + m2 + mu L
//   M12 = r s (m2 + mu (l + Lambda_1 q_e))
//   M13 = -c (m2 P_l + mu (l^2/2 + l Lambda_2 q_e))
//   M14 = -s (m2 Psi_l + mu l Lambda_2)
//   M22 = r^2 (mw/2 + m2 + mu (L + 2 Lambda_1 q_e + q_e' Lambda_11 q_e / l))
//   M24 = -r (m2 Psi_l + mu (l Lambda_2 + q_e' Lambda_12))
//   M33 = m2 P_l^2 + mu (l^3/3 + 2 l^2 Lambda_21 q_e + l q_e' Lambda_22 q_e)
//   M44 = m2 Psi_l' Psi_l + mu l Lambda_22,     M23 = M34 = 0
//   V   = E A q_e' Lambda_33 q_e / (2 l) - g c (m2 P_l + mu (l^2/2 + l Lambda_2 q_e))
// and f_non = -Mdot qdot + (dT/dq)' - (dV/dq)' + K q, with d/dphi = -r d/dl.
#include "dynamics_kernel.h"

#include <limits>

#include "sin_cos.h"

namespace cranelab::detail {
namespace {

template <int N>
struct Types {
  static constexpr bool kFixed = N != Eigen::Dynamic;
  static constexpr int kMaxN = kFixed ? N : kMaxModes;
  static constexpr int kD = kFixed ? 3 + N : Eigen::Dynamic;
  static constexpr int kMaxD = 3 + kMaxN;
  using Vec = Eigen::Matrix<double, N, 1, 0, kMaxN, 1>;
  using Row = Eigen::Matrix<double, 1, N, Eigen::RowMajor, 1, kMaxN>;
  using Mat = Eigen::Matrix<double, N, N, 0, kMaxN, kMaxN>;
  using VecD = Eigen::Matrix<double, kD, 1, 0, kMaxD, 1>;
  using MatD = Eigen::Matrix<double, kD, kD, 0, kMaxD, kMaxD>;
};

// Solves m x = b for symmetric positive definite m of fixed size D in place (b becomes x; the
// lower triangle of m its Cholesky factor); false if a pivot is not positive. The same algorithm
// as Eigen's LLT (Cholesky-Banachiewicz, then two triangular solves), written with loop bounds
// known at compile time so the compiler unrolls it: for D = 3 and 5 Eigen 3.4's unblocked LLT
// with its solve took 45 % of a whole forward_dynamics call (perf, fifth session). Checked by the
// Lagrange residual of forward_dynamics (test_lagrangian, N = 0..5: fixed sizes and Eigen's LLT
// for the dynamic one) and the non-positive-definite NaN (test_model_limits).
template <int D>
bool cholesky_solve(Eigen::Matrix<double, D, D>& m, Eigen::Matrix<double, D, 1>& b) {
  for (int j = 0; j < D; ++j) {
    double pivot = m(j, j);
    for (int k = 0; k < j; ++k) pivot -= m(j, k) * m(j, k);
    if (!(pivot > 0.0)) return false;  // also false for NaN
    const double ljj = std::sqrt(pivot);
    m(j, j) = ljj;
    for (int i = j + 1; i < D; ++i) {
      double v = m(i, j);
      for (int k = 0; k < j; ++k) v -= m(i, k) * m(j, k);
      m(i, j) = v / ljj;
    }
  }
  for (int i = 0; i < D; ++i) {  // L y = b
    double v = b(i);
    for (int k = 0; k < i; ++k) v -= m(i, k) * b(k);
    b(i) = v / m(i, i);
  }
  for (int i = D - 1; i >= 0; --i) {  // L' x = y
    double v = b(i);
    for (int k = i + 1; k < D; ++k) v -= m(k, i) * b(k);
    b(i) = v / m(i, i);
  }
  return true;
}

// The rigid cable's m x = b in place, using M23 = 0 (winch and sway do not couple in M):
// with m = [[a, b, c], [b, d, 0], [c, 0, e]], eliminate x1 and x2 through the Schur complement
// s = a - b^2 / d - c^2 / e. m is positive definite exactly when d, e and s are positive
// (Sylvester's criterion in the order 1, 2, 0), so this is also the definiteness test; three
// divisions and no square root instead of Cholesky's three roots and nine divisions. Checked like
// cholesky_solve, by the Lagrange residual at N = 0 and the NaN of a non-positive-definite M.
bool rigid_solve(const Eigen::Matrix3d& m, Eigen::Vector3d& b) {
  const double d = m(1, 1), e = m(2, 2);
  if (!(d > 0.0) || !(e > 0.0)) return false;  // also false for NaN
  const double inv_d = 1.0 / d, inv_e = 1.0 / e;
  const double bd = m(0, 1) * inv_d, ce = m(0, 2) * inv_e;
  const double s = m(0, 0) - bd * m(0, 1) - ce * m(0, 2);
  if (!(s > 0.0)) return false;
  const double x0 = (b(0) - bd * b(1) - ce * b(2)) / s;
  b(1) = (b(1) - m(0, 1) * x0) * inv_d;
  b(2) = (b(2) - m(0, 2) * x0) * inv_e;
  b(0) = x0;
  return true;
}

template <int N>
class Kernel final : public DynamicsKernel {
  using T = Types<N>;
  using Vec = typename T::Vec;
  using Row = typename T::Row;
  using Mat = typename T::Mat;
  using VecD = typename T::VecD;
  using MatD = typename T::MatD;

 public:
  Kernel(const KernelParams& kp, const RitzBasis& b, const Eigen::MatrixXd& dee)
      : p_(kp), n_(b.modes()) {
    l1_ = b.lambda1();
    l2_ = b.lambda2();
    l21_ = b.lambda21();
    psi_ = b.psi_tip();
    l11_ = b.lambda11();
    l12_ = b.lambda12();
    l22_ = b.lambda22();
    l33_ = b.lambda33();
    dee_ = dee.size() ? Mat(dee) : Mat(Mat::Zero(n_, n_));
    m44_const_ = p_.m2 * psi_.transpose() * psi_;
    tip_load_ = p_.m2 * psi_;  // m2 Psi_l
    rigid_m22_ = p_.drum_inertia + p_.r * p_.r * (p_.m2 + p_.mu * p_.L);
    mu_third_ = p_.mu / 3.0;
  }

  // Quantities every evaluation needs, computed once.
  struct Terms {
    double s, c, l, p_l, l1q, l2q, l21q, q11q, q22q;
    Vec l11q, l22q;
    Row qe_l12;  // q_e' Lambda_12
  };

  void terms(const double* q, Terms& t) const {
    const Eigen::Map<const Vec> qe(q + 3, n());
    sin_cos(q[2], t.s, t.c);
    t.l = p_.L - p_.r * q[1];
    t.l1q = l1_.dot(qe);
    t.l2q = l2_.dot(qe);
    t.l21q = l21_.dot(qe);
    t.p_l = t.l + psi_.dot(qe);
    t.l11q.noalias() = l11_ * qe;
    t.l22q.noalias() = l22_ * qe;
    t.q11q = qe.dot(t.l11q);
    t.q22q = qe.dot(t.l22q);
    t.qe_l12.noalias() = qe.transpose() * l12_;
  }

  template <class Out>
  void fill_mass(const Terms& t, Out& m) const {
    const double r = p_.r, m2 = p_.m2, mu = p_.mu, l = t.l;
    if constexpr (N == 0) {  // the lines below without their q_e terms, which vanish
      m(0, 0) = p_.m_total;
      m(0, 1) = m(1, 0) = r * t.s * (m2 + mu * l);
      m(0, 2) = m(2, 0) = -t.c * l * (m2 + 0.5 * mu * l);
      m(1, 1) = rigid_m22_;
      m(1, 2) = m(2, 1) = 0.0;
      m(2, 2) = l * l * (m2 + mu_third_ * l);
      return;
    }
    m(0, 0) = p_.m_total;
    m(0, 1) = r * t.s * (m2 + mu * (l + t.l1q));
    m(0, 2) = -t.c * (m2 * t.p_l + mu * (0.5 * l * l + l * t.l2q));
    m(1, 1) = p_.drum_inertia + r * r * (m2 + mu * (p_.L + 2.0 * t.l1q + t.q11q / l));
    m(1, 2) = 0.0;
    m(2, 2) = m2 * t.p_l * t.p_l + mu * (l * l * l / 3.0 + 2.0 * l * l * t.l21q + l * t.q22q);
    if (has_modes()) {
      mode_row(m, 0) = -t.s * (tip_load_ + (mu * l) * l2_);
      mode_row(m, 1) = -r * (tip_load_ + mu * (l * l2_ + t.qe_l12));
      mode_row(m, 2).setZero();
      mode_block(m) = m44_const_ + (mu * l) * l22_;
    }
    for (int j = 0; j < 3 + n(); ++j)
      for (int i = j + 1; i < 3 + n(); ++i) m(i, j) = m(j, i);
  }

  template <class Out>
  void fill_mass_rate(const Terms& t, const double* qdp, Out& md) const {
    const Eigen::Map<const Vec> qed(qdp + 3, n());
    const double r = p_.r, m2 = p_.m2, mu = p_.mu, l = t.l;
    const double ld = -r * qdp[1], thd = qdp[2];
    const double l1qd = l1_.dot(qed), l2qd = l2_.dot(qed), l21qd = l21_.dot(qed);
    const double pld = ld + psi_.dot(qed);
    md(0, 0) = 0.0;
    md(0, 1) = r * (t.c * thd * (m2 + mu * (l + t.l1q)) + t.s * mu * (ld + l1qd));
    md(0, 2) = t.s * thd * (m2 * t.p_l + mu * (0.5 * l * l + l * t.l2q)) -
               t.c * (m2 * pld + mu * (l * ld + ld * t.l2q + l * l2qd));
    md(1, 1) = r * r * mu * (2.0 * l1qd + 2.0 * qed.dot(t.l11q) / l - t.q11q * ld / (l * l));
    md(1, 2) = 0.0;
    md(2, 2) = 2.0 * m2 * t.p_l * pld +
               mu * (l * l * ld + 4.0 * l * ld * t.l21q + 2.0 * l * l * l21qd + ld * t.q22q +
                     2.0 * l * qed.dot(t.l22q));
    if (has_modes()) {
      mode_row(md, 0) = (-t.c * thd) * (tip_load_ + (mu * l) * l2_) - (t.s * mu * ld) * l2_;
      mode_row(md, 1) = (-r * mu) * (ld * l2_ + qed.transpose() * l12_);
      mode_row(md, 2).setZero();
      mode_block(md) = (mu * ld) * l22_;
    }
    for (int j = 0; j < 3 + n(); ++j)
      for (int i = j + 1; i < 3 + n(); ++i) md(i, j) = md(j, i);
  }

  // The second derivative of M along v and w: M2(v, w) = sum_ij d^2M/dq_i dq_j v_i w_j, i.e. the
  // derivative of fill_mass_rate(t, v) along w (symmetric in v and w). With lv = -r v_phi,
  // lw = -r w_phi (dl along v, w) and a1 = Lambda_1 v_e etc.; M23 = M34 = 0 stay zero, and the
  // rows M2j, M44 are affine in q_e and l, so their mixed terms vanish except where written.
  template <class Out>
  void fill_mass_second_rate(const Terms& t, const double* vp, const double* wp, Out& out) const {
    const Eigen::Map<const Vec> ve(vp + 3, n()), we(wp + 3, n());
    const double r = p_.r, m2 = p_.m2, mu = p_.mu, l = t.l, s = t.s, c = t.c;
    const double lv = -r * vp[1], thv = vp[2], lw = -r * wp[1], thw = wp[2];
    const double l1v = l1_.dot(ve), l2v = l2_.dot(ve), l21v = l21_.dot(ve), plv = lv + psi_.dot(ve);
    const double l1w = l1_.dot(we), l2w = l2_.dot(we), l21w = l21_.dot(we), plw = lw + psi_.dot(we);
    const double v11q = ve.dot(t.l11q), w11q = we.dot(t.l11q), v11w = ve.dot(l11_ * we);
    const double v22q = ve.dot(t.l22q), w22q = we.dot(t.l22q), v22w = ve.dot(l22_ * we);
    out.setZero();
    out(0, 1) = r * (-s * thw * thv * (m2 + mu * (l + t.l1q)) + c * thv * mu * (lw + l1w) +
                     c * thw * mu * (lv + l1v));
    out(0, 2) = c * thw * thv * (m2 * t.p_l + mu * (0.5 * l * l + l * t.l2q)) +
                s * thv * (m2 * plw + mu * (l * lw + lw * t.l2q + l * l2w)) +
                s * thw * (m2 * plv + mu * (l * lv + lv * t.l2q + l * l2v)) -
                c * mu * (lw * lv + lv * l2w + lw * l2v);
    out(1, 1) = r * r * mu *
                (2.0 * v11w / l - 2.0 * (v11q * lw + w11q * lv) / (l * l) + 2.0 * t.q11q * lv * lw / (l * l * l));
    out(2, 2) = 2.0 * m2 * plw * plv +
                mu * (2.0 * l * lw * lv + 4.0 * lw * lv * t.l21q + 4.0 * l * lv * l21w + 4.0 * l * lw * l21v +
                      2.0 * (lv * w22q + lw * v22q) + 2.0 * l * v22w);
    if (has_modes()) {
      mode_row(out, 0) = (s * thw * thv) * (tip_load_ + (mu * l) * l2_) -
                               (c * mu * (thv * lw + thw * lv)) * l2_;
    }
    for (int j = 0; j < 3 + n(); ++j)
      for (int i = j + 1; i < 3 + n(); ++i) out(i, j) = out(j, i);
  }

  // f_non of (2.6).
  void forces(const Terms& t, const double* q, const double* qdp, VecD& f) const {
    if constexpr (N == 0) {
      rigid_forces(t, qdp, f);
      return;
    }
    const Eigen::Map<const Vec> qe(q + 3, n()), qed(qdp + 3, n());
    const double r = p_.r, m2 = p_.m2, mu = p_.mu, g = p_.g, l = t.l, s = t.s, c = t.c;
    const double xd = qdp[0], phd = qdp[1], thd = qdp[2];

    const double gp = m2 * t.p_l + mu * (0.5 * l * l + l * t.l2q);
    const Row tip_span = tip_load_ + (mu * l) * l2_;  // m2 Psi_l + mu l Lambda_2
    const double tip_span_qed = tip_span.dot(qed), l2qed = l2_.dot(qed);
    const Vec l22qd = l22_ * qed;
    const Vec l33q = l33_ * qe;

    // -Mdot qdot from the entries of fill_mass_rate without forming Mdot: Mdot00 = Mdot12 = 0,
    // its mode rows are r0 = -c thd tip_span - s mu ld Lambda_2, r1 = -r mu (ld Lambda_2 +
    // qed' Lambda_12), r2 = 0, and its mode block mu ld Lambda_22.
    const double ld = -r * phd;
    const double l1qd = l1_.dot(qed), l21qd = l21_.dot(qed);
    const double pld = ld + psi_.dot(qed);
    const double md01 = r * (c * thd * (m2 + mu * (l + t.l1q)) + s * mu * (ld + l1qd));
    const double md02 = s * thd * gp - c * (m2 * pld + mu * (l * ld + ld * t.l2q + l * l2qed));
    const double md11 =
        r * r * mu * (2.0 * l1qd + 2.0 * qed.dot(t.l11q) / l - t.q11q * ld / (l * l));
    const double md22 = 2.0 * m2 * t.p_l * pld +
                        mu * (l * l * ld + 4.0 * l * ld * t.l21q + 2.0 * l * l * l21qd +
                              ld * t.q22q + 2.0 * l * qed.dot(t.l22q));
    const Vec l12t_qed = l12_.transpose() * qed;  // r1' = -r mu (ld Lambda_2' + Lambda_12' qed)
    const double r0_qed = -c * thd * tip_span_qed - s * mu * ld * l2qed;
    const double r1_qed = -r * mu * (ld * l2qed + qed.dot(l12t_qed));
    f(0) = -(md01 * phd + md02 * thd + r0_qed);
    f(1) = -(md01 * xd + md11 * phd + r1_qed);
    f(2) = -(md02 * xd + md22 * thd);
    mode_tail(f) = (xd * c * thd) * tip_span.transpose() + (xd * s * mu * ld) * l2_.transpose() +
                   (phd * r * mu) * (ld * l2_.transpose() + l12t_qed) - (mu * ld) * l22qd;

    const double dt_dth =
        xd * phd * r * c * (m2 + mu * (l + t.l1q)) + xd * thd * s * gp - xd * c * tip_span_qed;
    const double dt_dl = xd * phd * r * s * mu - xd * thd * c * (m2 + mu * (l + t.l2q)) -
                         xd * s * mu * l2qed - 0.5 * phd * phd * r * r * mu * t.q11q / (l * l) -
                         phd * r * mu * l2qed +
                         0.5 * thd * thd * (2.0 * m2 * t.p_l + mu * (l * l + 4.0 * l * t.l21q + t.q22q)) +
                         0.5 * mu * qed.dot(l22qd);
    f(1) += -r * dt_dl - 0.5 * p_.ea * r * qe.dot(l33q) / (l * l) - g * r * c * (m2 + mu * (l + t.l2q));
    f(2) += dt_dth - g * s * gp;
    if (has_modes()) {
      auto fe = mode_tail(f);
      fe += (xd * phd * r * s * mu) * l1_.transpose();
      fe += (g * c - xd * thd * c) * tip_span.transpose();
      fe += (phd * phd * r * r * mu) * (l1_.transpose() + t.l11q / l);
      fe -= (r * mu * phd) * (l12_ * qed);
      fe += (thd * thd) * (t.p_l * tip_load_.transpose() + mu * (l * l * l21_.transpose() + l * t.l22q));
    }
  }

  // forces() for N = 0, written out: with no q_e every Lambda term vanishes, P_l = l, and Mdot
  // has only the entries (0,1), (0,2), (2,2) (M11 and M22 are constant). The same expressions as
  // the general path without its zero terms, which the compiler cannot drop (0 / l^2 is NaN at
  // l = 0) and which cost five divisions. Checked at N = 0 by the same tests as the general path:
  // the Lagrange residual against the independent automatic-differentiation reference
  // (test_lagrangian), the Newton-Euler limits and the NaN of a singular M (test_model_limits).
  void rigid_forces(const Terms& t, const double* qdp, VecD& f) const {
    const double r = p_.r, m2 = p_.m2, mu = p_.mu, g = p_.g, l = t.l, s = t.s, c = t.c;
    const double xd = qdp[0], phd = qdp[1], thd = qdp[2];
    const double ld = -r * phd;
    const double line = m2 + mu * l;         // m2 + mu l
    const double gp = l * (m2 + 0.5 * mu * l);  // m2 l + mu l^2 / 2
    const double md01 = r * (t.c * thd * line + t.s * mu * ld);
    const double md02 = s * thd * gp - c * ld * line;
    const double md22 = l * ld * (2.0 * m2 + mu * l);
    const double dt_dth = xd * phd * r * c * line + xd * thd * s * gp;
    const double dt_dl =
        xd * phd * r * s * mu - xd * thd * c * line + 0.5 * thd * thd * l * (2.0 * m2 + mu * l);
    f(0) = -(md01 * phd + md02 * thd);
    f(1) = -md01 * xd - r * dt_dl - g * r * c * line;
    f(2) = -(md02 * xd + md22 * thd) + dt_dth - g * s * gp;
  }

  void mass_matrix(const double* q, Eigen::Ref<Eigen::MatrixXd> m) const override {
    Terms t;
    terms(q, t);
    fill_mass(t, m);
  }
  void mass_matrix_rate(const double* q, const double* qd,
                        Eigen::Ref<Eigen::MatrixXd> md) const override {
    Terms t;
    terms(q, t);
    fill_mass_rate(t, qd, md);
  }
  void mass_matrix_second_rate(const double* q, const double* v, const double* w,
                               Eigen::Ref<Eigen::MatrixXd> m2) const override {
    Terms t;
    terms(q, t);
    fill_mass_second_rate(t, v, w, m2);
  }
  void nonlinear_forces(const double* q, const double* qd, double* f) const override {
    Terms t;
    terms(q, t);
    VecD fv(3 + n());
    forces(t, q, qd, fv);
    Eigen::Map<VecD>(f, 3 + n()) = fv;
  }
  void forward_dynamics(const double* q, const double* qdp, const double* u, double* qdd,
                        double* kinetic) const override {
    Terms t;
    terms(q, t);
    VecD rhs(3 + n());
    forces(t, q, qdp, rhs);
    rhs(0) += u[0];
    rhs(1) += u[1];
    rhs(2) -= p_.c_theta * qdp[2];
    if (has_modes()) {
      const Eigen::Map<const Vec> qe(q + 3, n()), qed(qdp + 3, n());
      mode_tail(rhs).noalias() -= dee_ * qed;
      mode_tail(rhs).noalias() -= (p_.ea / t.l) * (l33_ * qe);
    }
    MatD m(3 + n(), 3 + n());
    fill_mass(t, m);
    if (kinetic != nullptr) {  // before the solve overwrites m with its factor
      const Eigen::Map<const VecD> qd(qdp, 3 + n());
      *kinetic = 0.5 * qd.dot(m * qd);
    }
    Eigen::Map<VecD> out(qdd, 3 + n());
    bool positive_definite;
    if constexpr (N == 0) {
      positive_definite = rigid_solve(m, rhs);
      out = rhs;
    } else if constexpr (T::kFixed) {
      positive_definite = cholesky_solve(m, rhs);
      out = rhs;
    } else {
      Eigen::LLT<MatD> llt(m);
      positive_definite = llt.info() == Eigen::Success;
      if (positive_definite) out = llt.solve(rhs);
    }
    if (!positive_definite) {
      // Not positive definite in floating point: report it as a non-finite result, which the
      // simulator turns into a status, rather than returning a meaningless solve.
      out.setConstant(std::numeric_limits<double>::quiet_NaN());
    }
  }
  double kinetic_energy(const double* q, const double* qdp) const override {
    Terms t;
    terms(q, t);
    MatD m(3 + n(), 3 + n());
    fill_mass(t, m);
    const Eigen::Map<const VecD> qd(qdp, 3 + n());
    return 0.5 * qd.dot(m * qd);
  }

  double dissipation_power(const double* qdp) const override {
    double p = p_.c_theta * qdp[2] * qdp[2];
    if (has_modes()) {
      const Eigen::Map<const Vec> qed(qdp + 3, n());
      p += qed.dot(dee_ * qed);
    }
    return p;
  }

 private:
  // The number of modes, a compile-time constant for the fixed sizes (so the loops and blocks over
  // modes have known bounds and unroll); n_ for Eigen::Dynamic.
  int n() const {
    if constexpr (T::kFixed) return N;
    else return n_;
  }
  // The mode parts of a matrix or vector: of compile-time size for the fixed N (no dynamic
  // blocks, whose vectorised copies GCC cannot see are never taken past a 1 x 1 corner).
  template <class M>
  auto mode_row(M& m, int row) const {
    if constexpr (T::kFixed) return m.template block<1, N>(row, 3);
    else return m.block(row, 3, 1, n_);
  }
  template <class M>
  auto mode_block(M& m) const {
    if constexpr (T::kFixed) return m.template bottomRightCorner<N, N>();
    else return m.bottomRightCorner(n_, n_);
  }
  template <class V>
  auto mode_tail(V& v) const {
    if constexpr (T::kFixed) return v.template tail<N>();
    else return v.tail(n_);
  }
  // Compile-time false for N = 0, so the mode blocks vanish instead of indexing past 3x3.
  bool has_modes() const {
    if constexpr (N == 0) return false;
    else return n() > 0;
  }
  KernelParams p_;
  int n_;
  double rigid_m22_ = 0.0;  // M22 at N = 0 (constant): drum inertia + r^2 (m2 + mu L)
  double mu_third_ = 0.0;   // mu / 3
  Row l1_, l2_, l21_, psi_, tip_load_;
  Mat l11_, l12_, l22_, l33_, dee_, m44_const_;
};

}  // namespace

std::unique_ptr<DynamicsKernel> make_kernel(const KernelParams& kp, const RitzBasis& basis,
                                            const Eigen::MatrixXd& cable_damping) {
  switch (basis.modes()) {
    case 0: return std::make_unique<Kernel<0>>(kp, basis, cable_damping);
    case 1: return std::make_unique<Kernel<1>>(kp, basis, cable_damping);
    case 2: return std::make_unique<Kernel<2>>(kp, basis, cable_damping);
    case 3: return std::make_unique<Kernel<3>>(kp, basis, cable_damping);
    case 4: return std::make_unique<Kernel<4>>(kp, basis, cable_damping);
    default: return std::make_unique<Kernel<Eigen::Dynamic>>(kp, basis, cable_damping);
  }
}

}  // namespace cranelab::detail

// Audit of the thesis' printed equations of motion against the energies they come from
// (docs/model.md, Errata). For every printed entry the verdict is encoded:
//   - an entry that agrees with the project's model is asserted to agree to kAgreeRel;
//   - an erratum is asserted to DISAGREE by more than kDisagreeRel (so "fixing" the model to the
//     misprint fails the test), and its hand-corrected form (thesis_appendix_a.cpp) is asserted to
//     agree.
// The model itself is checked first against an independent Lagrangian: T and V are integrated
// directly from the velocity field (2.3)/(2.5) and the basis (2.1) by Gauss quadrature (no Lambda
// matrices), and all derivatives are taken by complex step, so nothing is shared with
// src/crane_model.cpp / src/dynamics_kernel.cpp except the parameters, psi(xi) and the Gauss rule
// (the latter checked against closed forms in ThesisReference).
//
// C_non is not unique: only f_non = C_non qdot + G_non is compared, row by row. A per-entry verdict
// for C_n,ij means "row i with this entry as printed and every other entry corrected".
//
// Tolerances (all relative to a per-quantity scale, defined where used):
//   kAgreeRel    = 1e-12: every compared quantity is closed-form double arithmetic (or an exact
//                  complex-step derivative) of O(100) operations on terms no larger than the scale;
//                  observed worst cases: 3e-15 in the errata comparisons, 4e-14 in the N = 4 model
//                  check (printed by the tests), so 1e-12 leaves >= 25x head room.
//   kDisagreeRel = 1e-10: 100x kAgreeRel, so an erratum that passes it cannot be rounding. The
//                  smallest erratum effect is C_n,22 in the Section 3.4 set (1.4e-8 of its row
//                  with the default seed, >= 5e-9 over the seeds tried); the heavy-cable set puts
//                  every cable erratum at O(1e-3..1).
// Seeded Mersenne twister; the seed is printed and can be overridden with CRANELAB_ERRATA_SEED.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <iostream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "cranelab/crane_model.h"
#include "thesis_appendix_a.h"

namespace {

using cranelab::CraneModel;
using cranelab::CraneParams;
using cranelab::RitzBasis;
using Eigen::MatrixXd;
using Eigen::RowVectorXd;
using Eigen::VectorXd;
using Cx = std::complex<double>;
using thesis::Eom;
using thesis::Lambdas;
using thesis::MatS;
using thesis::VecS;

constexpr double kAgreeRel = 1e-12;
constexpr double kDisagreeRel = 1e-10;
constexpr int kStates = 24;         // random states per case
constexpr double kComplexStep = 1e-30;

std::uint64_t test_seed() {
  static const std::uint64_t seed = [] {
    const char* env = std::getenv("CRANELAB_ERRATA_SEED");
    const std::uint64_t s = env ? std::strtoull(env, nullptr, 10) : 20240611ull;
    std::cout << "[thesis errata] seed = " << s << " (override with CRANELAB_ERRATA_SEED)\n";
    return s;
  }();
  return seed;
}

// ---------------------------------------------------------------------------------- parameters

// Section 3.4: m1 = 5, m2 = 500, mw = 20, r = 0.1, E = 20 GPa, rho_c = 1000, r_c = 0.002, L = 5.
CraneParams section34_params(int n) {
  CraneParams p;
  p.trolley_mass = 5.0;
  p.payload_mass = 500.0;
  p.winch_mass = 20.0;
  p.winch_radius = 0.1;
  p.cable_youngs_modulus = 20e9;
  p.cable_density = 1000.0;
  p.cable_radius = 0.002;
  p.nominal_length = 5.0;
  p.gravity = 9.81;
  p.sway_damping = 0.0;
  p.modes = n;
  return p;
}

// Heavy cable: rho_c A = 62.8 kg/m (314 kg of cable) under a 5 kg payload, trolley 500 kg (the
// Fig. 4.1b masses), so every cable term is of the order of the payload terms. m2 != 1 keeps the
// missing m2 of M_14 visible.
CraneParams heavy_cable_params(int n) {
  CraneParams p = section34_params(n);
  p.trolley_mass = 500.0;
  p.payload_mass = 5.0;
  p.cable_density = 5e6;
  return p;
}

struct Case {
  std::string name;
  CraneParams params;
};

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (int n = 0; n <= 3; ++n) {
    cases.push_back({fmt::format("section3.4/N={}", n), section34_params(n)});
    cases.push_back({fmt::format("heavy-cable/N={}", n), heavy_cable_params(n)});
  }
  return cases;
}

struct State {
  VectorXd q, qd;
};

// x_a in [-2, 2] m, l in [1, 5] m (phi in [0, 0.8 L/r]), theta in [-1.2, 1.2] rad, q_e in
// [-0.2, 0.2] m; rates xdot [-2, 2] m/s, phidot [-20, 20] rad/s, thetadot [-2, 2] rad/s,
// q_e dot [-1, 1] m/s.
State random_state(std::mt19937_64& rng, const CraneParams& p) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int d = 3 + p.modes;
  State s{VectorXd(d), VectorXd(d)};
  s.q(0) = 2.0 * u(rng);
  s.q(1) = 0.4 * (1.0 + u(rng)) * p.nominal_length / p.winch_radius;
  s.q(2) = 1.2 * u(rng);
  for (int k = 3; k < d; ++k) s.q(k) = 0.2 * u(rng);
  s.qd(0) = 2.0 * u(rng);
  s.qd(1) = 20.0 * u(rng);
  s.qd(2) = 2.0 * u(rng);
  for (int k = 3; k < d; ++k) s.qd(k) = u(rng);
  return s;
}

std::vector<State> random_states(const CraneParams& p, std::uint64_t salt) {
  std::mt19937_64 rng(test_seed() * 1000003ull + salt * 7919ull + 17ull * p.modes);
  std::vector<State> out;
  for (int i = 0; i < kStates; ++i) out.push_back(random_state(rng, p));
  return out;
}

// Blocks 1..4 of the thesis (x_a, phi, theta, q_e).
struct Blk {
  int start, size;
};
Blk blk(int b, int n) { return b < 4 ? Blk{b - 1, 1} : Blk{3, n}; }

// --------------------------------------------------------------- independent reference Lagrangian

// Gauss-Legendre on [0, 1], 48 nodes: integrands are products of sin/cos of frequency <= 3 pi (N <= 3)
// with polynomials of degree <= 2, integrated to round-off.
struct Quadrature {
  VectorXd xi, w;
  Quadrature() { cranelab::gauss_legendre_unit(48, xi, w); }
};
const Quadrature& quadrature() {
  static const Quadrature q;
  return q;
}

// psi(1) = sin(k pi / 2) = [1 0 -1 0 ...] exactly (std::sin(pi) = 1.2e-16 would put a spurious
// m2 g 1e-16 into the even-mode rows, which are otherwise O(rho A g l)).
RowVectorXd exact_tip(int n) {
  RowVectorXd t(n);
  for (int k = 1; k <= n; ++k) t(k - 1) = (k % 2 == 0) ? 0.0 : (k % 4 == 1 ? 1.0 : -1.0);
  return t;
}

// Velocity Jacobian of the material element at xi = x_hat / l (2 x d): v = J qdot, from (2.2):
// position [x_a - sin(th) P, cos(th) P], P = x_hat + Psi qe, and the material rate of P,
// dP/dt = -r phidot (1 + Phi qe) + Psi qedot with Phi = dPsi/dl at fixed material x
// = psi'(xi) (1 - xi) / l. At xi = 1 this is the payload (2.5) (Phi(1) = 0).
template <class S>
MatS<S> velocity_jacobian(const CraneParams& p, const RitzBasis& b, double xi, const VecS<S>& q) {
  using std::cos;
  using std::sin;
  const int n = p.modes, d = 3 + n;
  const double r = p.winch_radius;
  const S l = p.nominal_length - r * q(1), s = sin(q(2)), c = cos(q(2));
  RowVectorXd psi(n), dpsi(n);
  b.shape(xi, psi);
  b.shape_derivative(xi, dpsi);
  if (xi == 1.0) psi = exact_tip(n);
  S P = xi * l, phiq(0.0);
  for (int k = 0; k < n; ++k) {
    P += psi(k) * q(3 + k);
    phiq += dpsi(k) * (1.0 - xi) / l * q(3 + k);
  }
  MatS<S> j = MatS<S>::Zero(2, d);
  j(0, 0) = S(1.0);
  j(0, 1) = s * r * (1.0 + phiq);
  j(1, 1) = -c * r * (1.0 + phiq);
  j(0, 2) = -c * P;
  j(1, 2) = -s * P;
  for (int k = 0; k < n; ++k) {
    j(0, 3 + k) = -s * psi(k);
    j(1, 3 + k) = c * psi(k);
  }
  return j;
}

template <class S>
MatS<S> quadrature_cable_mass(const CraneParams& p, const RitzBasis& b, const VecS<S>& q) {
  const int d = 3 + p.modes;
  const S l = p.nominal_length - p.winch_radius * q(1);
  MatS<S> m = MatS<S>::Zero(d, d);
  const Quadrature& g = quadrature();
  for (int i = 0; i < g.xi.size(); ++i) {
    const MatS<S> j = velocity_jacobian(p, b, g.xi(i), q);
    m += (g.w(i) * p.cable_mass_per_length() * l) * (j.transpose() * j);
  }
  return m;
}

template <class S>
MatS<S> quadrature_payload_mass(const CraneParams& p, const RitzBasis& b, const VecS<S>& q) {
  const MatS<S> j = velocity_jacobian(p, b, 1.0, q);
  return p.payload_mass * (j.transpose() * j);
}

// Trolley + winch + wound cable (Section 2.4.2 energies, written out again).
template <class S>
MatS<S> winch_trolley_mass(const CraneParams& p, const VecS<S>& q) {
  const int d = 3 + p.modes;
  const double mu = p.cable_mass_per_length(), r = p.winch_radius;
  MatS<S> m = MatS<S>::Zero(d, d);
  m(0, 0) = p.trolley_mass + p.winch_mass + mu * r * q(1);          // translating mass
  m(1, 1) = 0.5 * p.winch_mass * r * r + mu * r * r * r * q(1);     // disc + wound cable
  return m;
}

template <class S>
MatS<S> reference_mass(const CraneParams& p, const RitzBasis& b, const VecS<S>& q) {
  return quadrature_cable_mass(p, b, q) + quadrature_payload_mass(p, b, q) + winch_trolley_mass(p, q);
}

// V_cs and V_g = V_cg + V_y2w from the field: u = Psi qe, strain du/dx_hat = psi'(xi) qe / l.
template <class S>
S reference_strain_energy(const CraneParams& p, const RitzBasis& b, const VecS<S>& q) {
  const int n = p.modes;
  const double ea = p.cable_youngs_modulus * p.cable_area();
  const S l = p.nominal_length - p.winch_radius * q(1);
  const Quadrature& gq = quadrature();
  RowVectorXd dpsi(n);
  S vcs(0.0);
  for (int i = 0; i < gq.xi.size(); ++i) {
    b.shape_derivative(gq.xi(i), dpsi);
    S eps_l(0.0);
    for (int k = 0; k < n; ++k) eps_l += dpsi(k) * q(3 + k);
    vcs += gq.w(i) * 0.5 * ea * eps_l * eps_l / l;  // 1/2 E A int (eps_l / l)^2 l dxi
  }
  return vcs;
}

template <class S>
S reference_gravity_potential(const CraneParams& p, const RitzBasis& b, const VecS<S>& q) {
  using std::cos;
  const int n = p.modes;
  const double mu = p.cable_mass_per_length(), g = p.gravity;
  const S l = p.nominal_length - p.winch_radius * q(1), c = cos(q(2));
  const Quadrature& gq = quadrature();
  RowVectorXd psi(n);
  S vcg(0.0);
  for (int i = 0; i < gq.xi.size(); ++i) {
    b.shape(gq.xi(i), psi);
    S P = gq.xi(i) * l;
    for (int k = 0; k < n; ++k) P += psi(k) * q(3 + k);
    vcg += -gq.w(i) * mu * g * c * P * l;  // -int g . r dm
  }
  psi = exact_tip(n);
  S pl = l;
  for (int k = 0; k < n; ++k) pl += psi(k) * q(3 + k);
  return vcg - p.payload_mass * g * c * pl;
}

struct LagrangeEval {
  MatrixXd M, Mdot;
  VectorXd f_non;  // -Mdot qd + (dT/dq)' - (dV/dq)' + K q, the f_non of (2.6)
};

// Complex-step Lagrange equations for T = 1/2 qd' M(q) qd, V = V_g(q) + V_cs(q). (2.6) keeps
// K q = dV_cs/dq_e (at frozen l) on the left, so of V_cs only its phi-derivative enters f_non; it is
// taken alone so that no large K q has to cancel in floating point.
LagrangeEval lagrange(const std::function<MatS<Cx>(const VecS<Cx>&)>& mass,
                      const std::function<Cx(const VecS<Cx>&)>& gravity,
                      const std::function<Cx(const VecS<Cx>&)>& strain, const VectorXd& q,
                      const VectorXd& qd) {
  const int d = static_cast<int>(q.size());
  const Cx ih(0.0, kComplexStep);
  const VecS<Cx> qc = q.cast<Cx>(), qdc = qd.cast<Cx>();
  LagrangeEval out;
  out.M = mass(qc).real();
  out.Mdot = mass(qc + ih * qdc).imag() / kComplexStep;
  VectorXd dT(d), dV(d);
  for (int k = 0; k < d; ++k) {
    VecS<Cx> qk = qc;
    qk(k) += ih;
    const MatS<Cx> mk = mass(qk);
    dT(k) = (0.5 * (qdc.transpose() * mk * qdc)(0, 0)).imag() / kComplexStep;
    dV(k) = gravity(qk).imag() / kComplexStep;
    if (k == 1) dV(k) += strain(qk).imag() / kComplexStep;
  }
  out.f_non = -out.Mdot * qd + dT - dV;
  return out;
}

LagrangeEval reference_lagrange(const CraneParams& p, const RitzBasis& b, const VectorXd& q,
                                const VectorXd& qd) {
  return lagrange([&](const VecS<Cx>& x) { return reference_mass(p, b, x); },
                  [&](const VecS<Cx>& x) { return reference_gravity_potential(p, b, x); },
                  [&](const VecS<Cx>& x) { return reference_strain_energy(p, b, x); }, q, qd);
}

// Lagrangian of the Section 2.4 energies written with arbitrary Lambda matrices.
LagrangeEval generic_lagrange(const CraneParams& p, const Lambdas& lam, const VectorXd& q,
                              const VectorXd& qd) {
  return lagrange([&](const VecS<Cx>& x) { return thesis::section24_mass(p, lam, x); },
                  [&](const VecS<Cx>& x) { return thesis::section24_gravity_potential(p, lam, x); },
                  [&](const VecS<Cx>& x) { return thesis::section24_strain_energy(p, lam, x); }, q,
                  qd);
}

// ------------------------------------------------------------------------------------ the model

struct ModelEval {
  MatrixXd M, Mdot;
  VectorXd f, f0;  // f_non(q, qd), f_non(q, 0) = G_non
};

ModelEval eval_model(const CraneModel& model, const VectorXd& q, const VectorXd& qd) {
  auto ws = model.make_workspace();
  const int d = model.dof();
  ModelEval e{MatrixXd(d, d), MatrixXd(d, d), VectorXd(d), VectorXd(d)};
  model.mass_matrix(q, e.M, ws);
  model.mass_matrix_rate(q, qd, e.Mdot, ws);
  model.nonlinear_forces(q, qd, e.f, ws);
  model.nonlinear_forces(q, VectorXd::Zero(d), e.f0, ws);
  return e;
}

// Per-row scale of f_non: sum of the absolute contributions of the (corrected) terms plus |f|.
VectorXd row_scale(const Eom& corrected, const VectorXd& qd, const VectorXd& f) {
  return (corrected.C_non.cwiseAbs() * qd.cwiseAbs() + corrected.G_non.cwiseAbs() + f.cwiseAbs())
      .array()
      .max(1e-300);
}

// |M_ij| <= sqrt(M_ii M_jj) for a positive definite M: the natural scale of entry (i, j).
double mass_scale(const MatrixXd& m, int i, int j) { return std::sqrt(m(i, i) * m(j, j)); }

// Max over the block's elements of |a - b| / mass_scale.
double mass_block_rel(const MatrixXd& a, const MatrixXd& b, const MatrixXd& ref, Blk bi, Blk bj) {
  double worst = 0.0;
  for (int i = bi.start; i < bi.start + bi.size; ++i)
    for (int j = bj.start; j < bj.start + bj.size; ++j)
      worst = std::max(worst, std::abs(a(i, j) - b(i, j)) / mass_scale(ref, i, j));
  return worst;
}

double max_rel(const VectorXd& a, const VectorXd& b, const VectorXd& scale, Blk bi) {
  double worst = 0.0;
  for (int i = bi.start; i < bi.start + bi.size; ++i)
    worst = std::max(worst, std::abs(a(i) - b(i)) / scale(i));
  return worst;
}

void report(const std::string& what, double worst) {
  std::cout << fmt::format("  [{:<58}] max rel = {:.3e}\n", what, worst);
}

// ------------------------------------------------------------------------------ errata table

enum class Power { kNeutral, kNotNeutral };

struct CErratum {
  std::uint32_t bit;
  const char* name;
  int row;        // thesis block row it affects (1..4)
  int min_modes;  // visible for N >= min_modes (below, the misprinted term vanishes identically)
  Power power;    // of this erratum alone (row i printed, everything else corrected)
};

const std::vector<CErratum>& c_errata() {
  static const std::vector<CErratum> e = {
      {thesis::kFixC12, "C_n,12 thetadot term", 1, 0, Power::kNotNeutral},
      {thesis::kFixC13, "C_n,13 phidot term", 1, 0, Power::kNotNeutral},
      {thesis::kFixC14, "C_n,14 phidot term", 1, 1, Power::kNotNeutral},
      {thesis::kFixC21Theta, "C_n,21 thetadot term", 2, 0, Power::kNotNeutral},
      {thesis::kFixC21Qe, "C_n,21 qedot term", 2, 1, Power::kNotNeutral},
      {thesis::kFixC22, "C_n,22 factor -3/2", 2, 1, Power::kNotNeutral},
      {thesis::kFixC24Phi, "C_n,24 factor 2 (phidot term)", 2, 1, Power::kNotNeutral},
      {thesis::kFixC24Qe, "C_n,24 qedot term", 2, 1, Power::kNotNeutral},
      {thesis::kFixC31, "C_n,31", 3, 0, Power::kNotNeutral},
      {thesis::kFixC41, "C_n,41", 4, 1, Power::kNotNeutral},
      {thesis::kFixC42C44, "C_n,42 + C_n,44 factors 1/2", 4, 2, Power::kNeutral},
      {thesis::kFixG3, "G_n,3 sign of cable term", 3, 0, Power::kNotNeutral},
  };
  return e;
}

// The four errata that survive at N = 0 in the velocity terms (the ones (4.4) inherits).
constexpr std::uint32_t kRigidRowFixes =
    thesis::kFixC12 | thesis::kFixC13 | thesis::kFixC21Theta | thesis::kFixC31;
constexpr std::uint32_t kAllCFixes = thesis::kAllFixes & ~(thesis::kFixM13 | thesis::kFixM14 |
                                                           thesis::kFixM33 | thesis::kFixG3);

// ======================================================================= 0. reference sanity

TEST(ThesisReference, BasisIdentitiesAndQuadrature) {
  // Lambda_2 = int_0^1 sin(k pi xi / 2) = 2/(k pi) (1 - cos(k pi / 2)) checks the quadrature; the
  // two identities are consequences of the material-derivative reading of dPsi/dt and make the
  // printed (Lambda_2 - Lambda_1) terms vanish identically for this basis.
  for (int n = 1; n <= 3; ++n) {
    const RitzBasis b(n);
    for (int k = 1; k <= n; ++k) {
      const double exact = 2.0 / (k * std::numbers::pi) * (1.0 - std::cos(k * std::numbers::pi / 2));
      EXPECT_NEAR(b.lambda2()(k - 1), exact, 1e-14) << "Lambda_2 closed form, k = " << k;
    }
    EXPECT_LT((b.lambda1() - b.lambda2()).norm(), 1e-14) << "Lambda_1 = Lambda_2, N = " << n;
    EXPECT_LT((b.lambda12() + b.lambda12().transpose() - b.lambda22()).norm(), 1e-14)
        << "Lambda_12 + Lambda_12' = Lambda_22, N = " << n;
    if (n >= 2) {
      EXPECT_GT((b.lambda12() - b.lambda12().transpose()).norm(), 0.1)
          << "Lambda_12 is not symmetric for N >= 2";
    }
  }
}

// ==================================================== 1. the model against the energies (Section 2.4)

TEST(ModelVsEnergies, MassMatrixRateAndNonlinearForcesMatchIndependentLagrangian) {
  // N = 4 (last fixed-size kernel) and N = 5 (dynamic-size kernel) added to the errata cases.
  std::vector<Case> cases = all_cases();
  for (int n : {4, 5}) {
    cases.push_back({fmt::format("section3.4/N={}", n), section34_params(n)});
    cases.push_back({fmt::format("heavy-cable/N={}", n), heavy_cable_params(n)});
  }
  for (const Case& cs : cases) {
    const CraneModel model(cs.params);
    double worst_m = 0.0, worst_md = 0.0, worst_f = 0.0;
    for (const State& s : random_states(cs.params, 1)) {
      const ModelEval me = eval_model(model, s.q, s.qd);
      const LagrangeEval ref = reference_lagrange(cs.params, model.basis(), s.q, s.qd);
      const int d = model.dof();
      for (int i = 0; i < d; ++i)
        for (int j = 0; j < d; ++j) {
          worst_m = std::max(worst_m, std::abs(me.M(i, j) - ref.M(i, j)) / mass_scale(ref.M, i, j));
          worst_md = std::max(worst_md, std::abs(me.Mdot(i, j) - ref.Mdot(i, j)) /
                                            (mass_scale(ref.M, i, j) * s.qd.cwiseAbs().sum()));
        }
      const Eom corr = thesis::appendix_a(cs.params, Lambdas::from_basis(model.basis()), s.q, s.qd,
                                          thesis::kAllFixes);
      const VectorXd sc = row_scale(corr, s.qd, ref.f_non);
      worst_f = std::max(worst_f, max_rel(me.f, ref.f_non, sc, Blk{0, d}));
    }
    report(cs.name + " model M vs energies", worst_m);
    report(cs.name + " model Mdot vs d/dt M", worst_md);
    report(cs.name + " model f_non vs Lagrange", worst_f);
    EXPECT_LT(worst_m, kAgreeRel) << cs.name;
    EXPECT_LT(worst_md, kAgreeRel) << cs.name;
    EXPECT_LT(worst_f, kAgreeRel) << cs.name;
  }
}

TEST(ModelVsEnergies, ForwardDynamicsSolvesEquation26) {
  // M qdd + D qd + K q = B u + f_non with the model's own M, D, K, f_non; D with sway damping and
  // modal cable damping so that every term is exercised.
  for (int n = 0; n <= 5; ++n) {
    for (bool heavy : {false, true}) {
      CraneParams p = heavy ? heavy_cable_params(n) : section34_params(n);
      p.sway_damping = 0.3;
      if (n > 0) p.cable_damping_ratio = 0.05;
      const CraneModel model(p);
      auto ws = model.make_workspace();
      std::mt19937_64 rng(test_seed() + 31 * n + heavy);
      std::uniform_real_distribution<double> u(-1.0, 1.0);
      double worst = 0.0;
      for (const State& s : random_states(p, 20)) {
        const Eigen::Vector2d input(1000.0 * u(rng), 500.0 * u(rng));
        const int d = model.dof();
        VectorXd qdd(d), f(d);
        MatrixXd m(d, d), k(d, d);
        model.forward_dynamics(s.q, s.qd, input, qdd, ws);
        model.mass_matrix(s.q, m, ws);
        model.stiffness_matrix(s.q, k);
        model.nonlinear_forces(s.q, s.qd, f, ws);
        VectorXd bu = VectorXd::Zero(d);
        bu.head<2>() = input;
        const MatrixXd& dmp = model.damping_matrix();
        const VectorXd res = m * qdd + dmp * s.qd + k * s.q - bu - f;
        const VectorXd sc = ((m.cwiseAbs() * qdd.cwiseAbs()) + dmp.cwiseAbs() * s.qd.cwiseAbs() +
                             k.cwiseAbs() * s.q.cwiseAbs() + bu.cwiseAbs() + f.cwiseAbs())
                                .array()
                                .max(1e-300);
        worst = std::max(worst, (res.cwiseAbs().array() / sc.array()).maxCoeff());
      }
      report(fmt::format("forward_dynamics residual of (2.6), N = {}, heavy = {}", n, heavy), worst);
      // Not kAgreeRel: qdd comes from an LLT solve, whose residual grows with cond(M) (the light
      // even-mode block of M_44 against M_11 ~ 5e2 kg); observed <= 1e-10 for N = 5.
      EXPECT_LT(worst, 1e-8) << "N = " << n;
    }
  }
}

// ======================================================== 2. Section 2.4 printed mass matrices

TEST(Section24, McwMy1wMy2wAsPrintedAgreeWithEnergies) {
  for (const Case& cs : all_cases()) {
    const CraneModel model(cs.params);
    const Lambdas lam = Lambdas::from_basis(model.basis());
    double w_cw = 0.0, w_y1 = 0.0, w_y2 = 0.0, w_sum = 0.0;
    for (const State& s : random_states(cs.params, 2)) {
      const VecS<double> q = s.q;
      const MatrixXd ref_total = reference_mass(cs.params, model.basis(), q);
      const MatrixXd cw = thesis::section241_m_cw(cs.params, lam, q);
      const MatrixXd y1 = thesis::section242_m_y1w(cs.params, cs.params.modes, q);
      const MatrixXd y2 = thesis::section243_m_y2w(cs.params, lam, q);
      const ModelEval me = eval_model(model, s.q, s.qd);
      const Blk all{0, model.dof()};
      w_cw = std::max(w_cw, mass_block_rel(cw, quadrature_cable_mass(cs.params, model.basis(), q),
                                           ref_total, all, all));
      w_y1 = std::max(w_y1, mass_block_rel(y1, winch_trolley_mass(cs.params, q), ref_total, all, all));
      w_y2 = std::max(w_y2, mass_block_rel(y2, quadrature_payload_mass(cs.params, model.basis(), q),
                                           ref_total, all, all));
      w_sum = std::max(w_sum, mass_block_rel(cw + y1 + y2, me.M, me.M, all, all));
    }
    report(cs.name + " 2.4.1 M_cw vs cable quadrature", w_cw);
    report(cs.name + " 2.4.2 M_y1w", w_y1);
    report(cs.name + " 2.4.3 M_y2w vs payload velocity", w_y2);
    report(cs.name + " 2.4.4 M_cw + M_y1w + M_y2w vs model", w_sum);
    EXPECT_LT(w_cw, kAgreeRel) << cs.name;
    EXPECT_LT(w_y1, kAgreeRel) << cs.name;
    EXPECT_LT(w_y2, kAgreeRel) << cs.name;
    EXPECT_LT(w_sum, kAgreeRel) << cs.name;
  }
}

// ====================================================================== 3. Appendix A.1: M_ij

struct MEntry {
  int bi, bj;
  std::uint32_t fix;  // 0: printed correctly
  int min_modes;
};

TEST(AppendixA_MassMatrix, EntryByEntryVerdicts) {
  // Errata: M_13 (sign of rho A l Lambda_2 q_e), M_14 (m2 missing on Psi_l), M_33 (sign of
  // 2 rho A l^2 Lambda_21 q_e). All other entries agree.
  const std::vector<MEntry> entries = {
      {1, 1, 0, 0}, {1, 2, 0, 0}, {1, 3, thesis::kFixM13, 1}, {1, 4, thesis::kFixM14, 1},
      {2, 2, 0, 0}, {2, 3, 0, 0}, {2, 4, 0, 0},               {3, 3, thesis::kFixM33, 1},
      {3, 4, 0, 0}, {4, 4, 0, 0}};
  for (const MEntry& en : entries) {
    for (const Case& cs : all_cases()) {
      const int n = cs.params.modes;
      const Blk bi = blk(en.bi, n), bj = blk(en.bj, n);
      if (bi.size == 0 || bj.size == 0) continue;
      const CraneModel model(cs.params);
      const Lambdas lam = Lambdas::from_basis(model.basis());
      double printed = 0.0, corrected = 0.0;
      for (const State& s : random_states(cs.params, 3)) {
        const ModelEval me = eval_model(model, s.q, s.qd);
        const Eom pr = thesis::thesis_appendix_a(cs.params, model.basis(), s.q, s.qd);
        const Eom co = thesis::appendix_a(cs.params, lam, s.q, s.qd, thesis::kAllFixes);
        printed = std::max(printed, mass_block_rel(pr.M, me.M, me.M, bi, bj));
        corrected = std::max(corrected, mass_block_rel(co.M, me.M, me.M, bi, bj));
      }
      const std::string tag = fmt::format("{} M_{}{}", cs.name, en.bi, en.bj);
      report(tag + " printed", printed);
      EXPECT_LT(corrected, kAgreeRel) << tag << " corrected";
      if (en.fix != 0 && n >= en.min_modes) {
        EXPECT_GT(printed, kDisagreeRel) << tag << ": erratum must stay visible";
      } else {
        EXPECT_LT(printed, kAgreeRel) << tag << ": printed entry agrees";
      }
    }
  }
}

// ================================================================== 4. Appendix A.2: G_non

TEST(AppendixA_Gravity, GnonEntryByEntryAtRest) {
  // G_n,1, G_n,2, G_n,4 agree; G_n,3 has the sign of its cable term flipped.
  for (const Case& cs : all_cases()) {
    const int n = cs.params.modes;
    const CraneModel model(cs.params);
    const Lambdas lam = Lambdas::from_basis(model.basis());
    double printed[5] = {0, 0, 0, 0, 0}, corrected[5] = {0, 0, 0, 0, 0};
    for (const State& s : random_states(cs.params, 4)) {
      const VectorXd zero = VectorXd::Zero(s.qd.size());
      const ModelEval me = eval_model(model, s.q, zero);
      const Eom pr = thesis::thesis_appendix_a(cs.params, model.basis(), s.q, zero);
      const Eom co = thesis::appendix_a(cs.params, lam, s.q, zero, thesis::kAllFixes);
      const VectorXd sc = (co.G_non.cwiseAbs() + me.f0.cwiseAbs()).array().max(1e-300);
      EXPECT_LT((pr.C_non * zero).norm(), 1e-300);
      for (int b = 1; b <= 4; ++b) {
        if (blk(b, n).size == 0) continue;
        printed[b] = std::max(printed[b], max_rel(pr.G_non, me.f0, sc, blk(b, n)));
        corrected[b] = std::max(corrected[b], max_rel(co.G_non, me.f0, sc, blk(b, n)));
      }
    }
    for (int b = 1; b <= 4; ++b) {
      if (blk(b, n).size == 0) continue;
      const std::string tag = fmt::format("{} G_n,{}", cs.name, b);
      report(tag + " printed", printed[b]);
      EXPECT_LT(corrected[b], kAgreeRel) << tag << " corrected";
      if (b == 3) {
        EXPECT_GT(printed[b], kDisagreeRel) << tag << ": erratum must stay visible";
      } else {
        EXPECT_LT(printed[b], kAgreeRel) << tag << ": printed entry agrees";
      }
    }
  }
}

// ================================================================= 5. Appendix A.2: C_non qdot

TEST(AppendixA_Nonlinear, PrintedVelocityTermsDisagreeRowByRow) {
  // The velocity part C_non qdot = f_non(q, qd) - f_non(q, 0), row by row. As printed, rows 1-3
  // are wrong for every N (C_n,12/13/21/31), row 4 for N >= 1.
  for (const Case& cs : all_cases()) {
    const int n = cs.params.modes;
    const CraneModel model(cs.params);
    const Lambdas lam = Lambdas::from_basis(model.basis());
    double printed[5] = {0, 0, 0, 0, 0}, corrected[5] = {0, 0, 0, 0, 0};
    for (const State& s : random_states(cs.params, 5)) {
      const ModelEval me = eval_model(model, s.q, s.qd);
      const VectorXd vel = me.f - me.f0;
      const Eom pr = thesis::thesis_appendix_a(cs.params, model.basis(), s.q, s.qd);
      const Eom co = thesis::appendix_a(cs.params, lam, s.q, s.qd, thesis::kAllFixes);
      const VectorXd sc = row_scale(co, s.qd, me.f);
      for (int b = 1; b <= 4; ++b) {
        if (blk(b, n).size == 0) continue;
        printed[b] = std::max(printed[b], max_rel(pr.C_non * s.qd, vel, sc, blk(b, n)));
        corrected[b] = std::max(corrected[b], max_rel(co.C_non * s.qd, vel, sc, blk(b, n)));
      }
    }
    for (int b = 1; b <= 4; ++b) {
      if (blk(b, n).size == 0) continue;
      const std::string tag = fmt::format("{} row {} C_non qdot", cs.name, b);
      report(tag + " printed", printed[b]);
      report(tag + " corrected", corrected[b]);
      EXPECT_LT(corrected[b], kAgreeRel) << tag << " corrected";
      EXPECT_GT(printed[b], kDisagreeRel) << tag << ": printed row must stay wrong";
    }
  }
}

TEST(AppendixA_Nonlinear, EachErratumAloneIsVisibleAndItsCorrectionAgrees) {
  // f_non with all errata corrected except one: only that erratum's row disagrees, by more than
  // kDisagreeRel when N >= min_modes, and agrees for smaller N (the misprinted term vanishes).
  // The entries of C_n,ij / G_n,i not listed in c_errata() are used as printed throughout, so
  // "all fixes agree" verifies them (C_n,11, the rest of C_n,12/13/14/21/22/24/42, C_n,23 = -C_n,32,
  // C_n,33, C_n,34 = -C_n,43', G_n,1/2/4).
  for (const CErratum& er : c_errata()) {
    for (const Case& cs : all_cases()) {
      const int n = cs.params.modes;
      const CraneModel model(cs.params);
      const Lambdas lam = Lambdas::from_basis(model.basis());
      double worst[5] = {0, 0, 0, 0, 0}, all_fixed = 0.0;
      for (const State& s : random_states(cs.params, 6)) {
        const ModelEval me = eval_model(model, s.q, s.qd);
        const Eom co = thesis::appendix_a(cs.params, lam, s.q, s.qd, thesis::kAllFixes);
        const Eom one = thesis::appendix_a(cs.params, lam, s.q, s.qd, thesis::kAllFixes & ~er.bit);
        const VectorXd sc = row_scale(co, s.qd, me.f);
        all_fixed = std::max(all_fixed, max_rel(co.f_non(s.qd), me.f, sc, Blk{0, 3 + n}));
        for (int b = 1; b <= 4; ++b) {
          if (blk(b, n).size == 0) continue;
          worst[b] = std::max(worst[b], max_rel(one.f_non(s.qd), me.f, sc, blk(b, n)));
        }
      }
      EXPECT_LT(all_fixed, kAgreeRel) << cs.name << ": corrected Appendix A reproduces the model";
      for (int b = 1; b <= 4; ++b) {
        if (blk(b, n).size == 0) continue;
        const std::string tag = fmt::format("{} {} -> row {}", cs.name, er.name, b);
        if (b == er.row && n >= er.min_modes) {
          report(tag, worst[b]);
          EXPECT_GT(worst[b], kDisagreeRel) << tag << ": erratum must stay visible";
        } else {
          EXPECT_LT(worst[b], kAgreeRel) << tag << ": agrees";
        }
      }
    }
  }
}

TEST(AppendixA_Nonlinear, CorrectedFormsHoldForGenericLambdas) {
  // The corrected entries are basis-independent identities: with arbitrary Lambda matrices (only
  // Lambda_11, Lambda_22, Lambda_33 symmetric, as defined) they reproduce the Lagrangian of the
  // Section 2.4 energies written with the same Lambdas. This rules out corrections that hold only
  // because Lambda_1 = Lambda_2 or Lambda_12 + Lambda_12' = Lambda_22 for the project's basis.
  std::mt19937_64 rng(test_seed() + 99);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int n = 1; n <= 3; ++n) {
    for (const CraneParams& p : {section34_params(n), heavy_cable_params(n)}) {
      Lambdas lam;
      lam.l1 = RowVectorXd::NullaryExpr(n, [&] { return u(rng); });
      lam.l2 = RowVectorXd::NullaryExpr(n, [&] { return u(rng); });
      lam.l21 = RowVectorXd::NullaryExpr(n, [&] { return u(rng); });
      lam.psi_l = RitzBasis(n).psi_tip();
      lam.l12 = MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
      MatrixXd a = MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
      lam.l11 = a * a.transpose() + MatrixXd::Identity(n, n);
      a = MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
      lam.l22 = a * a.transpose() + MatrixXd::Identity(n, n);
      a = MatrixXd::NullaryExpr(n, n, [&] { return u(rng); });
      lam.l33 = a * a.transpose() + MatrixXd::Identity(n, n);
      double worst_m = 0.0, worst_f = 0.0;
      for (const State& s : random_states(p, 7)) {
        const LagrangeEval ref = generic_lagrange(p, lam, s.q, s.qd);
        const Eom co = thesis::appendix_a(p, lam, s.q, s.qd, thesis::kAllFixes);
        const Blk all{0, 3 + n};
        // Generic Lambdas need not give a positive definite M: scale by the diagonal magnitudes.
        MatrixXd absdiag = ref.M.cwiseAbs();
        for (int i = 0; i < 3 + n; ++i)
          for (int j = 0; j < 3 + n; ++j)
            worst_m = std::max(worst_m, std::abs(co.M(i, j) - ref.M(i, j)) /
                                            std::sqrt(absdiag(i, i) * absdiag(j, j)));
        worst_f = std::max(worst_f, max_rel(co.f_non(s.qd), ref.f_non, row_scale(co, s.qd, ref.f_non), all));
      }
      const std::string tag = fmt::format("generic Lambda, m2 = {}, N = {}", p.payload_mass, n);
      report(tag + " M", worst_m);
      report(tag + " f_non", worst_f);
      EXPECT_LT(worst_m, kAgreeRel) << tag;
      EXPECT_LT(worst_f, kAgreeRel) << tag;
    }
  }
}

// ========================================================================= 6. power balance

// Max over states of |qd' (f_with_errata - f_corrected)| / sum_i |qd_i| scale_i.
double power_rel(const Case& cs, std::uint32_t fixes, std::uint64_t salt) {
  const CraneModel model(cs.params);
  const Lambdas lam = Lambdas::from_basis(model.basis());
  double worst = 0.0;
  for (const State& s : random_states(cs.params, salt)) {
    const ModelEval me = eval_model(model, s.q, s.qd);
    const Eom co = thesis::appendix_a(cs.params, lam, s.q, s.qd, thesis::kAllFixes);
    const Eom wrong = thesis::appendix_a(cs.params, lam, s.q, s.qd, fixes);
    const double pw = s.qd.dot(wrong.f_non(s.qd) - co.f_non(s.qd));
    const double sc = s.qd.cwiseAbs().dot(row_scale(co, s.qd, me.f));
    worst = std::max(worst, std::abs(pw) / sc);
  }
  return worst;
}

TEST(AppendixA_Power, PowerOfEachErratum) {
  // qd' (f_non,thesis - f_non,true): zero for every state means the erratum does no work and is
  // invisible to an energy-conservation test.
  for (const CErratum& er : c_errata()) {
    for (const Case& cs : all_cases()) {
      // A power-neutral erratum is checked for every N; one that does work only where it is visible.
      if (er.power == Power::kNotNeutral && cs.params.modes < er.min_modes) continue;
      const double pw = power_rel(cs, thesis::kAllFixes & ~er.bit, 8);
      const std::string tag = fmt::format("{} power of {}", cs.name, er.name);
      report(tag, pw);
      if (er.power == Power::kNeutral) {
        EXPECT_LT(pw, kAgreeRel) << tag << ": power-neutral";
      } else {
        EXPECT_GT(pw, kDisagreeRel) << tag << ": does work";
      }
    }
  }
}

TEST(AppendixA_Power, RigidRowErrataArePowerNeutralOnlyForARigidCable) {
  // C_n,12/13/21/31 together: the work cancels exactly at q_e = 0 (N = 0, the Chapter 4 model), so
  // an energy test cannot see them there; for N >= 1 a residual rho A r cos(th) Lambda_1 q_e
  // xdot phidot thetadot is left. The whole printed C_non behaves the same way.
  for (const Case& cs : all_cases()) {
    const double group = power_rel(cs, thesis::kAllFixes & ~kRigidRowFixes, 9);
    const double all_c = power_rel(cs, thesis::kAllFixes & ~kAllCFixes, 9);
    report(cs.name + " power of C_n,12+13+21+31", group);
    report(cs.name + " power of all C_non errata", all_c);
    if (cs.params.modes == 0) {
      EXPECT_LT(group, kAgreeRel) << cs.name;
      EXPECT_LT(all_c, kAgreeRel) << cs.name;
    } else {
      EXPECT_GT(group, kDisagreeRel) << cs.name;
      EXPECT_GT(all_c, kDisagreeRel) << cs.name;
    }
  }
}

TEST(AppendixA_Power, SkewPropertyOfSection25) {
  // qd' (C_non + Mdot/2) qd = 0 (Section 2.5) holds for the corrected C_non, and for the printed
  // C_non only when N = 0.
  for (const Case& cs : all_cases()) {
    const CraneModel model(cs.params);
    const Lambdas lam = Lambdas::from_basis(model.basis());
    double worst_pr = 0.0, worst_co = 0.0;
    for (const State& s : random_states(cs.params, 10)) {
      const ModelEval me = eval_model(model, s.q, s.qd);
      const Eom pr = thesis::appendix_a(cs.params, lam, s.q, s.qd, thesis::kAllFixes & ~kAllCFixes);
      const Eom co = thesis::appendix_a(cs.params, lam, s.q, s.qd, thesis::kAllFixes);
      const double sc = s.qd.cwiseAbs().dot(row_scale(co, s.qd, me.f));
      worst_pr = std::max(worst_pr, std::abs(s.qd.dot((pr.C_non + 0.5 * me.Mdot) * s.qd)) / sc);
      worst_co = std::max(worst_co, std::abs(s.qd.dot((co.C_non + 0.5 * me.Mdot) * s.qd)) / sc);
    }
    report(cs.name + " qd'(C_printed + Mdot/2)qd", worst_pr);
    EXPECT_LT(worst_co, kAgreeRel) << cs.name;
    if (cs.params.modes == 0) {
      EXPECT_LT(worst_pr, kAgreeRel) << cs.name;
    } else {
      EXPECT_GT(worst_pr, kDisagreeRel) << cs.name;
    }
  }
}

// ============================================================ 7. rigid cable (N = 0), by hand

// f_non for N = 0, derived directly from
//   T = 1/2 (m1 + mw + mu r phi) xd^2 + 1/2 (mw r^2/2 + mu r^3 phi) phd^2
//     + 1/2 mu int_0^l |v(x_hat)|^2 dx_hat + 1/2 m2 |v(l)|^2,
//   v(x_hat) = [xd - ld sin(th) - x_hat cos(th) thd, ld cos(th) - x_hat sin(th) thd], ld = -r phd,
//   V = -g cos(th) (m2 l + mu l^2/2):
// M11 = m1 + mw + m2 + mu L, M22 = r^2 (mw/2 + m2 + mu L) (constant since r phi + l = L),
// M12 = r s (m2 + mu l), M13 = -c (m2 l + mu l^2/2), M33 = m2 l^2 + mu l^3/3, M23 = 0, and
//   f1 = mu r^2 s phd^2 - 2 r c (m2 + mu l) phd thd - s (m2 l + mu l^2/2) thd^2
//   f2 = -r (m2 l + mu l^2/2) thd^2 - g r c (m2 + mu l)
//   f3 = r (2 m2 l + mu l^2) phd thd - g s (m2 l + mu l^2/2)
Eigen::Vector3d rigid_f_non_by_hand(const CraneParams& p, const VectorXd& q, const VectorXd& qd) {
  const double mu = p.cable_mass_per_length(), r = p.winch_radius, m2 = p.payload_mass,
               g = p.gravity;
  const double l = p.nominal_length - r * q(1), s = std::sin(q(2)), c = std::cos(q(2));
  const double phd = qd(1), thd = qd(2);
  const double gp = m2 * l + 0.5 * mu * l * l;
  return {mu * r * r * s * phd * phd - 2.0 * r * c * (m2 + mu * l) * phd * thd - s * gp * thd * thd,
          -r * gp * thd * thd - g * r * c * (m2 + mu * l),
          r * (2.0 * m2 * l + mu * l * l) * phd * thd - g * s * gp};
}

TEST(RigidCable, HandDerivedFnonMatchesModelAndNotThePrintedAppendix) {
  for (const CraneParams& p : {section34_params(0), heavy_cable_params(0)}) {
    const CraneModel model(p);
    double worst_model = 0.0, worst_printed[4] = {0, 0, 0, 0};
    for (const State& s : random_states(p, 11)) {
      const ModelEval me = eval_model(model, s.q, s.qd);
      const Eigen::Vector3d hand = rigid_f_non_by_hand(p, s.q, s.qd);
      const Eom co = thesis::appendix_a(p, Lambdas::from_basis(model.basis()), s.q, s.qd,
                                        thesis::kAllFixes);
      const Eom pr = thesis::thesis_appendix_a(p, model.basis(), s.q, s.qd);
      const VectorXd sc = row_scale(co, s.qd, me.f);
      worst_model = std::max(worst_model, max_rel(hand, me.f, sc, Blk{0, 3}));
      for (int b = 1; b <= 3; ++b)
        worst_printed[b] = std::max(worst_printed[b], max_rel(pr.f_non(s.qd), hand, sc, blk(b, 0)));
    }
    report(fmt::format("rigid by hand vs model, m2 = {}", p.payload_mass), worst_model);
    EXPECT_LT(worst_model, kAgreeRel);
    for (int b = 1; b <= 3; ++b) {
      report(fmt::format("rigid printed row {} vs hand, m2 = {}", b, p.payload_mass),
             worst_printed[b]);
      EXPECT_GT(worst_printed[b], kDisagreeRel) << "row " << b;
    }
  }
}

// ==================================================== 8. Section 4.2: the reduction (4.4)

struct ReductionCheck {
  double row[2] = {0.0, 0.0};
};

// Max relative residual of (4.4) per row against the model's own accelerations.
ReductionCheck reduction_residual(const CraneParams& p, std::uint32_t fixes, bool printed_g_sign,
                                  bool at_rest, std::uint64_t salt) {
  const CraneModel model(p);
  auto ws = model.make_workspace();
  std::mt19937_64 rng(test_seed() + salt);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ReductionCheck out;
  for (State s : random_states(p, salt)) {
    if (at_rest) s.qd.setZero();
    const Eigen::Vector2d input(1000.0 * u(rng), 500.0 * u(rng));
    VectorXd qdd(3);
    model.forward_dynamics(s.q, s.qd, input, qdd, ws);
    const Eom eom = thesis::appendix_a(p, Lambdas::from_basis(model.basis()), s.q, s.qd, fixes);
    const thesis::RigidReduction red = thesis::reduction_44(eom, p.sway_damping, printed_g_sign);
    const Eigen::Vector2d res = red.residual(s.qd, qdd, input);
    // Scale: sum of the absolute terms of (4.4) with everything corrected.
    const Eom co = thesis::appendix_a(p, Lambdas::from_basis(model.basis()), s.q, s.qd,
                                      thesis::kAllFixes);
    const thesis::RigidReduction rc = thesis::reduction_44(co, p.sway_damping, false);
    const Eigen::Vector2d sc = (rc.M_bar.cwiseAbs() * qdd.head<2>().cwiseAbs() +
                                rc.B_bar.cwiseAbs() * s.qd.head<2>().cwiseAbs() +
                                rc.C_bar.cwiseAbs() * std::abs(s.qd(2)) + rc.G_bar.cwiseAbs() +
                                input.cwiseAbs())
                                   .array()
                                   .max(1e-300);
    for (int i = 0; i < 2; ++i) out.row[i] = std::max(out.row[i], std::abs(res(i)) / sc(i));
  }
  return out;
}

CraneParams rigid_params_with_sway_damping(bool heavy) {
  CraneParams p = heavy ? heavy_cable_params(0) : section34_params(0);
  p.sway_damping = 37.0;  // nonzero, so the c_theta of C_bar is exercised
  return p;
}

TEST(RigidReduction44, CorrectedReductionReproducesTheModel) {
  for (bool heavy : {false, true}) {
    const CraneParams p = rigid_params_with_sway_damping(heavy);
    const ReductionCheck rc = reduction_residual(p, thesis::kAllFixes, false, false, 12);
    report(fmt::format("(4.4) corrected, heavy = {}", heavy), std::max(rc.row[0], rc.row[1]));
    EXPECT_LT(rc.row[0], kAgreeRel);
    EXPECT_LT(rc.row[1], kAgreeRel);
  }
}

TEST(RigidReduction44, PrintedGbarSignIsWrongInRowOne) {
  // G_bar_1 = -M13/M33 G_n,3 - G_n,1 as printed; +M13/M33 G_n,3 follows from (4.1)-(4.3). Row 2 is
  // unaffected (M23 = 0). Checked at rest, where only G_bar and M_bar enter.
  for (bool heavy : {false, true}) {
    const CraneParams p = rigid_params_with_sway_damping(heavy);
    const ReductionCheck rc = reduction_residual(p, thesis::kAllFixes, true, true, 13);
    report(fmt::format("(4.4) printed G_bar at rest, heavy = {}, row 1", heavy), rc.row[0]);
    EXPECT_GT(rc.row[0], kDisagreeRel);
    EXPECT_LT(rc.row[1], kAgreeRel);
  }
}

TEST(RigidReduction44, PrintedCnEntriesMakeBbarAndCbarWrong) {
  // With the printed C_n,12, C_n,13, C_n,21, C_n,31 at q_e = 0 (and G_bar's sign corrected): B_bar
  // row 1 (via C_n,12 and C_n,31), C_bar_1 (via C_n,13) and B_bar row 2 (via C_n,21) are wrong.
  for (bool heavy : {false, true}) {
    const CraneParams p = rigid_params_with_sway_damping(heavy);
    const ReductionCheck rc = reduction_residual(p, thesis::kAllFixes & ~kRigidRowFixes, false,
                                                 false, 14);
    report(fmt::format("(4.4) printed C_n, heavy = {}, row 1", heavy), rc.row[0]);
    report(fmt::format("(4.4) printed C_n, heavy = {}, row 2", heavy), rc.row[1]);
    EXPECT_GT(rc.row[0], kDisagreeRel);
    EXPECT_GT(rc.row[1], kDisagreeRel);
    // And (4.4) fully as printed.
    const ReductionCheck all = reduction_residual(p, thesis::kPrinted, true, false, 14);
    EXPECT_GT(all.row[0], kDisagreeRel);
    EXPECT_GT(all.row[1], kDisagreeRel);
  }
}

TEST(RigidReduction44, MbarAndSection423EntriesAgree) {
  // M_bar of (4.4) (the Schur complement) and the entries/closed form of Section 4.2.3 agree with
  // the model's M at q_e = 0, for every N.
  for (const Case& cs : all_cases()) {
    const CraneModel model(cs.params);
    auto ws = model.make_workspace();
    double worst_entries = 0.0, worst_mbar = 0.0;
    for (State s : random_states(cs.params, 15)) {
      s.q.tail(cs.params.modes).setZero();
      MatrixXd m(model.dof(), model.dof());
      model.mass_matrix(s.q, m, ws);
      const thesis::Section423 t = thesis::section423(cs.params, s.q(1), s.q(2));
      const double printed[6] = {t.M11, t.M12, t.M13, t.M22, t.M23, t.M33};
      const int ij[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
      for (int k = 0; k < 6; ++k) {
        const int i = ij[k][0], j = ij[k][1];
        worst_entries = std::max(worst_entries, std::abs(printed[k] - m(i, j)) / mass_scale(m, i, j));
      }
      // Schur complement of the theta row/column of the rigid 3 x 3 block.
      const MatrixXd m3 = m.topLeftCorner(3, 3);
      const Eigen::Matrix2d schur =
          m3.topLeftCorner(2, 2) - m3.block(0, 2, 2, 1) * m3.block(2, 0, 1, 2) / m3(2, 2);
      Eom rigid;
      rigid.M = m3;
      rigid.C_non = MatrixXd::Zero(3, 3);
      rigid.G_non = VectorXd::Zero(3);
      const thesis::RigidReduction red = thesis::reduction_44(rigid, 0.0, false);
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j) {
          const double sc = mass_scale(m, i, j);
          worst_mbar = std::max(worst_mbar, std::abs(red.M_bar(i, j) - schur(i, j)) / sc);
          worst_mbar = std::max(worst_mbar, std::abs(t.M_bar_closed_form(i, j) - schur(i, j)) / sc);
        }
    }
    report(cs.name + " 4.2.3 entries", worst_entries);
    report(cs.name + " M_bar (4.4) and 4.2.3 closed form", worst_mbar);
    EXPECT_LT(worst_entries, kAgreeRel) << cs.name;
    EXPECT_LT(worst_mbar, kAgreeRel) << cs.name;
  }
}

// ============================================================== 9. Section 3.4: D_ee

TEST(Section34Damping, DeeIsNonSymmetricAndItsSymmetricPartIndefinite) {
  // Section 2.5 requires D_ee = D_ee' >= 0; the Section 3.4 value is neither. Its symmetric part
  // [12.4842 6.0385; 6.0385 1.2484] has eigenvalues 15.1140 and -1.3814 (det < 0), so qd' D qd < 0
  // for some qd: the "damping" feeds energy into the cable.
  const Eigen::Matrix2d d = thesis::section34_d_ee();
  EXPECT_GT(std::abs(d(0, 1) - d(1, 0)), 10.0);
  const Eigen::Matrix2d sym = 0.5 * (d + d.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(sym);
  std::cout << fmt::format("  [D_ee sym part eigenvalues] {:.6f} {:.6f}\n", es.eigenvalues()(0),
                           es.eigenvalues()(1));
  EXPECT_NEAR(es.eigenvalues()(0), -1.381383, 1e-6);
  EXPECT_NEAR(es.eigenvalues()(1), 15.113983, 1e-6);
  // The project refuses it unless explicitly allowed.
  CraneParams p = section34_params(2);
  p.cable_damping = d;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p.allow_indefinite_damping = true;
  EXPECT_NO_THROW(p.validate());
}

}  // namespace

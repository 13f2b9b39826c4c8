// The mu-tip law (3.18) and the PD baselines of Fig. 3.6 (src/controllers/mu_tip.cpp, pd.cpp):
// each output recomputed independently from CraneModel (mass matrix, potential and payload
// kinematics, differentiated numerically) and from the formulas written out here; the controller
// state's rate against a finite difference of the mu-tip position along a motion; zero tracking
// error gives the pure feedforward; invalid configurations are rejected naming the key; evaluate
// does not allocate.
//
// Parameters: thesis Section 3.4 (CraneParams defaults), N = 2 and 0, 2 % modal damping in place of
// the thesis' indefinite D_ee (docs/model.md, erratum 22). Random states come from a seeded
// std::mt19937 (seed printed; CRANELAB_TEST_SEED overrides).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "cranelab/controllers/massive_payload.h"
#include "cranelab/controllers/mu_tip.h"
#include "cranelab/crane_model.h"
#include "cranelab/trajectory.h"

#include "allocation_counter.h"
#include "test_params.h"

namespace cranelab {
namespace {

using Eigen::Matrix2d;
using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::VectorXd;

// Closed-form identities in double precision (observed <= 1e-14 relative).
constexpr double kRoundOff = 1e-11;
// Richardson-extrapolated central differences, h = 1e-3 on O(1) coordinates: truncation h^4 ~
// 1e-12, round-off eps / h ~ 1e-13, relative to the size of the differentiated terms.
constexpr double kFiniteDifference = 1e-7;

unsigned test_seed(unsigned offset) {
  const unsigned seed = test_params::base_seed(20261214u);
  std::printf("  [seed] %u (+%u)\n", seed, offset);
  return seed + offset;
}

// Section 3.4, axial modes damped at 2 % (modal) where there are any.
CraneParams section_34(int modes) {
  CraneParams p = test_params::section_34(modes);
  if (modes > 0) p.cable_damping_ratio = 0.02;
  return p;
}

TrajectorySegment row(double t0, double t1, Vector2d a, Vector2d b) { return {t0, t1, a, b}; }

QuinticTrajectory table_3_1() {
  return QuinticTrajectory(
      {row(0, 3, {0, 5}, {0, 5}), row(3, 7, {0, 5}, {4, 1}), row(7, 10, {4, 1}, {4, 1}),
       row(10, 14, {4, 1}, {3, 5}), row(14, 17, {3, 5}, {3, 5}), row(17, 21, {3, 5}, {-3, 4}),
       row(21, 25, {-3, 4}, {-3, 4}), row(25, 29, {-3, 4}, {0, 5}), row(29, 37, {0, 5}, {0, 5})});
}

StretchModel stretch_for(const CraneParams& p) {
  return p.modes > 0 ? StretchModel::kStatic : StretchModel::kNone;
}

MuTipConfig mu_tip_config(FlexJacobianForm form = FlexJacobianForm::kConsistent) {
  MuTipConfig c;  // Section 3.4 gains, with off-diagonal terms so index slips show
  c.mu = 0.95;
  c.lambda << 1.0, 0.2, 0.2, 1.5;
  c.kd << 1e4, 2e3, 2e3, 1.5e4;
  c.jacobian = form;
  return c;
}

struct State {
  VectorXd q, qdot;
};

// theta in +-0.4 rad, l in [1, 4.5] m, q_e around the static stretch, O(1) rates.
State random_state(std::mt19937& rng, const CraneModel& model) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int dof = model.dof();
  const double r = model.params().winch_radius, length = model.params().nominal_length;
  State s{VectorXd::Zero(dof), VectorXd::Zero(dof)};
  s.q(0) = 2.0 * u(rng);
  s.q(1) = (length - (2.75 + 1.75 * u(rng))) / r;
  s.q(2) = 0.4 * u(rng);
  const VectorXd stretch = model.hanging_equilibrium(s.q(1)).q;
  for (int k = 0; k < model.modes(); ++k) s.q(3 + k) = stretch(3 + k) * (1.0 + 0.5 * u(rng));
  s.qdot(0) = u(rng);
  s.qdot(1) = 5.0 * u(rng);
  s.qdot(2) = 0.5 * u(rng);
  for (int k = 0; k < model.modes(); ++k) s.qdot(3 + k) = 0.01 * u(rng);
  return s;
}

template <class F>
auto richardson(F f, double h) {
  auto d = [&](double hh) { return ((f(hh) - f(-hh)) / (2.0 * hh)).eval(); };
  return ((4.0 * d(0.5 * h) - d(h)) / 3.0).eval();
}

// ---------------------------------------------------------------------------------------------
// An independent evaluation of (3.18) from CraneModel and the formulas of Chapter 3.

struct Reference {
  Vector2d u, tau_c, tau_r, s_mu, zdot;
  Matrix2d m_rho, c_rho;
  Vector2d g_rho;
  double storage;
};

Vector2d psi_tip_times(const VectorXd& qe) {  // Psi_l q_e, Psi_l = [1, 0, -1, 0, ...]
  double v = 0.0;
  for (int k = 0; k < qe.size(); ++k) v += std::sin((k + 1) * M_PI / 2.0) * qe(k);
  return Vector2d(v, 0.0);
}

// J_flex|mu=1 (2 x (1 + N)), written from (3.1)/(3.2).
MatrixXd flex_jacobian(const CraneParams& p, const VectorXd& q) {
  const int n = p.modes;
  const double s = std::sin(q(2)), c = std::cos(q(2));
  const double pl = p.nominal_length - p.winch_radius * q(1) + psi_tip_times(q.tail(n))(0);
  MatrixXd j(2, 1 + n);
  j(0, 0) = -c * pl;
  j(1, 0) = -s * pl;
  for (int k = 0; k < n; ++k) {
    const double psi = std::sin((k + 1) * M_PI / 2.0);
    j(0, 1 + k) = -s * psi;
    j(1, 1 + k) = c * psi;
  }
  return j;
}

Matrix2d j_rigid(double r, double theta) {
  Matrix2d j;
  j << 1.0, r * std::sin(theta), 0.0, -r * std::cos(theta);
  return j;
}

// (3.6), second line: rhodot - (1 - mu) J_flex qbar_e_dot with the model's payload velocity.
Vector2d mu_tip_rate(const CraneModel& model, const VectorXd& q, const VectorXd& qdot, double mu) {
  return model.payload_velocity(q, qdot) -
         (1.0 - mu) * flex_jacobian(model.params(), q) * qdot.tail(1 + model.modes());
}

MatrixXd mass(const CraneModel& model, const VectorXd& q) {
  CraneModel::Workspace ws = model.make_workspace();
  MatrixXd m(model.dof(), model.dof());
  model.mass_matrix(q, m, ws);
  return m;
}

Reference reference_mu_tip(const CraneModel& model, const MuTipConfig& cfg,
                           const QuinticTrajectory& traj, double t, const State& s,
                           const Vector2d& z) {
  const CraneParams& p = model.params();
  const int n = p.modes, dof = model.dof();
  const double r = p.winch_radius;
  DesiredState d;
  DesiredMap(p, stretch_for(p)).evaluate(traj.evaluate(t), d);
  VectorXd qd(dof), qdotd(dof);
  qd << d.qa, 0.0, VectorXd(d.qe);
  qdotd << d.qa_dot, 0.0, VectorXd(d.qe_dot);

  Reference ref;
  ref.zdot = mu_tip_rate(model, s.q, s.qdot, cfg.mu) - mu_tip_rate(model, qd, qdotd, cfg.mu);
  ref.s_mu = ref.zdot + cfg.lambda * z;
  const Vector2d rhodot_r = d.rho.vel - cfg.lambda * z;
  const Vector2d rhoddot_r = d.rho.acc - cfg.lambda * ref.zdot;

  // (3.3) from the model: M_rr, C_r = -restricted Christoffel (qdot_e = 0), G_r = -dV/deta.
  const MatrixXd m = mass(model, s.q);
  std::vector<MatrixXd> dm(3);
  for (int k = 0; k < 3; ++k)
    dm[k] = richardson([&](double e) { VectorXd qq = s.q; qq(k) += e; return mass(model, qq); },
                       1e-3);
  Matrix2d c_r = Matrix2d::Zero();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 3; ++k)
        c_r(i, j) -= 0.5 * (dm[k](i, j) + dm[j](i, k) - dm[i](j, k)) * s.qdot(k);
  Vector2d g_r;
  for (int k = 0; k < 2; ++k)
    g_r(k) = -richardson(
        [&](double e) {
          VectorXd qq = s.q;
          qq(k) += e;
          return Eigen::Matrix<double, 1, 1>(model.potential_energy(qq));
        },
        1e-3)(0);
  const Matrix2d m_rr = m.topLeftCorner<2, 2>();

  // (3.4): d(J^-1)/dt by differentiating J^-1 along theta.
  const Matrix2d ji = j_rigid(r, s.q(2)).inverse();
  const Matrix2d dji =
      richardson([&](double e) { return Matrix2d(j_rigid(r, s.q(2) + e).inverse()); }, 1e-3) *
      s.qdot(2);
  ref.m_rho = ji.transpose() * m_rr * ji;
  ref.c_rho = ji.transpose() * c_r * ji - ji.transpose() * m_rr * dji;
  ref.g_rho = ji.transpose() * g_r;
  ref.tau_r = ref.m_rho * rhoddot_r - ref.c_rho * rhodot_r - ref.g_rho;
  ref.tau_c = ref.tau_r - cfg.kd * ref.s_mu;
  ref.u = j_rigid(r, s.q(2)).transpose() * ref.tau_c;

  // nu of (3.13) with M_hat_ee = B_e' M B_e and K_hat_ee = diag(0, K_ee) built as matrices.
  const Vector2d e = model.payload_velocity(s.q, s.qdot) - rhodot_r;
  MatrixXd be(dof, 1 + n);
  be.topRows(2) = -ji * flex_jacobian(p, s.q);
  be.bottomRows(1 + n).setIdentity();
  VectorXd ve(1 + n), qe_err(1 + n);
  ve(0) = s.qdot(2);
  qe_err(0) = s.q(2);  // theta_d = 0, but K_hat_ee has no theta entry
  if (n > 0) {
    ve.tail(n) = s.qdot.tail(n) - VectorXd(d.qe_dot);
    qe_err.tail(n) = s.q.tail(n) - VectorXd(d.qe);
  }
  MatrixXd k(dof, dof);
  model.stiffness_matrix(s.q, k);
  MatrixXd k_hat = MatrixXd::Zero(1 + n, 1 + n);
  k_hat.bottomRightCorner(n, n) = k.bottomRightCorner(n, n);
  const double t_e = 0.5 * ve.dot(be.transpose() * m * be * ve);
  const double v_e = 0.5 * qe_err.dot(k_hat * qe_err);
  ref.storage = 0.5 * e.dot(ref.m_rho * e) + (1.0 - cfg.mu) * (t_e + v_e);
  return ref;
}

struct Evaluation {
  ControlOutput out;
  VectorXd zdot;
};

Evaluation evaluate(const Controller& c, double t, const State& s, const VectorXd& z) {
  Evaluation e;
  e.zdot = VectorXd::Zero(c.state_size());
  c.evaluate(t, s.q, s.qdot, z, e.zdot, e.out);
  return e;
}

int diagnostic(const Controller& c, const std::string& name) {
  const auto names = c.diagnostic_names();
  for (int i = 0; i < static_cast<int>(names.size()); ++i)
    if (names[i].name == name) return i;
  ADD_FAILURE() << "no diagnostic " << name;
  return 0;
}

// ---------------------------------------------------------------------------------------------

TEST(MuTip, InterfaceShape) {
  for (int n : {0, 2}) {
    const CraneParams p = section_34(n);
    const auto c = make_mu_tip_controller(mu_tip_config(), p, table_3_1(), stretch_for(p));
    EXPECT_EQ(c->name(), "mu_tip");
    EXPECT_EQ(c->equation(), "(3.18)");
    EXPECT_TRUE(c->has_passivity_theorem());
    EXPECT_EQ(c->state_size(), 2);
    EXPECT_EQ(c->state_names().size(), 2u);
    const CraneModel model(p);
    State s{model.hanging_equilibrium(1.0).q, VectorXd::Zero(model.dof())};
    const Evaluation e = evaluate(*c, 1.0, s, VectorXd::Zero(2));
    const auto names = c->diagnostic_names();
    ASSERT_EQ(static_cast<int>(names.size()), e.out.diagnostics.size());
    for (const auto& name : {"s_mu_x", "s_mu_y",
                             "rho_tilde_mu_dot_x", "rho_tilde_mu_dot_y", "tau_hat_c_x",
                             "tau_hat_c_y"})
      diagnostic(*c, name);
    for (const auto& ch : names) EXPECT_FALSE(ch.unit.empty()) << ch.name;
    EXPECT_NO_THROW(c->check_plant(3 + n));
    if (n > 0) EXPECT_THROW(c->check_plant(3 + n + 1), std::invalid_argument);
    if (n > 0) EXPECT_THROW(c->check_plant(3), std::invalid_argument);
    if (n == 0) EXPECT_NO_THROW(c->check_plant(5));  // a rigid design reads x_a, phi, theta only
    if (n == 0) EXPECT_THROW(c->check_plant(2), std::invalid_argument);
  }
}

// At random states and times the law equals (3.18) recomputed from the model.
TEST(MuTip, LawMatchesAnIndependentEvaluationOf318) {
  std::mt19937 rng(test_seed(1));
  std::uniform_real_distribution<double> u(-1.0, 1.0), ut(0.0, 37.0);
  for (int n : {0, 2}) {
    const CraneParams p = section_34(n);
    const CraneModel model(p);
    for (const FlexJacobianForm form :
         {FlexJacobianForm::kConsistent}) {  // kPrinted differs by design: see below
      const MuTipConfig cfg = mu_tip_config(form);
      const auto c = make_mu_tip_controller(cfg, p, table_3_1(), stretch_for(p));
      for (int trial = 0; trial < 8; ++trial) {
        const State s = random_state(rng, model);
        const double t = ut(rng);
        const VectorXd z = Vector2d(0.3 * u(rng), 0.3 * u(rng));
        const Reference ref = reference_mu_tip(model, cfg, table_3_1(), t, s, z);
        const Evaluation e = evaluate(*c, t, s, z);
        SCOPED_TRACE("N=" + std::to_string(n) + " t=" + std::to_string(t));
        const double tau_scale = ref.tau_r.norm() + ref.tau_c.norm();
        EXPECT_LT((e.zdot - ref.zdot).norm(), kRoundOff * (1.0 + ref.zdot.norm()));
        EXPECT_LT((e.out.passive_output - ref.s_mu).norm(), kRoundOff * (1.0 + ref.s_mu.norm()));
        EXPECT_LT((e.out.passive_input + cfg.kd * ref.s_mu).norm(), kRoundOff * tau_scale);
        const Vector2d tau_c(e.out.diagnostics(diagnostic(*c, "tau_hat_c_x")),
                             e.out.diagnostics(diagnostic(*c, "tau_hat_c_y")));
        EXPECT_LT((tau_c - ref.tau_c).norm(), kFiniteDifference * tau_scale)
            << tau_c.transpose() << " vs " << ref.tau_c.transpose();
        EXPECT_LT((e.out.u - ref.u).norm(), kFiniteDifference * (1.0 + ref.u.norm()));
        EXPECT_NEAR(e.out.storage, ref.storage, kFiniteDifference * (1.0 + ref.storage));
        EXPECT_GE(e.out.storage, 0.0);
        const Vector2d zd(e.out.diagnostics(diagnostic(*c, "rho_tilde_mu_dot_x")),
                          e.out.diagnostics(diagnostic(*c, "rho_tilde_mu_dot_y")));
        EXPECT_EQ(zd, e.zdot.head<2>());
      }
    }
  }
}

// kPrinted changes only the theta column of mu J_flex, by (1 - mu) r phi [c, s]: the law's rate
// shifts by exactly that times thetadot (the rest of the law is shared and tested above).
TEST(MuTip, PrintedJacobianShiftsTheRateByTheErratumTerm) {
  const CraneParams p = section_34(2);
  const CraneModel model(p);
  std::mt19937 rng(test_seed(2));
  const auto consistent =
      make_mu_tip_controller(mu_tip_config(), p, table_3_1(), StretchModel::kStatic);
  const auto printed = make_mu_tip_controller(mu_tip_config(FlexJacobianForm::kPrinted), p,
                                              table_3_1(), StretchModel::kStatic);
  for (int trial = 0; trial < 5; ++trial) {
    const State s = random_state(rng, model);
    const VectorXd z = Vector2d(0.1, -0.2);
    const double t = 5.0;
    const Evaluation a = evaluate(*consistent, t, s, z), b = evaluate(*printed, t, s, z);
    const double mu = mu_tip_config().mu;
    const Vector2d shift = (1.0 - mu) * p.winch_radius * s.q(1) *
                           Vector2d(std::cos(s.q(2)), std::sin(s.q(2))) * s.qdot(2);
    // theta_d = 0 and thetadot_d = 0, so the desired rate is the same in both forms.
    EXPECT_LT((b.zdot - a.zdot - shift).norm(), kRoundOff);
  }
}

// With theta held constant the mu-tip rate (3.6) is integrable: rho_mu = [x_a + r s phi
// - mu s Psi_l q_e, -r c phi + mu c Psi_l q_e] + const, and at the desired coordinates (theta_d = 0)
// rho_mu,d = [x_a,d, -r phi_d + mu Psi_l q_e,d] + const. The law's zdot must be the time derivative
// of their difference along a motion, here taken by finite differences (no Jacobian involved).
TEST(MuTip, StateRateIsTheTimeDerivativeOfTheMuTipPositionError) {
  for (int n : {0, 2}) {
    const CraneParams p = section_34(n);
    const CraneModel model(p);
    const MuTipConfig cfg = mu_tip_config();
    const QuinticTrajectory traj = table_3_1();
    const DesiredMap map(p, stretch_for(p));
    const auto c = make_mu_tip_controller(cfg, p, traj, stretch_for(p));
    const double r = p.winch_radius, theta = 0.15;
    const VectorXd stretch = model.hanging_equilibrium(10.0).q;
    // A smooth motion with theta fixed: trolley and winch sinusoids, q_e breathing around stretch.
    auto motion = [&](double t) {
      State s{VectorXd::Zero(3 + n), VectorXd::Zero(3 + n)};
      s.q << 1.0 + 0.5 * std::sin(1.3 * t), 10.0 + 3.0 * std::sin(0.7 * t), theta,
          stretch.tail(n) * (1.0 + 0.2 * std::sin(2.1 * t));
      s.qdot << 0.65 * std::cos(1.3 * t), 2.1 * std::cos(0.7 * t), 0.0,
          stretch.tail(n) * 0.42 * std::cos(2.1 * t);
      return s;
    };
    auto psi_qe = [&](const auto& qe) { return n == 0 ? 0.0 : psi_tip_times(VectorXd(qe))(0); };
    auto mu_tip_error = [&](double t) {
      const State s = motion(t);
      const double sn = std::sin(theta), cs = std::cos(theta);
      const double pq = psi_qe(s.q.tail(n));
      const Vector2d rho_mu(s.q(0) + r * sn * s.q(1) - cfg.mu * sn * pq,
                            -r * cs * s.q(1) + cfg.mu * cs * pq);
      DesiredState d;
      map.evaluate(traj.evaluate(t), d);
      const Vector2d rho_mu_d(d.qa(0), -r * d.qa(1) + cfg.mu * psi_qe(d.qe));
      return Vector2d(rho_mu - rho_mu_d);
    };
    for (const double t : {3.7, 5.1, 11.3, 18.2, 26.9}) {  // inside moving segments
      const Vector2d fd = richardson([&](double e) { return mu_tip_error(t + e); }, 1e-3);
      const Evaluation e = evaluate(*c, t, motion(t), Vector2d::Zero());
      EXPECT_LT((e.zdot - fd).norm(), kFiniteDifference * (1.0 + fd.norm()))
          << "N=" << n << " t=" << t << ": " << e.zdot.transpose() << " vs " << fd.transpose();
    }
  }
}

TEST(MuTip, InitialStateIsThePayloadPositionError) {
  for (int n : {0, 2}) {
    const CraneParams p = section_34(n);
    const CraneModel model(p);
    const auto c = make_mu_tip_controller(mu_tip_config(), p, table_3_1(), stretch_for(p));
    VectorXd q = model.hanging_equilibrium(4.0).q;
    q(0) = 0.3;
    q(2) = 0.1;
    VectorXd z(2);
    c->initialize(0.0, q, VectorXd::Zero(q.size()), z);
    const Vector2d expected = model.payload_position(q) - Vector2d(0.0, 5.0);
    EXPECT_LT((z - expected).norm(), kRoundOff);
  }
}

// On the desired motion with z = 0 the feedback vanishes, u is the feedforward (3.8) with
// rho_r = rho_d, and nu = 0.
TEST(MuTip, ZeroErrorGivesThePureFeedforward) {
  for (int n : {0, 2}) {
    const CraneParams p = section_34(n);
    const CraneModel model(p);
    const MuTipConfig cfg = mu_tip_config();
    const QuinticTrajectory traj = table_3_1();
    const auto c = make_mu_tip_controller(cfg, p, traj, stretch_for(p));
    const MassivePayload mp(p);
    for (const double t : {1.0, 4.2, 12.5, 19.0, 27.3}) {
      DesiredState d;
      DesiredMap(p, stretch_for(p)).evaluate(traj.evaluate(t), d);
      State s{VectorXd(3 + n), VectorXd(3 + n)};
      s.q << d.qa, 0.0, VectorXd(d.qe);
      s.qdot << d.qa_dot, 0.0, VectorXd(d.qe_dot);
      const Evaluation e = evaluate(*c, t, s, Vector2d::Zero());
      EXPECT_LT(e.out.passive_output.norm(), kRoundOff);
      EXPECT_LT(e.out.passive_input.norm(), kRoundOff * 1e4);  // K_d ~ 1e4
      EXPECT_LT(e.zdot.norm(), kRoundOff);
      PayloadTerms pt;
      mp.payload_terms(s.q, s.qdot, pt);
      const Vector2d tau_r = pt.mass * d.rho.acc - pt.coriolis * d.rho.vel - pt.gravity;
      const Vector2d u = j_rigid(p.winch_radius, 0.0).transpose() * tau_r;
      EXPECT_LT((e.out.u - u).norm(), kRoundOff * u.norm()) << "t=" << t;
      // The payload of the desired coordinates is on the trajectory, so nu vanishes.
      EXPECT_LT((model.payload_position(s.q) - d.rho.pos).norm(), 1e-12);
      EXPECT_LT(e.out.storage, kRoundOff);
    }
  }
}

TEST(MuTip, InvalidConfigurationsThrowNamingTheKey) {
  const CraneParams p = section_34(2);
  auto expect_throw = [&](const MuTipConfig& cfg, const std::string& key, StretchModel st) {
    try {
      make_mu_tip_controller(cfg, p, table_3_1(), st);
      ADD_FAILURE() << "no throw for " << key;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  };
  for (const double mu : {1.0, -0.1, 1.5, std::nan("")}) {
    MuTipConfig c = mu_tip_config();
    c.mu = mu;
    expect_throw(c, "mu = ", StretchModel::kStatic);
  }
  MuTipConfig ok = mu_tip_config();
  ok.mu = 0.0;
  EXPECT_NO_THROW(make_mu_tip_controller(ok, p, table_3_1(), StretchModel::kStatic));
  Matrix2d asym, indefinite, negative, nonfinite;
  asym << 1, 0.5, 0, 1;
  indefinite << 1, 2, 2, 1;
  negative = -Matrix2d::Identity();
  nonfinite << 1, 0, 0, std::nan("");
  for (const Matrix2d& m : {asym, indefinite, negative, nonfinite}) {
    MuTipConfig c = mu_tip_config();
    c.lambda = m;
    expect_throw(c, "lambda = ", StretchModel::kStatic);
    c = mu_tip_config();
    c.kd = m;
    expect_throw(c, "kd = ", StretchModel::kStatic);
  }
  expect_throw(mu_tip_config(), "stretch", StretchModel::kNone);  // flexible design needs q_e,d
  EXPECT_THROW(
      make_mu_tip_controller(mu_tip_config(), section_34(0), table_3_1(), StretchModel::kStatic),
      std::invalid_argument);
  for (const Matrix2d& m : {asym, indefinite, negative, nonfinite}) {
    PdConfig c;
    c.lambda = m;
    EXPECT_THROW(make_pd_controller(c, p, table_3_1(), StretchModel::kStatic),
                 std::invalid_argument);
    try {
      validate(c);
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("lambda = "), std::string::npos) << e.what();
    }
    c = PdConfig{};
    c.kd = m;
    try {
      validate(c);
      ADD_FAILURE();
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("kd = "), std::string::npos) << e.what();
    }
  }
}

// ---------------------------------------------------------------------------------------------
// PD baselines

TEST(Pd, EachFeedforwardMatchesAnIndependentEvaluation) {
  std::mt19937 rng(test_seed(3));
  std::uniform_real_distribution<double> ut(0.0, 37.0);
  for (int n : {0, 2}) {
    const CraneParams p = section_34(n);
    const CraneModel model(p);
    const QuinticTrajectory traj = table_3_1();
    for (const PdFeedforward ff :
         {PdFeedforward::kReference, PdFeedforward::kDesired, PdFeedforward::kGravity}) {
      PdConfig cfg;
      cfg.feedforward = ff;
      cfg.lambda << 2.0, 0.1, 0.1, 1.0;
      cfg.kd << 300.0, 20.0, 20.0, 100.0;
      const auto c = make_pd_controller(cfg, p, traj, stretch_for(p));
      EXPECT_EQ(c->state_size(), 0);
      EXPECT_FALSE(c->has_passivity_theorem());
      for (int trial = 0; trial < 4; ++trial) {
        const State s = random_state(rng, model);
        const double t = ut(rng);
        const TrajectoryPoint d = traj.evaluate(t);
        const Vector2d e = model.payload_position(s.q) - d.pos;
        const Vector2d ed = model.payload_velocity(s.q, s.qdot) - d.vel;
        // The (3.4) terms of the mu-tip reference (its z and mu do not enter them).
        const Reference r = reference_mu_tip(model, mu_tip_config(), traj, t, s, Vector2d::Zero());
        Vector2d tau_ff = -r.g_rho;
        if (ff == PdFeedforward::kReference)
          tau_ff += r.m_rho * (d.acc - cfg.lambda * ed) - r.c_rho * (d.vel - cfg.lambda * e);
        if (ff == PdFeedforward::kDesired) tau_ff += r.m_rho * d.acc - r.c_rho * d.vel;
        const Vector2d tau_c = tau_ff - cfg.kd * (ed + cfg.lambda * e);
        const Vector2d u = j_rigid(p.winch_radius, s.q(2)).transpose() * tau_c;
        const Evaluation ev = evaluate(*c, t, s, VectorXd());
        EXPECT_LT((ev.out.u - u).norm(), kFiniteDifference * (1.0 + u.norm()))
            << "N=" << n << " ff=" << static_cast<int>(ff);
        EXPECT_EQ(ev.out.passive_output, Vector2d::Zero());
        EXPECT_EQ(ev.out.storage, 0.0);
        EXPECT_EQ(static_cast<int>(c->diagnostic_names().size()), ev.out.diagnostics.size());
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------

TEST(MuTip, EvaluateDoesNotAllocate) {
  for (const auto& [n, basis] : {std::pair{0, RitzBasisKind::kSine}, std::pair{2, RitzBasisKind::kSine},
                                 std::pair{kMaxSineModes, RitzBasisKind::kSine},
                                 std::pair{kMaxModes, RitzBasisKind::kOrthonormal}}) {
    CraneParams p = section_34(n);
    p.basis = basis;
    const CraneModel model(p);
    std::mt19937 rng(test_seed(4));
    const State s = random_state(rng, model);
    for (const FlexJacobianForm form : {FlexJacobianForm::kConsistent, FlexJacobianForm::kPrinted}) {
      const auto mu = make_mu_tip_controller(mu_tip_config(form), p, table_3_1(), stretch_for(p));
      const auto pd = make_pd_controller(PdConfig{}, p, table_3_1(), stretch_for(p));
      const VectorXd z = Vector2d(0.1, 0.2);
      VectorXd zdot(2), none(0);
      ControlOutput out, out_pd;
      mu->evaluate(4.0, s.q, s.qdot, z, zdot, out);  // sizes the outputs once
      pd->evaluate(4.0, s.q, s.qdot, none, none, out_pd);
      AllocationCount count;
      for (const double t : {1.0, 4.0, 12.0, 40.0}) {
        mu->evaluate(t, s.q, s.qdot, z, zdot, out);
        pd->evaluate(t, s.q, s.qdot, none, none, out_pd);
      }
      EXPECT_EQ(count.stop(), 0) << "N=" << n;
      EXPECT_TRUE(out.u.allFinite() && out_pd.u.allFinite());
    }
  }
}

}  // namespace
}  // namespace cranelab

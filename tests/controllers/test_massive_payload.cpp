// The kinematic and massive-payload building blocks of the mu-tip law (thesis Section 3.2, (3.6)):
// payload Jacobians against the model's payload kinematics, the mu-tip rate's two printed lines,
// and the rigid terms (3.3)/(3.4) against finite differences of CraneModel::mass_matrix and
// CraneModel::potential_energy, their skew properties, and the (3.3) <-> (3.4) change of
// coordinates. Errata of the printed J_flex and C_rho are asserted to disagree.
//
// Random states come from a seeded std::mt19937 (seed printed; CRANELAB_TEST_SEED overrides).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "cranelab/controllers/massive_payload.h"
#include "cranelab/controllers/payload_jacobians.h"
#include "cranelab/crane_model.h"
#include "test_params.h"

namespace cranelab {
namespace {

using Eigen::Matrix2d;
using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::VectorXd;

// Round-off bound for closed-form identities evaluated in double precision (a few dozen flops
// on O(1) quantities; observed <= 1e-15 relative).
constexpr double kRoundOff = 1e-12;

unsigned test_seed(unsigned offset) {
  const unsigned seed = test_params::base_seed(20261214u);
  std::printf("  [seed] %u (+%u)\n", seed, offset);
  return seed + offset;
}

using test_params::section_34;

// rho_c A L = 503 kg against a 20 kg payload: every cable term is as large as the payload's.
CraneParams heavy_cable(int modes) {
  CraneParams p = section_34(modes);
  p.cable_density = 8e6;
  p.payload_mass = 20.0;
  return p;
}

std::vector<CraneParams> parameter_sets() {
  std::vector<CraneParams> out;
  for (int n : {0, 1, 2, 4}) {
    out.push_back(section_34(n));
    out.push_back(heavy_cable(n));
  }
  return out;
}

struct State {
  VectorXd q, qdot;
};

// theta in +-0.6 rad, l in [1, 4.5] m, q_e up to 3x the static stretch at l = 5 m, all rates O(1).
State random_state(std::mt19937& rng, const CraneModel& model) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int dof = model.dof();
  const double r = model.params().winch_radius, length = model.params().nominal_length;
  State s{VectorXd::Zero(dof), VectorXd::Zero(dof)};
  s.q(0) = 2.0 * u(rng);
  s.q(1) = (length - (2.75 + 1.75 * u(rng))) / r;
  s.q(2) = 0.6 * u(rng);
  const VectorXd stretch = model.hanging_equilibrium(0.0).q;
  for (int k = 0; k < model.modes(); ++k) s.q(3 + k) = stretch(3 + k) * (1.0 + 2.0 * u(rng));
  s.qdot(0) = u(rng);
  s.qdot(1) = 5.0 * u(rng);
  s.qdot(2) = 0.5 * u(rng);
  for (int k = 0; k < model.modes(); ++k) s.qdot(3 + k) = 0.05 * u(rng);
  return s;
}

MatrixXd mass(const CraneModel& model, const VectorXd& q) {
  CraneModel::Workspace ws = model.make_workspace();
  MatrixXd m(model.dof(), model.dof());
  model.mass_matrix(q, m, ws);
  return m;
}

// Central difference with one Richardson step: truncation error O(h^4).
template <class F>
auto richardson(F f, double h) {
  auto d = [&](double hh) { return ((f(hh) - f(-hh)) / (2.0 * hh)).eval(); };
  return ((4.0 * d(0.5 * h) - d(h)) / 3.0).eval();
}

// Richardson-extrapolated differences of O(1..1e3) functions with h = 1e-3 leave round-off
// ~ eps f / h ~ 1e-13 f and truncation ~ h^4 f^(5) ~ 1e-12 f: relative 1e-8 is a safe bound that
// still catches any wrong term (the cable terms of the heavy set are O(1) relative).
constexpr double kFiniteDifference = 1e-8;

// ---------------------------------------------------------------------------------------------
// Payload Jacobians

TEST(PayloadJacobians, RigidAndFlexJacobiansAreTheDerivativesOfThePayloadPosition) {
  std::mt19937 rng(test_seed(1));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const PayloadJacobians jac(p);
    for (int trial = 0; trial < 5; ++trial) {
      const State s = random_state(rng, model);
      const int dof = model.dof();
      FlexJacobian jf;
      jac.scaled_flex(s.q, 1.0, FlexJacobianForm::kConsistent, jf);
      MatrixXd full(2, dof);
      full << jac.rigid(s.q), jf;
      for (int k = 0; k < dof; ++k) {
        const double h = k < 3 ? 1e-3 : 1e-5;  // q_e are ~1e-2 m
        const Vector2d d = richardson(
            [&](double e) {
              VectorXd qq = s.q;
              qq(k) += e;
              return model.payload_position(qq);
            },
            h);
        EXPECT_LT((d - full.col(k)).norm(), kFiniteDifference * (1.0 + full.col(k).norm()))
            << "column " << k << " N=" << p.modes;
      }
    }
  }
}

TEST(PayloadJacobians, RatesAreTimeDerivativesAlongAMotion) {
  std::mt19937 rng(test_seed(2));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const PayloadJacobians jac(p);
    for (const FlexJacobianForm form : {FlexJacobianForm::kConsistent, FlexJacobianForm::kPrinted}) {
      const State s = random_state(rng, model);
      const double mu = 0.7;
      const Matrix2d djr = richardson([&](double e) { return jac.rigid(s.q + e * s.qdot); }, 1e-3);
      EXPECT_LT((djr - jac.rigid_rate(s.q, s.qdot)).norm(), kFiniteDifference);
      using Flex = Eigen::Matrix<double, 2, Eigen::Dynamic>;
      const Flex djf = richardson(
          [&](double e) {
            FlexJacobian jf;
            jac.scaled_flex(s.q + e * s.qdot, mu, form, jf);
            return Flex(jf);
          },
          1e-3);
      FlexJacobian rate;
      jac.scaled_flex_rate(s.q, s.qdot, mu, form, rate);
      EXPECT_LT((djf - rate).norm(), kFiniteDifference * (1.0 + rate.norm())) << "N=" << p.modes;
      EXPECT_LT((rigid_jacobian_inverse(p.winch_radius, s.q(2)) * jac.rigid(s.q) -
                 Matrix2d::Identity()).norm(),
                kRoundOff);
    }
  }
}

TEST(PayloadJacobians, MuOneReproducesThePayloadVelocityExactly) {
  std::mt19937 rng(test_seed(3));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const PayloadJacobians jac(p);
    for (int trial = 0; trial < 10; ++trial) {
      const State s = random_state(rng, model);
      const Vector2d v = model.payload_velocity(s.q, s.qdot);
      const Vector2d vmu = jac.mu_tip_rate(s.q, s.qdot, 1.0, FlexJacobianForm::kConsistent);
      EXPECT_LT((v - vmu).norm(), kRoundOff * (1.0 + v.norm())) << "N=" << p.modes;
      // kPrinted at mu = 1 is the same Jacobian.
      const Vector2d vp = jac.mu_tip_rate(s.q, s.qdot, 1.0, FlexJacobianForm::kPrinted);
      EXPECT_LT((v - vp).norm(), kRoundOff * (1.0 + v.norm()));
    }
  }
}

// (3.6) line 1: J_rigid etadot + mu J_flex qbar_e_dot; line 2: rhodot - (1 - mu) J_flex qbar_e_dot.
struct MuTipLines {
  Vector2d first, second, collocated;
};
MuTipLines mu_tip_lines(const CraneModel& model, const PayloadJacobians& jac, const State& s,
                        double mu, FlexJacobianForm form) {
  const int n1 = 1 + model.modes();
  FlexJacobian scaled;
  jac.scaled_flex(s.q, mu, form, scaled);
  MuTipLines out;
  out.first = jac.mu_tip_rate(s.q, s.qdot, mu, form);
  out.collocated = jac.rigid(s.q) * s.qdot.head<2>();
  const Eigen::MatrixXd flex = Eigen::MatrixXd(scaled) / mu;  // J_flex itself (mu > 0 here)
  out.second = model.payload_velocity(s.q, s.qdot) - (1.0 - mu) * flex * s.qdot.tail(n1);
  return out;
}

TEST(PayloadJacobians, ConsistentFormSatisfiesBothLinesOf36AndIsCollocatedAtMuZero) {
  std::mt19937 rng(test_seed(4));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const PayloadJacobians jac(p);
    for (const double mu : {0.25, 0.5, 0.95}) {
      const State s = random_state(rng, model);
      const MuTipLines l = mu_tip_lines(model, jac, s, mu, FlexJacobianForm::kConsistent);
      EXPECT_LT((l.first - l.second).norm(), kRoundOff * (1.0 + l.first.norm()));
    }
    const State s = random_state(rng, model);
    const Vector2d at_zero = jac.mu_tip_rate(s.q, s.qdot, 0.0, FlexJacobianForm::kConsistent);
    const Vector2d collocated = jac.rigid(s.q) * s.qdot.head<2>();
    EXPECT_LT((at_zero - collocated).norm(), kRoundOff * (1.0 + collocated.norm()));
  }
}

// Erratum: with r phi / mu in J_flex the two lines of (3.6) differ by (1 - mu) r phi / mu [c, s]
// thetadot (... times mu in line 1), and mu = 0 leaves r phi [c, s] thetadot instead of the
// collocated J_rigid etadot. The difference is O(r phi thetadot) ~ 0.1 m/s here: far from round-off.
TEST(PayloadJacobians, PrintedFormBreaksBothLinesOf36AndCollocationAtMuZero) {
  std::mt19937 rng(test_seed(5));
  constexpr double kVisible = 1e-3;  // [m/s]; observed differences are >= 1e-2
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const PayloadJacobians jac(p);
    State s = random_state(rng, model);
    s.q(1) = std::max(s.q(1), 5.0);  // r phi >= 0.5 m
    s.qdot(2) = 0.3;
    const double mu = 0.5;
    const MuTipLines l = mu_tip_lines(model, jac, s, mu, FlexJacobianForm::kPrinted);
    const double c = std::cos(s.q(2)), sn = std::sin(s.q(2));
    const double r_phi = p.winch_radius * s.q(1);
    // Predicted gap: line1 - line2 = (r phi (1 - mu) + (1 - mu) r phi (1 - mu) / mu) [c, s] thd
    //              = (1 - mu) r phi / mu [c, s] thetadot.
    const Vector2d predicted = (1.0 - mu) * r_phi / mu * Vector2d(c, sn) * s.qdot(2);
    EXPECT_GT((l.first - l.second).norm(), kVisible);
    EXPECT_LT((l.first - l.second - predicted).norm(), kRoundOff * (1.0 + l.first.norm()));
    const Vector2d at_zero = jac.mu_tip_rate(s.q, s.qdot, 0.0, FlexJacobianForm::kPrinted);
    const Vector2d collocated = jac.rigid(s.q) * s.qdot.head<2>();
    EXPECT_GT((at_zero - collocated).norm(), kVisible);
    EXPECT_LT((at_zero - collocated - r_phi * Vector2d(c, sn) * s.qdot(2)).norm(), kRoundOff);
  }
}

// ---------------------------------------------------------------------------------------------
// Massive-payload rigid terms (3.3)

// The rates (3.3) uses: qdot with qdot_e = 0.
VectorXd rigid_rates(const VectorXd& qdot) {
  VectorXd v = qdot;
  v.tail(v.size() - 3).setZero();
  return v;
}

TEST(MassivePayload, MassIsTheModelsEtaBlockAndItsRateTheModelsRate) {
  std::mt19937 rng(test_seed(6));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const MassivePayload mp(p);
    CraneModel::Workspace ws = model.make_workspace();
    for (int trial = 0; trial < 10; ++trial) {
      const State s = random_state(rng, model);
      RigidTerms rt;
      mp.rigid_terms(s.q, s.qdot, rt);
      const MatrixXd m = mass(model, s.q);
      EXPECT_LT((rt.mass - m.topLeftCorner<2, 2>()).norm(), kRoundOff * m.norm());
      MatrixXd md(model.dof(), model.dof());
      model.mass_matrix_rate(s.q, rigid_rates(s.qdot), md, ws);
      EXPECT_LT((rt.mass_rate - md.topLeftCorner<2, 2>()).norm(), kRoundOff * (1.0 + md.norm()));
    }
  }
}

// C_r,ij = -sum_k 1/2 (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) qdot_k over k in {x_a, phi, theta},
// with the derivatives of the model's full M taken by finite differences.
TEST(MassivePayload, CoriolisIsMinusTheRestrictedChristoffelMatrixOfTheModelsMass) {
  std::mt19937 rng(test_seed(7));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const MassivePayload mp(p);
    for (int trial = 0; trial < 4; ++trial) {
      const State s = random_state(rng, model);
      std::vector<MatrixXd> dm(3);
      for (int k = 0; k < 3; ++k)
        dm[k] = richardson(
            [&](double e) {
              VectorXd qq = s.q;
              qq(k) += e;
              return mass(model, qq);
            },
            1e-3);
      Matrix2d expected = Matrix2d::Zero();
      for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j)
          for (int k = 0; k < 3; ++k)
            expected(i, j) -= 0.5 * (dm[k](i, j) + dm[j](i, k) - dm[i](j, k)) * s.qdot(k);
      RigidTerms rt;
      mp.rigid_terms(s.q, s.qdot, rt);
      const double scale = dm[1].norm() + dm[2].norm();
      EXPECT_LT((rt.coriolis - expected).norm(), kFiniteDifference * scale * s.qdot.norm())
          << "N=" << p.modes << "\nC_r =\n" << rt.coriolis << "\nexpected\n" << expected;
      // Independent of qdot_e, as (3.3) says.
      RigidTerms rt0;
      mp.rigid_terms(s.q, rigid_rates(s.qdot), rt0);
      EXPECT_EQ(rt.coriolis, rt0.coriolis);
    }
  }
}

TEST(MassivePayload, TwoCoriolisPlusMassRateIsSkew) {
  std::mt19937 rng(test_seed(8));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const MassivePayload mp(p);
    for (int trial = 0; trial < 10; ++trial) {
      const State s = random_state(rng, model);
      RigidTerms rt;
      mp.rigid_terms(s.q, s.qdot, rt);
      const Matrix2d n = 2.0 * rt.coriolis + rt.mass_rate;
      EXPECT_LT((n + n.transpose()).norm(), kRoundOff * (1.0 + rt.mass_rate.norm()));
    }
  }
}

TEST(MassivePayload, GravityIsMinusTheGradientOfThePotentialInEta) {
  std::mt19937 rng(test_seed(9));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const MassivePayload mp(p);
    for (int trial = 0; trial < 10; ++trial) {
      const State s = random_state(rng, model);
      Vector2d expected;
      for (int k = 0; k < 2; ++k) {
        expected(k) = -richardson(
            [&](double e) {
              VectorXd qq = s.q;
              qq(k) += e;
              return Eigen::Matrix<double, 1, 1>(model.potential_energy(qq));
            },
            1e-3)(0);
      }
      RigidTerms rt;
      mp.rigid_terms(s.q, s.qdot, rt);
      EXPECT_LT((rt.gravity - expected).norm(), kFiniteDifference * (1.0 + expected.norm()))
          << "N=" << p.modes;
      // The thesis form: -g r c (m2 + rho A (l + Lambda_2 q_e)) - q_e' r K_ee q_e / (2 l).
      const double l = model.hoist_length(s.q);
      double thesis = -p.gravity * p.winch_radius * std::cos(s.q(2)) *
                      (p.payload_mass + model.mass_per_length() * l);
      if (p.modes > 0) {
        const Eigen::VectorXd qe = s.q.tail(p.modes);
        MatrixXd k(model.dof(), model.dof());
        model.stiffness_matrix(s.q, k);
        thesis += -p.gravity * p.winch_radius * std::cos(s.q(2)) * model.mass_per_length() *
                      model.basis().lambda2().dot(qe) -
                  qe.dot(p.winch_radius * k.bottomRightCorner(p.modes, p.modes) * qe) / (2.0 * l);
      }
      EXPECT_NEAR(rt.gravity(1), thesis, kRoundOff * std::abs(thesis));
    }
  }
}

// ---------------------------------------------------------------------------------------------
// (3.4) in payload coordinates

TEST(MassivePayload, PayloadFormReproducesTheRigidFormExactlyAndThePrintedCoriolisDoesNot) {
  std::mt19937 rng(test_seed(10));
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const MassivePayload mp(p);
    for (int trial = 0; trial < 10; ++trial) {
      State s = random_state(rng, model);
      s.qdot(2) = 0.4 * (u(rng) > 0 ? 1.0 : -1.0);  // a visible sway rate
      const Vector2d etadot = s.qdot.head<2>();
      const Vector2d etaddot(u(rng), 5.0 * u(rng));
      RigidTerms rt;
      PayloadTerms pt;
      mp.rigid_terms(s.q, s.qdot, rt);
      mp.payload_terms(rt, s.q(2), s.qdot(2), pt);
      const Vector2d f_hat = rt.mass * etaddot - rt.coriolis * etadot - rt.gravity;  // (3.3)
      const Matrix2d j = rigid_jacobian(p.winch_radius, s.q(2));
      const Matrix2d jd = rigid_jacobian_rate(p.winch_radius, s.q(2), s.qdot(2));
      const Vector2d rhodot = j * etadot, rhoddot = j * etaddot + jd * etadot;
      const Vector2d tau_c = j.transpose().inverse() * f_hat;
      const Vector2d lhs = pt.mass * rhoddot - pt.coriolis * rhodot - pt.gravity;  // (3.4)
      EXPECT_LT((lhs - tau_c).norm(), kRoundOff * (1.0 + tau_c.norm())) << "N=" << p.modes;
      // The printed C_rho = J^-T C_r J^-1 - J^-T Mdot_rr J^-1 misses J^-T M_rr J^-1 Jdot etadot
      // and adds J^-T Mdot_rr etadot: O(m2 r thetadot etadot), tens of newtons here.
      const Matrix2d printed = MassivePayload::printed_payload_coriolis(rt, pt);
      const Vector2d lhs_printed = pt.mass * rhoddot - printed * rhodot - pt.gravity;
      EXPECT_GT((lhs_printed - tau_c).norm(), 1e-6 * (1.0 + tau_c.norm()));
    }
  }
}

// payload_terms reuses rigid_terms' sin/cos only at the angle they were taken at: at another
// angle its Jacobian is that angle's, as if the sin/cos had not been kept.
TEST(MassivePayload, PayloadTermsAtAnotherAngleUseThatAngle) {
  const CraneParams p;
  const CraneModel model(p);
  const MassivePayload mp(p);
  std::mt19937 rng(test_seed(14));
  for (int trial = 0; trial < 5; ++trial) {
    const State s = random_state(rng, model);
    RigidTerms rt;
    mp.rigid_terms(s.q, s.qdot, rt);
    for (const double theta : {s.q(2), s.q(2) + 0.3}) {
      PayloadTerms pt;
      mp.payload_terms(rt, theta, s.qdot(2), pt);
      EXPECT_EQ(pt.jacobian, rigid_jacobian(p.winch_radius, theta)) << "theta " << theta;
    }
  }
}

TEST(MassivePayload, PayloadMassRateIsItsTimeDerivativeAndTwoCoriolisPlusItIsSkew) {
  std::mt19937 rng(test_seed(11));
  for (const CraneParams& p : parameter_sets()) {
    const CraneModel model(p);
    const MassivePayload mp(p);
    for (int trial = 0; trial < 6; ++trial) {
      State s = random_state(rng, model);
      s.qdot(2) = 0.4;
      const VectorXd v = rigid_rates(s.qdot);
      PayloadTerms pt;
      mp.payload_terms(s.q, s.qdot, pt);
      const Matrix2d dm = richardson(
          [&](double e) {
            PayloadTerms pe;
            mp.payload_terms(s.q + e * v, s.qdot, pe);
            return pe.mass;
          },
          1e-3);
      EXPECT_LT((dm - pt.mass_rate).norm(), kFiniteDifference * (1.0 + pt.mass_rate.norm()));
      const Matrix2d n = 2.0 * pt.coriolis + pt.mass_rate;
      EXPECT_LT((n + n.transpose()).norm(), kRoundOff * (1.0 + pt.mass.norm()))
          << "N=" << p.modes << "\n" << n;
      // Printed C_rho: the symmetric part of 2 C_rho + Mdot_rhorho is
      // dJ^-T M J^-1 + J^-T M dJ^-1 - J^-T Mdot_rr J^-1, O(m2 thetadot): visibly non-zero.
      const Matrix2d np = 2.0 * MassivePayload::printed_payload_coriolis(
                                    [&] { RigidTerms rt; mp.rigid_terms(s.q, s.qdot, rt); return rt; }(),
                                    pt) +
                          pt.mass_rate;
      EXPECT_GT((np + np.transpose()).norm(), 1e-3 * pt.mass.norm());
    }
  }
}

}  // namespace
}  // namespace cranelab

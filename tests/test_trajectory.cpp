// Quintic trajectories (thesis Tables 3.1, 4.1, 5.1) and the desired coordinates that match them.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cranelab/crane_model.h"
#include "cranelab/trajectory.h"

namespace cranelab {
namespace {

using Eigen::Vector2d;

TrajectorySegment row(double t0, double t1, Vector2d a, Vector2d b) { return {t0, t1, a, b}; }

// Table 3.1.
std::vector<TrajectorySegment> table_3_1() {
  return {row(0, 3, {0, 5}, {0, 5}),   row(3, 7, {0, 5}, {4, 1}),  row(7, 10, {4, 1}, {4, 1}),
          row(10, 14, {4, 1}, {3, 5}), row(14, 17, {3, 5}, {3, 5}), row(17, 21, {3, 5}, {-3, 4}),
          row(21, 25, {-3, 4}, {-3, 4}), row(25, 29, {-3, 4}, {0, 5}), row(29, 37, {0, 5}, {0, 5})};
}

TEST(QuinticTrajectory, DerivativesMatchFiniteDifferences) {
  const QuinticTrajectory traj(table_3_1());
  // Central differences of a quintic: truncation ~ h^2 |f'''| / 6 with h = 1e-5 s, round-off
  // ~ eps |f| / h; both below 1e-7 of the quantities here (|rho| ~ 5 m, |jerk| ~ 10 m/s^3).
  const double h = 1e-5, tol = 1e-6;
  for (double t = 0.05; t < 37.0; t += 0.173) {
    const auto p = traj.evaluate(t), pp = traj.evaluate(t + h), pm = traj.evaluate(t - h);
    EXPECT_LE(((pp.pos - pm.pos) / (2 * h) - p.vel).norm(), tol) << "t = " << t;
    EXPECT_LE(((pp.vel - pm.vel) / (2 * h) - p.acc).norm(), tol) << "t = " << t;
    EXPECT_LE(((pp.acc - pm.acc) / (2 * h) - p.jerk).norm(), 10 * tol) << "t = " << t;
  }
}

TEST(QuinticTrajectory, RestToRestSegments) {
  const QuinticTrajectory traj(table_3_1());
  for (const TrajectorySegment& s : traj.segments()) {
    for (double t : {s.t_start, s.t_end}) {
      const auto p = traj.evaluate(t);
      EXPECT_LE(p.vel.norm(), 1e-12);
      EXPECT_LE(p.acc.norm(), 1e-12);
    }
    EXPECT_LE((traj.evaluate(s.t_end).pos - s.rho_f).norm(), 1e-12);
    // The quintic's peak speed is 15/8 of the mean speed, at mid-segment.
    const auto mid = traj.evaluate(0.5 * (s.t_start + s.t_end));
    const Vector2d mean = (s.rho_f - s.rho_i) / (s.t_end - s.t_start);
    EXPECT_LE((mid.vel - 1.875 * mean).norm(), 1e-12);
    EXPECT_LE(mid.acc.norm(), 1e-12);
  }
  // Held outside the table.
  EXPECT_EQ(traj.evaluate(-1.0).pos, Vector2d(0, 5));
  EXPECT_EQ(traj.evaluate(100.0).pos, Vector2d(0, 5));
  std::vector<double> breaks;
  traj.append_breakpoints(breaks);
  EXPECT_EQ(breaks.size(), 10u);
}

void expect_rejected(std::vector<TrajectorySegment> rows, const std::string& fragment) {
  try {
    QuinticTrajectory traj(std::move(rows));
    ADD_FAILURE() << "accepted a table that should fail with '" << fragment << "'";
  } catch (const TrajectoryError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(QuinticTrajectory, RejectsBadTables) {
  expect_rejected({}, "empty");
  expect_rejected({row(0, 0, {0, 5}, {0, 5})}, "must be greater than t_start");
  expect_rejected({row(0, 3, {0, 5}, {0, 5}), row(4, 7, {0, 5}, {4, 1})}, "gap in time");
  expect_rejected({row(0, 3, {0, 5}, {0, 5}), row(2, 7, {0, 5}, {4, 1})}, "overlap");
  expect_rejected({row(3, 7, {0, 5}, {0, 5}), row(0, 3, {0, 5}, {4, 1})}, "decreasing times");
  expect_rejected({row(0, 3, {0, 5}, {0, 5}), row(3, 7, {0, 4}, {4, 1})},
                  "discontinuous position");
  expect_rejected({row(0, NAN, {0, 5}, {0, 5})}, "finite");
}

TEST(DesiredMap, RigidCableGeometry) {
  CraneParams p;
  p.modes = 0;
  const DesiredMap map(p, StretchModel::kNone);
  TrajectoryPoint pt;
  pt.pos = {1.5, 4.0};
  pt.vel = {0.3, -0.2};
  pt.acc = {0.1, 0.05};
  DesiredState d;
  map.evaluate(pt, d);
  EXPECT_DOUBLE_EQ(d.qa(1), (5.0 - 4.0) / 0.1);
  EXPECT_DOUBLE_EQ(d.qa_dot(1), 0.2 / 0.1);
  EXPECT_DOUBLE_EQ(d.qa_ddot(1), -0.05 / 0.1);
  EXPECT_EQ(d.qa(0), 1.5);
  EXPECT_EQ(d.qe.size(), 0);
  EXPECT_THROW(DesiredMap(p, StretchModel::kStatic), std::invalid_argument);
}

// With the static stretch, the hanging equilibrium at phi_d puts the payload exactly at rho_d and
// its axial coordinates are q_e,d; the rates are the time derivatives of those.
TEST(DesiredMap, StaticStretchIsTheHangingEquilibrium) {
  for (int modes : {1, 2, 4}) {
    CraneParams p;
    p.modes = modes;
    const CraneModel model(p);
    const DesiredMap map(p, StretchModel::kStatic);
    const QuinticTrajectory traj(table_3_1());
    for (double t = 0.0; t < 37.0; t += 0.61) {
      DesiredState d;
      map.evaluate(traj.evaluate(t), d);
      const HangingEquilibrium eq = model.hanging_equilibrium(d.qa(1));
      Eigen::VectorXd q = eq.q;
      q(coord::kXa) = d.qa(0);
      const Vector2d rho = model.payload_position(q);
      EXPECT_LE((rho - d.rho.pos).norm(), 1e-12) << "N = " << modes << ", t = " << t;
      EXPECT_LE((eq.q.tail(modes) - d.qe).norm(), 1e-12 * eq.q.tail(modes).norm());
      // Derivatives by central differences (tolerance as above, scaled to the stretch ~0.1 m).
      const double h = 1e-5;
      DesiredState dp, dm;
      map.evaluate(traj.evaluate(t + h), dp);
      map.evaluate(traj.evaluate(t - h), dm);
      EXPECT_LE(((dp.qa - dm.qa) / (2 * h) - d.qa_dot).norm(), 1e-5);
      EXPECT_LE(((dp.qa_dot - dm.qa_dot) / (2 * h) - d.qa_ddot).norm(), 1e-5);
      EXPECT_LE(((dp.qe - dm.qe) / (2 * h) - d.qe_dot).norm(), 1e-7);
      EXPECT_LE(((dp.qe_dot - dm.qe_dot) / (2 * h) - d.qe_ddot).norm(), 1e-7);
    }
  }
}

}  // namespace
}  // namespace cranelab

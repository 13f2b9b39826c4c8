// Desired payload trajectories (thesis Sections 3.4, 4.5, 5.3.2): chained quintic segments
//
//   rho_d(t) = (10 s^3 - 15 s^4 + 6 s^5)(rho_f - rho_i) + rho_i,   s = (t - t_i) / (t_f - t_i),
//
// from a table of rows [t_start, t_end, rho_i, rho_f] (Tables 3.1, 4.1, 5.1), and the desired
// actuated coordinates that put the payload there with the cable hanging straight (theta_d = 0).
// rho = [horizontal, downward distance below the trolley], as in (2.4).
#pragma once

#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "cranelab/crane_params.h"

namespace cranelab {

// Bad trajectory tables (gaps, overlaps, decreasing times, discontinuous positions).
class TrajectoryError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

struct TrajectorySegment {
  double t_start = 0.0;  // [s]
  double t_end = 0.0;    // [s], > t_start
  Eigen::Vector2d rho_i = Eigen::Vector2d::Zero();  // [m]
  Eigen::Vector2d rho_f = Eigen::Vector2d::Zero();  // [m]
};

// Payload position and its first three time derivatives at one instant.
struct TrajectoryPoint {
  Eigen::Vector2d pos = Eigen::Vector2d::Zero();   // rho_d [m]
  Eigen::Vector2d vel = Eigen::Vector2d::Zero();   // [m/s]
  Eigen::Vector2d acc = Eigen::Vector2d::Zero();   // [m/s^2]
  Eigen::Vector2d jerk = Eigen::Vector2d::Zero();  // [m/s^3]
};

class QuinticTrajectory {
 public:
  // Rows must be contiguous in time (t_start of a row = t_end of the previous one, to 1e-9 s) and
  // in position (rho_i of a row = rho_f of the previous one, to 1e-9 m). Throws TrajectoryError
  // naming the row and the offending values otherwise.
  explicit QuinticTrajectory(std::vector<TrajectorySegment> segments);

  // Before the first row: rho_i of the first row at rest; after the last: rho_f of the last.
  TrajectoryPoint evaluate(double t) const;
  double start_time() const { return segments_.front().t_start; }
  double end_time() const { return segments_.back().t_end; }
  const std::vector<TrajectorySegment>& segments() const { return segments_; }
  // Segment boundaries (the jerk jumps there; integrators restart).
  void append_breakpoints(std::vector<double>& out) const;

 private:
  std::vector<TrajectorySegment> segments_;
};

// How the desired axial coordinates (and so phi_d) are chosen.
enum class StretchModel {
  kNone,    // rigid cable: l_d = rho_y,d, q_e,d = 0
  kStatic,  // the static stretch of the hanging equilibrium at l_d: l_d + Psi_l q_e,s(l_d) = rho_y,d
};

using ModeVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxModes, 1>;

// The desired generalised coordinates matching a trajectory point at theta_d = 0.
struct DesiredState {
  TrajectoryPoint rho;                 // the trajectory point itself
  Eigen::Vector2d qa = Eigen::Vector2d::Zero();       // [x_a,d, phi_d] [m, rad]
  Eigen::Vector2d qa_dot = Eigen::Vector2d::Zero();
  Eigen::Vector2d qa_ddot = Eigen::Vector2d::Zero();
  ModeVector qe, qe_dot, qe_ddot;      // size N (kStatic) or 0 (kNone)
};

// Maps trajectory points to desired coordinates for a crane. kStatic needs params.modes > 0.
//   kNone:   x_a,d = rho_x,d,  phi_d = (L - rho_y,d) / r.
//   kStatic: q_e,s(l) = (g l / EA) Lambda_33^{-1} (m2 Psi_l + rho_c A l Lambda_2)^T = l c1 + l^2 c2,
//            so rho_y = (1 + a) l + b l^2 with a = Psi_l c1, b = Psi_l c2, solved for l_d.
class DesiredMap {
 public:
  DesiredMap(const CraneParams& params, StretchModel stretch);
  StretchModel stretch() const { return stretch_; }
  int modes() const { return static_cast<int>(c1_.size()); }
  void evaluate(const TrajectoryPoint& p, DesiredState& out) const;  // no heap allocation

 private:
  StretchModel stretch_;
  double length_ = 0.0, radius_ = 0.0;
  double a_ = 0.0, b_ = 0.0;
  ModeVector c1_, c2_;
};

}  // namespace cranelab

#include "cranelab/trajectory.h"

#include <cmath>

#include <Eigen/Cholesky>
#include <fmt/format.h>

#include "cranelab/ritz_basis.h"

namespace cranelab {
namespace {

// Tables are written by hand; rows must meet to this precision (times [s], positions [m]).
constexpr double kJoinTolerance = 1e-9;

std::string vec(const Eigen::Vector2d& v) { return fmt::format("[{}, {}]", v(0), v(1)); }

}  // namespace

QuinticTrajectory::QuinticTrajectory(std::vector<TrajectorySegment> segments)
    : segments_(std::move(segments)) {
  if (segments_.empty()) throw TrajectoryError("trajectory table is empty: give at least one row");
  for (std::size_t i = 0; i < segments_.size(); ++i) {
    const TrajectorySegment& s = segments_[i];
    if (!std::isfinite(s.t_start) || !std::isfinite(s.t_end) || !s.rho_i.allFinite() ||
        !s.rho_f.allFinite())
      throw TrajectoryError(fmt::format("trajectory row {}: values must be finite", i + 1));
    if (!(s.t_end > s.t_start))
      throw TrajectoryError(fmt::format(
          "trajectory row {}: t_end = {} s must be greater than t_start = {} s", i + 1, s.t_end,
          s.t_start));
    if (i == 0) continue;
    const TrajectorySegment& p = segments_[i - 1];
    if (s.t_start > p.t_end + kJoinTolerance)
      throw TrajectoryError(fmt::format(
          "trajectory rows {} and {}: gap in time, row {} ends at {} s but row {} starts at {} s "
          "(rows must be contiguous; add a rest row with rho_i = rho_f to wait)",
          i, i + 1, i, p.t_end, i + 1, s.t_start));
    if (s.t_start < p.t_end - kJoinTolerance)
      throw TrajectoryError(fmt::format(
          "trajectory rows {} and {}: {}, row {} ends at {} s but row {} starts at {} s "
          "(rows must be contiguous and in increasing time)",
          i, i + 1, s.t_start < p.t_start ? "decreasing times" : "overlap", i, p.t_end, i + 1,
          s.t_start));
    if ((s.rho_i - p.rho_f).cwiseAbs().maxCoeff() > kJoinTolerance)
      throw TrajectoryError(fmt::format(
          "trajectory rows {} and {}: discontinuous position, row {} ends at rho_f = {} m but row "
          "{} starts at rho_i = {} m (a jump would need infinite acceleration)",
          i, i + 1, i, vec(p.rho_f), i + 1, vec(s.rho_i)));
    segments_[i].t_start = p.t_end;  // snap within the tolerance, so no sliver segment exists
  }
}

TrajectoryPoint QuinticTrajectory::evaluate(double t) const {
  TrajectoryPoint out;
  if (t <= segments_.front().t_start) {
    out.pos = segments_.front().rho_i;
    return out;
  }
  if (t >= segments_.back().t_end) {
    out.pos = segments_.back().rho_f;
    return out;
  }
  // Few rows: a linear scan from the front is as fast as a search and keeps the code plain.
  std::size_t k = 0;
  while (t >= segments_[k].t_end) ++k;
  const TrajectorySegment& s = segments_[k];
  const double h = s.t_end - s.t_start;
  const double x = (t - s.t_start) / h;
  const double x2 = x * x, x3 = x2 * x;
  // p(x) = 10x^3 - 15x^4 + 6x^5 and its derivatives in x.
  const double p = x3 * (10.0 - 15.0 * x + 6.0 * x2);
  const double p1 = 30.0 * x2 * (1.0 - 2.0 * x + x2);
  const double p2 = 60.0 * x * (1.0 - 3.0 * x + 2.0 * x2);
  const double p3 = 60.0 * (1.0 - 6.0 * x + 6.0 * x2);
  const Eigen::Vector2d d = s.rho_f - s.rho_i;
  out.pos = s.rho_i + p * d;
  out.vel = (p1 / h) * d;
  out.acc = (p2 / (h * h)) * d;
  out.jerk = (p3 / (h * h * h)) * d;
  return out;
}

void QuinticTrajectory::append_breakpoints(std::vector<double>& out) const {
  out.push_back(segments_.front().t_start);
  for (const TrajectorySegment& s : segments_) out.push_back(s.t_end);
}

DesiredMap::DesiredMap(const CraneParams& params, StretchModel stretch)
    : stretch_(stretch), length_(params.nominal_length), radius_(params.winch_radius) {
  if (stretch_ == StretchModel::kNone) return;
  if (params.modes <= 0)
    throw std::invalid_argument(
        "stretch = \"static\" needs a flexible cable (modes >= 1); the rigid cable has no stretch, "
        "use stretch = \"none\"");
  const RitzBasis basis(params.modes, params.basis);
  const double ea = params.cable_youngs_modulus * params.cable_area();
  const double mu = params.cable_mass_per_length();
  const double g = params.gravity;
  // q_e,s(l) = (l / EA) Lambda_33^{-1} g (m2 Psi_l + mu l Lambda_2)^T = l c1 + l^2 c2.
  const Eigen::LLT<Eigen::MatrixXd> llt(basis.lambda33());
  const Eigen::VectorXd c1 = llt.solve((g * params.payload_mass / ea) * basis.psi_tip().transpose());
  const Eigen::VectorXd c2 = llt.solve((g * mu / ea) * basis.lambda2().transpose());
  c1_ = c1;
  c2_ = c2;
  a_ = basis.psi_tip().dot(c1);
  b_ = basis.psi_tip().dot(c2);
}

void DesiredMap::evaluate(const TrajectoryPoint& p, DesiredState& out) const {
  out.rho = p;
  double l = p.pos(1), ldot = p.vel(1), lddot = p.acc(1);
  if (stretch_ == StretchModel::kStatic) {
    // rho_y = (1 + a) l + b l^2, b >= 0 small: the root continuous with b -> 0, written without
    // cancellation.
    const double a1 = 1.0 + a_;
    l = 2.0 * p.pos(1) / (a1 + std::sqrt(a1 * a1 + 4.0 * b_ * p.pos(1)));
    const double slope = a1 + 2.0 * b_ * l;  // d rho_y / dl
    ldot = p.vel(1) / slope;
    lddot = (p.acc(1) - 2.0 * b_ * ldot * ldot) / slope;
    const auto dq = c1_ + 2.0 * l * c2_;
    out.qe = l * (c1_ + l * c2_);
    out.qe_dot = dq * ldot;
    out.qe_ddot = 2.0 * ldot * ldot * c2_ + dq * lddot;
  } else {
    out.qe.resize(0);
    out.qe_dot.resize(0);
    out.qe_ddot.resize(0);
  }
  out.qa = Eigen::Vector2d(p.pos(0), (length_ - l) / radius_);
  out.qa_dot = Eigen::Vector2d(p.vel(0), -ldot / radius_);
  out.qa_ddot = Eigen::Vector2d(p.acc(0), -lddot / radius_);
}

}  // namespace cranelab

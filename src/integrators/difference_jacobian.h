// Private: the difference-quotient Jacobian of the implicit one-step integrators (rodas4, radau5).
//
// J = df/dx is built at (t, x), with f = f(t, x) given, by forward differences with Hairer's
// increments sqrt(eps max(1e-5, |x_j|)), over the feedback columns only: states that
// OdeSystem::is_quadrature() declares (integrals no derivative depends on) have zero columns and
// are not perturbed, so the Newton matrices are factored over the feedback states and the
// quadrature rows solved by substitution. Columns the system gives exactly
// (OdeSystem::exact_jacobian_columns: the closed loop's adaptive parameters) are taken from it
// instead, when they form one contiguous run of feedback columns. No heap allocation after
// initialize().
#pragma once

#include <Eigen/Core>
#include <vector>

#include "cranelab/ode_system.h"

namespace cranelab {

class DifferenceJacobian {
 public:
  using RowMajorMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  // Splits the n states into feedback and quadrature states and sizes the workspace.
  void initialize(const OdeSystem& system, int n);

  // J's feedback columns at (t, x) with f = f(t, x). x is perturbed one entry at a time and
  // restored; scratch (n entries) is overwritten. Returns the number of evaluations of f spent.
  long build(OdeSystem& system, double t, Eigen::VectorXd& x, const Eigen::VectorXd& f,
             Eigen::VectorXd& scratch);

  // The increment for a state (or time) of value v.
  static double increment(double v);

  // A run of consecutive states among the feedback states: feedback positions first .. first +
  // length - 1 are the states state .. state + length - 1.
  struct Run {
    int first, state, length;
  };

  int feedback_count() const { return static_cast<int>(feedback_.size()); }
  // feedback() as runs, in order (the crane's closed loop: two, around the energy integrals).
  const std::vector<Run>& feedback_runs() const { return runs_; }
  int quadrature_count() const { return static_cast<int>(quadrature_.size()); }
  const std::vector<int>& feedback() const { return feedback_; }      // ascending
  const std::vector<int>& quadrature() const { return quadrature_; }  // ascending
  // -J at the feedback rows and columns, and J at the quadrature rows and feedback columns
  // (row-major: the substitutions' dot products), of the last build().
  const Eigen::MatrixXd& minus_jff() const { return minus_jff_; }
  const RowMajorMatrix& jqf() const { return jqf_; }

 private:
  std::vector<int> feedback_;
  std::vector<Run> runs_;
  std::vector<int> quadrature_;
  Eigen::MatrixXd jacobian_;  // n x n_feedback: df/dx at the feedback columns
  // Columns the system gives exactly: feedback columns exact_first_ .. exact_first_ +
  // exact_count_ - 1 of jacobian_, written there by the system and not differenced when given.
  int exact_first_ = 0;
  int exact_count_ = 0;
  Eigen::MatrixXd minus_jff_;
  RowMajorMatrix jqf_;
};

}  // namespace cranelab

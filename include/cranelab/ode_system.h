// The interface between what is integrated and who integrates it.
//
// A system exposes its dimension and xdot = f(t, x) (SUNDIALS' f(t, y, ydot, user_data) in C++
// form). It knows nothing of the integrator; the integrator knows nothing of cranes.
#pragma once

#include <Eigen/Core>

namespace cranelab {

class OdeSystem {
 public:
  virtual ~OdeSystem() = default;

  virtual int dimension() const = 0;

  // xdot = f(t, x). Must not allocate; xdot has dimension() entries on entry.
  // Non-const because systems keep a preallocated workspace.
  virtual void derivatives(double t, const Eigen::Ref<const Eigen::VectorXd>& x,
                           Eigen::Ref<Eigen::VectorXd> xdot) = 0;

  // True if no entry of f depends on x_i: x_i is a quadrature, the integral of a rate (work done,
  // a cost). Integrators that build a Jacobian skip its column. Called at initialisation only.
  virtual bool is_quadrature(int /*i*/) const { return false; }

  // The number d of leading states whose rates are exactly the next d states: x = [q, v, ...] with
  // qdot = v, a mechanical system's kinematic rows, so that J's first d rows are [0 I 0]. An
  // integrator that solves with s I - J may then eliminate q (radau5: a system of size n - d
  // instead of n). 0 (no such structure) by default; called at initialisation.
  virtual int second_order_count() const { return 0; }

  // Jacobian columns the system knows exactly, so that an integrator that builds a
  // difference-quotient Jacobian (rodas4) need not difference them: the components
  // [first, first + count) (none by default; called at initialisation).
  struct ColumnRange {
    int first = 0;
    int count = 0;
  };
  virtual ColumnRange exact_jacobian_columns() const { return {}; }
  // df/dx_j for j = first .. first + count - 1 at (t, x), where f = f(t, x), into the count columns
  // of `columns` (dimension() rows). Returns false if it cannot at this (t, x); the integrator then
  // differences them. Must not allocate.
  virtual bool jacobian_columns(double /*t*/, const Eigen::Ref<const Eigen::VectorXd>& /*x*/,
                                const Eigen::Ref<const Eigen::VectorXd>& /*f*/,
                                Eigen::Ref<Eigen::MatrixXd> /*columns*/) {
    return false;
  }
};

}  // namespace cranelab

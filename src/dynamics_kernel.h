// Private: the equations of motion, templated on the number of axial modes so that the common
// small cases (N = 0..4) run on fixed-size Eigen types; N >= 5 uses bounded dynamic sizes with
// stack storage (no heap allocation either way). Derivation: docs/model.md.
#pragma once

#include <cmath>
#include <memory>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "cranelab/crane_params.h"
#include "cranelab/ritz_basis.h"

namespace cranelab::detail {

class DynamicsKernel {
 public:
  virtual ~DynamicsKernel() = default;
  virtual void mass_matrix(const double* q, Eigen::Ref<Eigen::MatrixXd> m) const = 0;
  virtual void mass_matrix_rate(const double* q, const double* qd,
                                Eigen::Ref<Eigen::MatrixXd> md) const = 0;
  virtual void mass_matrix_second_rate(const double* q, const double* v, const double* w,
                                       Eigen::Ref<Eigen::MatrixXd> m2) const = 0;
  virtual void nonlinear_forces(const double* q, const double* qd, double* f) const = 0;
  // qdd from (2.6); if kinetic is not null, also T = qd' M qd / 2 from the same mass matrix.
  virtual void forward_dynamics(const double* q, const double* qd, const double* u, double* qdd,
                                double* kinetic) const = 0;
  virtual double kinetic_energy(const double* q, const double* qd) const = 0;
  // qd' D qd: c_theta thetadot^2 + q_e_dot' D_ee q_e_dot.
  virtual double dissipation_power(const double* qd) const = 0;
};

struct KernelParams {
  double m_total, m2, drum_inertia, r, L, g, mu, ea, c_theta;  // drum_inertia = mw r^2/2 + J_m
};

std::unique_ptr<DynamicsKernel> make_kernel(const KernelParams& kp, const RitzBasis& basis,
                                            const Eigen::MatrixXd& cable_damping);

}  // namespace cranelab::detail

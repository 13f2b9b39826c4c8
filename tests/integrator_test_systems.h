// Closed-form ODE systems and helpers shared by the integrator suites (test_integrators.cpp,
// test_arkode.cpp, test_rodas4.cpp, test_radau5.cpp): each system states its exact solution or the
// behaviour it provokes.
#pragma once

#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <Eigen/Core>

#include "cranelab/integrator.h"
#include "cranelab/ode_system.h"

namespace cranelab::test_systems {

using Eigen::Vector2d;
using Eigen::VectorXd;

// q'' = -w^2 q as x = (q, v). Energy (v^2 + w^2 q^2) / 2 is conserved.
class HarmonicOscillator final : public OdeSystem {
 public:
  explicit HarmonicOscillator(double omega) : omega_(omega) {}
  int dimension() const override { return 2; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = x[1];
    xdot[1] = -omega_ * omega_ * x[0];
  }
  VectorXd exact(double t, const VectorXd& x0) const {
    const double c = std::cos(omega_ * t), s = std::sin(omega_ * t);
    return Vector2d(x0[0] * c + x0[1] / omega_ * s, -x0[0] * omega_ * s + x0[1] * c);
  }
  double energy(const VectorXd& x) const {
    return 0.5 * (x[1] * x[1] + omega_ * omega_ * x[0] * x[0]);
  }

 private:
  double omega_;
};

// theta'' = -(g / L) sin(theta): nonlinear, no elementary closed form.
class Pendulum final : public OdeSystem {
 public:
  int dimension() const override { return 2; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = x[1];
    xdot[1] = -kGravityOverLength * std::sin(x[0]);
  }
  static constexpr double kGravityOverLength = 9.81;  // [1/s^2], L = 1 m
};

// x' = x^2, x(0) = 1: x = 1 / (1 - t) blows up at t = 1.
class QuadraticBlowUp final : public OdeSystem {
 public:
  int dimension() const override { return 1; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = x[0] * x[0];
  }
};

// x' = -x until t_nan, NaN after it.
class NanAfter final : public OdeSystem {
 public:
  explicit NanAfter(double t_nan) : t_nan_(t_nan) {}
  int dimension() const override { return 1; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = t > t_nan_ ? std::numeric_limits<double>::quiet_NaN() : -x[0];
  }

 private:
  double t_nan_;
};

// x' = -x + u with an input u switched by the caller between segments; counts its evaluations.
class SwitchedInput final : public OdeSystem {
 public:
  int dimension() const override { return 1; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    ++evaluations;
    xdot[0] = -x[0] + u;
  }
  double u = 0.0;
  long evaluations = 0;
};

// Throws from derivatives() after t = 0.25 (exceptions must cross the integrators' C frames).
class ThrowingSystem final : public OdeSystem {
 public:
  int dimension() const override { return 1; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>&,
                   Eigen::Ref<VectorXd> xdot) override {
    if (t > 0.25) throw std::runtime_error("derivatives failed");
    xdot[0] = 1.0;
  }
};

// Prothero & Robinson: x' = lambda (x - sin t) + cos t, x = sin t for x(0) = 0. Stiff for
// lambda = -1e6: an explicit method needs h < 3.3e-6.
class ProtheroRobinson final : public OdeSystem {
 public:
  explicit ProtheroRobinson(double lambda) : lambda_(lambda) {}
  int dimension() const override { return 1; }
  void derivatives(double t, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    xdot[0] = lambda_ * (x[0] - std::sin(t)) + std::cos(t);
  }

 private:
  double lambda_;
};

// A stiff linear oscillator with light damping (zeta = 0.02 at 2810 rad/s, the Section 3.4 cable's
// second mode) driven quasi-statically through its position by a slow one (1 rad/s):
// x = (x0, x1) slow, (x2, x3) fast. From (1, 0, 1, 0) the fast mode starts on its quasi-static
// path (to O(1 / w^2)) and stays quiet; x0 = cos t, and x2 lags it by 2 zeta x1 / w.
class StiffModeUnderSlowOne final : public OdeSystem {
 public:
  int dimension() const override { return 4; }
  void derivatives(double, const Eigen::Ref<const VectorXd>& x,
                   Eigen::Ref<VectorXd> xdot) override {
    constexpr double w = 2810.0, z = 0.02, ws = 1.0;
    xdot[0] = x[1];
    xdot[1] = -ws * ws * x[0];
    xdot[2] = x[3];
    xdot[3] = -w * w * (x[2] - x[0]) - 2.0 * z * w * x[3];
  }
};

// Every step accepted at exactly h: max_step = initial_step = h and a tolerance no error reaches.
inline IntegratorOptions fixed_steps(double h) {
  IntegratorOptions o;
  o.rtol = 0.5;
  o.atol = 1e6;
  o.initial_step = h;
  o.max_step = h;
  return o;
}

struct RunResult {
  StepStatus status = StepStatus::kOk;
  double t = 0.0;
  VectorXd x;
  IntegratorStats stats;
};

// Steps to t_end (or the first failure).
inline RunResult integrate(Integrator& integrator, double t_end) {
  RunResult run;
  while (integrator.time() < t_end) {
    run.status = integrator.step(t_end);
    if (run.status != StepStatus::kOk) break;
  }
  run.t = integrator.time();
  run.x = integrator.state();
  run.stats = integrator.stats();
  return run;
}

// Least-squares slope of log(y) against log(x).
inline double log_log_slope(const std::vector<double>& x, const std::vector<double>& y) {
  double mean_x = 0.0, mean_y = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    mean_x += std::log(x[i]) / static_cast<double>(x.size());
    mean_y += std::log(y[i]) / static_cast<double>(x.size());
  }
  double sxy = 0.0, sxx = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (std::log(x[i]) - mean_x) * (std::log(y[i]) - mean_y);
    sxx += (std::log(x[i]) - mean_x) * (std::log(x[i]) - mean_x);
  }
  return sxy / sxx;
}

inline double max_abs_error(const VectorXd& x, const VectorXd& exact) {
  return (x - exact).cwiseAbs().maxCoeff();
}

}  // namespace cranelab::test_systems

// The interface every feedback law implements (thesis Chapters 3-5).
//
// A controller is a const object: parameters and its design model only. What changes with time is
// its state z (the mu-tip position error, the adaptive estimates a_hat, ...), which it declares
// (size, names, units, initial value) and whose derivative it returns, so the simulator integrates
// plant and controller together (continuous mode), or advances z by one forward-Euler step per
// sample period with the input held between samples (sampled mode, as on a rig). The controller
// never sees the plant: only a measurement of its generalised coordinates and rates.
//
// Measurement layout: q = [x_a, phi, theta, q_e...], qdot likewise, of the plant's size (dof =
// 3 + plant modes). A controller designed on the rigid cable reads entries 0..2 only.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "cranelab/crane_model.h"

namespace cranelab {

inline constexpr int kMaxControllerStates = 32;
inline constexpr int kMaxDiagnostics = 32;
using ControllerVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxControllerStates, 1>;
using DiagnosticVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxDiagnostics, 1>;

// One evaluation of a law.
struct ControlOutput {
  Eigen::Vector2d u = Eigen::Vector2d::Zero();  // commanded [f, tau] [N, N m]
  // The passive map the law's theorem is about: its input w (tau_c - tau_r for mu-tip, u_bar for
  // the sliding-mode laws) and output y (s_mu, s, s_rho), so the supply rate is y' w, and the
  // storage function (nu of (3.13), V of (4.17), V_rho of (4.39)) at this instant, evaluated with
  // the controller's design model. All zero for laws without a passivity theorem (PD, (5.1)).
  Eigen::Vector2d passive_input = Eigen::Vector2d::Zero();
  Eigen::Vector2d passive_output = Eigen::Vector2d::Zero();
  double storage = 0.0;
  DiagnosticVector diagnostics;  // values for diagnostic_names(), resized by the law
  // Set by the caller: true when it reads only u, zdot and the passive pair (an integrator's
  // right-hand side, whose supply-rate quadrature is y' w). A law may then skip computing storage
  // and diagnostics and leave them as they were; everything else is the same to the bit.
  bool rates_only = false;
};

struct ChannelName {
  std::string name;
  std::string unit;
};

class Controller {
 public:
  virtual ~Controller() = default;

  virtual std::string_view name() const = 0;      // scenario key value, e.g. "mu_tip"
  virtual std::string_view equation() const = 0;  // thesis equation, e.g. "(3.18)"
  // True if passive_input/passive_output/storage are meaningful.
  virtual bool has_passivity_theorem() const = 0;

  virtual int state_size() const = 0;  // <= kMaxControllerStates
  virtual std::vector<ChannelName> state_names() const = 0;
  virtual std::vector<ChannelName> diagnostic_names() const = 0;  // <= kMaxDiagnostics

  // Plant dof the measurement will have (3 + plant modes); called once before a run. Throws
  // std::invalid_argument if the law cannot run on such a plant (e.g. mu-tip needs q_e to match
  // its design model's modes).
  virtual void check_plant(int plant_dof) const = 0;

  // z(t0) from the first measurement.
  virtual void initialize(double t0, const VectorRef& q, const VectorRef& qdot,
                          Eigen::Ref<Eigen::VectorXd> z) const = 0;

  // The law at (t, q, qdot, z): out.u, out's passivity fields and diagnostics, and zdot.
  // Must not allocate on the heap (tests/controllers/test_controller_battery.cpp checks).
  virtual void evaluate(double t, const VectorRef& q, const VectorRef& qdot, const VectorRef& z,
                        Eigen::Ref<Eigen::VectorXd> zdot, ControlOutput& out) const = 0;

  // For a law whose u is affine in its state z while zdot and the passive pair do not depend on z
  // (the adaptive laws: u = W a_hat + ..., a_hat_dot = -Gamma W' s): du/dz at the arguments of
  // evaluate(), into du_dz (2 x state_size()), and true. False (the default) for any other law.
  // An integrator's Jacobian then has these columns exactly: d(qddot)/dz = M^-1 B du/dz.
  // Must not allocate.
  virtual bool input_state_slope(double /*t*/, const VectorRef& /*q*/, const VectorRef& /*qdot*/,
                                 const VectorRef& /*z*/,
                                 Eigen::Ref<Eigen::MatrixXd> /*du_dz*/) const {
    return false;
  }

  // Times where the law's inputs are not smooth (trajectory segment ends).
  virtual void append_breakpoints(std::vector<double>& out) const = 0;
};

}  // namespace cranelab

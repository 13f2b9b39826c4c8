// PD on the true payload position and velocity with the three feedforwards of thesis Fig. 3.6
// (docs/controllers/mu_tip.md):
//   tau_c = tau_ff - K_d (rhodot_tilde + Lambda rho_tilde),   u = J_rigid' tau_c,
//   PD1 (kReference): tau_ff = M_rhorho rhoddot_r - C_rho rhodot_r - G_rho   (3.8),
//                     rhodot_r = rhodot_d - Lambda rho_tilde, rhoddot_r = rhoddot_d - Lambda rhodot_tilde
//   PD2 (kDesired):   tau_ff = M_rhorho rhoddot_d - C_rho rhodot_d - G_rho
//   PD3 (kGravity):   tau_ff = -G_rho
// rho, rhodot are the design model's payload position and velocity at the measured q (2.4), (2.5).
#include <stdexcept>

#include <fmt/format.h>

#include "cranelab/controllers/massive_payload.h"
#include "cranelab/controllers/mu_tip.h"
#include "cranelab/crane_model.h"

namespace cranelab {
namespace {

std::string_view feedforward_equation(PdFeedforward f) {
  switch (f) {
    case PdFeedforward::kReference: return "Fig. 3.6 PD1: PD + (3.8) with rho_r";
    case PdFeedforward::kDesired: return "Fig. 3.6 PD2: PD + (3.8) with rho_d";
    case PdFeedforward::kGravity: return "Fig. 3.6 PD3: PD + gravity (-G_rho)";
  }
  return "";
}

class PdController final : public Controller {
 public:
  PdController(const PdConfig& config, const CraneParams& design, QuinticTrajectory trajectory)
      : config_(config),
        model_(design),
        massive_(design),
        trajectory_(std::move(trajectory)),
        n_(design.modes) {}

  std::string_view name() const override {
    switch (config_.feedforward) {
      case PdFeedforward::kReference: return "pd1";
      case PdFeedforward::kDesired: return "pd2";
      case PdFeedforward::kGravity: return "pd3";
    }
    return "pd";
  }
  std::string_view equation() const override { return feedforward_equation(config_.feedforward); }
  bool has_passivity_theorem() const override { return false; }
  int state_size() const override { return 0; }
  std::vector<ChannelName> state_names() const override { return {}; }
  std::vector<ChannelName> diagnostic_names() const override {
    return {{"rho_tilde_x", "m"},       {"rho_tilde_y", "m"}, {"rho_tilde_dot_x", "m/s"},
            {"rho_tilde_dot_y", "m/s"}, {"tau_c_x", "N"},     {"tau_c_y", "N"},
            {"tau_ff_x", "N"},          {"tau_ff_y", "N"}};
  }

  void check_plant(int plant_dof) const override {
    if (n_ == 0 ? plant_dof < 3 : plant_dof != 3 + n_)
      throw std::invalid_argument(fmt::format(
          "pd: the design model has {} axial modes, so the plant must have {} (dof {}), but it has "
          "dof {} ({} modes); set the controller's design modes to the plant's (or to 0)",
          n_, n_, 3 + n_, plant_dof, plant_dof - 3));
  }

  void initialize(double, const VectorRef&, const VectorRef&,
                  Eigen::Ref<Eigen::VectorXd>) const override {}

  void evaluate(double t, const VectorRef& q_plant, const VectorRef& qdot_plant,
                const VectorRef& /*z*/, Eigen::Ref<Eigen::VectorXd> /*zdot*/,
                ControlOutput& out) const override {
    const int dof = 3 + n_;
    const auto q = q_plant.head(dof);
    const auto qdot = qdot_plant.head(dof);
    const TrajectoryPoint d = trajectory_.evaluate(t);
    const Eigen::Vector2d rho_tilde = model_.payload_position(q) - d.pos;
    const Eigen::Vector2d rho_tilde_dot = model_.payload_velocity(q, qdot) - d.vel;

    PayloadTerms pt;
    massive_.payload_terms(q, qdot, pt);
    Eigen::Vector2d tau_ff = -pt.gravity;
    if (config_.feedforward == PdFeedforward::kReference) {
      const Eigen::Vector2d rhodot_r = d.vel - config_.lambda * rho_tilde;
      const Eigen::Vector2d rhoddot_r = d.acc - config_.lambda * rho_tilde_dot;
      tau_ff += pt.mass * rhoddot_r - pt.coriolis * rhodot_r;
    } else if (config_.feedforward == PdFeedforward::kDesired) {
      tau_ff += pt.mass * d.acc - pt.coriolis * d.vel;
    }
    const Eigen::Vector2d tau_c =
        tau_ff - config_.kd * (rho_tilde_dot + config_.lambda * rho_tilde);
    out.u = pt.jacobian.transpose() * tau_c;
    out.passive_input.setZero();
    out.passive_output.setZero();
    out.storage = 0.0;
    out.diagnostics.resize(8);
    out.diagnostics << rho_tilde, rho_tilde_dot, tau_c, tau_ff;
  }

  void append_breakpoints(std::vector<double>& out) const override {
    trajectory_.append_breakpoints(out);
  }

 private:
  PdConfig config_;
  CraneModel model_;
  MassivePayload massive_;
  QuinticTrajectory trajectory_;
  int n_;
};

}  // namespace

void validate(const PdConfig& config) {
  require_symmetric_positive_definite(config.lambda, "pd", "lambda");
  require_symmetric_positive_definite(config.kd, "pd", "kd");
}

// stretch is not used: the PD laws act on the payload position directly and evaluate the (3.4)
// terms at the measured q, so they need no desired generalised coordinates.
std::unique_ptr<Controller> make_pd_controller(const PdConfig& config, const CraneParams& design,
                                               QuinticTrajectory trajectory,
                                               StretchModel /*stretch*/) {
  validate(config);
  design.validate();
  return std::make_unique<PdController>(config, design, std::move(trajectory));
}

}  // namespace cranelab

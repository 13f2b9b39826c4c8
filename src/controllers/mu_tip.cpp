// mu-tip passivity-based control, thesis (3.18); the derivation and the choices where the thesis is
// silent are in docs/controllers/mu_tip.md.
#include "cranelab/controllers/mu_tip.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "cranelab/controllers/massive_payload.h"
#include "cranelab/crane_model.h"

namespace cranelab {
namespace {

// Symmetry is checked to this relative precision: matrices typed into a scenario are symmetric
// exactly; a computed one may carry round-off.
constexpr double kSymmetryTolerance = 1e-12;

using CoordVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3 + kMaxModes, 1>;

std::string matrix_text(const Eigen::Matrix2d& m) {
  return fmt::format("[[{}, {}], [{}, {}]]", m(0, 0), m(0, 1), m(1, 0), m(1, 1));
}

class MuTipController final : public Controller {
 public:
  MuTipController(const MuTipConfig& config, const CraneParams& design,
                  QuinticTrajectory trajectory, StretchModel stretch)
      : config_(config),
        model_(design),
        jacobians_(design),
        massive_(design),
        trajectory_(std::move(trajectory)),
        desired_(design, stretch),
        n_(design.modes) {}

  std::string_view name() const override { return "mu_tip"; }
  std::string_view equation() const override { return "(3.18)"; }
  bool has_passivity_theorem() const override { return true; }
  int state_size() const override { return 2; }

  std::vector<ChannelName> state_names() const override {
    return {{"rho_tilde_mu_x", "m"}, {"rho_tilde_mu_y", "m"}};
  }

  std::vector<ChannelName> diagnostic_names() const override {
    return {{"s_mu_x", "m/s"},           {"s_mu_y", "m/s"},
            {"rho_tilde_mu_dot_x", "m/s"}, {"rho_tilde_mu_dot_y", "m/s"},
            {"tau_hat_c_x", "N"},        {"tau_hat_c_y", "N"},
            {"tau_hat_r_x", "N"},        {"tau_hat_r_y", "N"},
            {"rho_tilde_x", "m"},        {"rho_tilde_y", "m"}};
  }

  void check_plant(int plant_dof) const override {
    // A rigid design reads x_a, phi, theta of any plant; a flexible one needs the plant's q_e to be
    // its own (same basis, same count).
    if (n_ == 0 ? plant_dof < 3 : plant_dof != 3 + n_)
      throw std::invalid_argument(fmt::format(
          "mu_tip: the design model has {} axial modes, so the plant must have {} (dof {}), but "
          "it has dof {} ({} modes); set the controller's design modes to the plant's",
          n_, n_, 3 + n_, plant_dof, plant_dof - 3));
  }

  void initialize(double t0, const VectorRef& q, const VectorRef& /*qdot*/,
                  Eigen::Ref<Eigen::VectorXd> z) const override {
    // rho_mu(t0) = rho(t0) and rho_mu,d(t0) = rho_d(t0), so an initial position error is seen
    // (the thesis' rho_mu(0) = 0 of (3.7) would hide it).
    z = model_.payload_position(q.head(3 + n_)) - trajectory_.evaluate(t0).pos;
  }

  void evaluate(double t, const VectorRef& q_plant, const VectorRef& qdot_plant,
                const VectorRef& z_in, Eigen::Ref<Eigen::VectorXd> zdot_out,
                ControlOutput& out) const override {
    const int dof = 3 + n_;
    const auto q = q_plant.head(dof);
    const auto qdot = qdot_plant.head(dof);
    const Eigen::Vector2d z = z_in.head<2>();
    const Eigen::Matrix2d& lambda = config_.lambda;

    DesiredState d;
    desired_.evaluate(trajectory_.evaluate(t), d);
    CoordVector q_d(dof), qdot_d(dof);
    q_d << d.qa, 0.0, d.qe;  // theta_d = 0
    qdot_d << d.qa_dot, 0.0, d.qe_dot;

    // (3.6) at the measured and at the desired coordinates.
    const Eigen::Vector2d rho_mu_dot =
        jacobians_.mu_tip_rate(q, qdot, config_.mu, config_.jacobian);
    const Eigen::Vector2d rho_mu_dot_d =
        jacobians_.mu_tip_rate(q_d, qdot_d, config_.mu, config_.jacobian);
    const Eigen::Vector2d zdot = rho_mu_dot - rho_mu_dot_d;

    const Eigen::Vector2d s_mu = zdot + lambda * z;
    const Eigen::Vector2d rhodot_r = d.rho.vel - lambda * z;
    const Eigen::Vector2d rhoddot_r = d.rho.acc - lambda * zdot;

    RigidTerms rigid;
    PayloadTerms pt;
    massive_.rigid_terms(q, qdot, rigid);
    massive_.payload_terms(rigid, q(2), qdot(2), pt);
    const Eigen::Vector2d tau_r = pt.mass * rhoddot_r - pt.coriolis * rhodot_r - pt.gravity;  // (3.8)
    const Eigen::Vector2d feedback = -config_.kd * s_mu;
    const Eigen::Vector2d tau_c = tau_r + feedback;  // (3.18)

    out.u = pt.jacobian.transpose() * tau_c;  // f_hat = J' tau_hat_c
    out.passive_output = s_mu;
    out.passive_input = feedback;  // tau_hat_c - tau_hat_r
    zdot_out.head<2>() = zdot;
    if (out.rates_only) return;
    out.storage = storage(q, qdot, d, rhodot_r, pt.mass);

    const Eigen::Vector2d rho_tilde = model_.payload_position(q) - d.rho.pos;
    // z itself (rho_tilde_mu) is the controller state's own column.
    out.diagnostics.resize(10);
    out.diagnostics << s_mu, zdot, tau_c, tau_r, rho_tilde;
  }

  void append_breakpoints(std::vector<double>& out) const override {
    trajectory_.append_breakpoints(out);
  }

 private:
  // nu of (3.13): 1/2 rho_tilde_r_dot' M_rhorho rho_tilde_r_dot + (1 - mu)(T_e + V_e), with
  // rho_tilde_r_dot = rhodot - rhodot_r (true payload velocity of the design model),
  // T_e = 1/2 v' B_e' M B_e v, v = qbar_e_dot - qbar_e,d_dot, B_e = [-J_rigid^-1 J_flex|mu=1; 1],
  // V_e = 1/2 (q_e - q_e,d)' K_ee (q_e - q_e,d) (theta carries no stiffness in K_hat_ee).
  template <class Q>
  double storage(const Q& q, const Q& qdot, const DesiredState& d, const Eigen::Vector2d& rhodot_r,
                 const Eigen::Matrix2d& m_rho) const {
    const int dof = 3 + n_;
    const Eigen::Vector2d e = model_.payload_velocity(q, qdot) - rhodot_r;
    const double rigid = 0.5 * e.dot(m_rho * e);

    CoordVector w(dof);  // B_e v
    w(2) = qdot(2);
    if (n_ > 0) w.tail(n_) = qdot.tail(n_) - d.qe_dot;
    FlexJacobian jf;
    jacobians_.scaled_flex(q, 1.0, FlexJacobianForm::kConsistent, jf);
    w.head<2>() = -rigid_jacobian_inverse(jacobians_.winch_radius(), q(2)) *
                  (jf * w.tail(1 + n_));
    CraneModel::Workspace ws;  // empty: the kernels keep no scratch in it (no allocation)
    const double t_e = model_.kinetic_energy(q, w, ws);

    CoordVector strain(dof);  // [x_a, phi, theta, q_e - q_e,d]: K depends on l only
    strain.head<3>() = q.template head<3>();
    if (n_ > 0) strain.tail(n_) = q.tail(n_) - d.qe;
    const double v_e = model_.elastic_energy(strain);
    return rigid + (1.0 - config_.mu) * (t_e + v_e);
  }

  MuTipConfig config_;
  CraneModel model_;
  PayloadJacobians jacobians_;
  MassivePayload massive_;
  QuinticTrajectory trajectory_;
  DesiredMap desired_;
  int n_;
};

}  // namespace

void require_symmetric_positive_definite(const Eigen::Matrix2d& m, std::string_view law,
                                         std::string_view key) {
  const double scale = m.cwiseAbs().maxCoeff();
  const bool finite = m.allFinite();
  const bool symmetric = finite && std::abs(m(0, 1) - m(1, 0)) <= kSymmetryTolerance * scale;
  // A symmetric 2 x 2 matrix is positive definite iff m00 > 0 and det > 0 (Sylvester).
  const bool definite = symmetric && m(0, 0) > 0.0 && m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0) > 0.0;
  if (!definite)
    throw std::invalid_argument(fmt::format(
        "{}: {} = {} is not allowed; {} must be a finite, symmetric, positive definite 2 x 2 "
        "matrix{}",
        law, key, matrix_text(m), key,
        !finite ? " (it has a non-finite entry)"
                : !symmetric ? " (it is not symmetric)" : " (it has an eigenvalue <= 0)"));
}

void validate(const MuTipConfig& config) {
  if (!(config.mu >= 0.0 && config.mu < 1.0))
    throw std::invalid_argument(fmt::format(
        "mu_tip: mu = {} is not allowed; mu must be in [0, 1) (mu = 1 is the true, non-collocated "
        "payload rate, for which the map is not passive)",
        config.mu));
  require_symmetric_positive_definite(config.lambda, "mu_tip", "lambda");
  require_symmetric_positive_definite(config.kd, "mu_tip", "kd");
}

std::unique_ptr<Controller> make_mu_tip_controller(const MuTipConfig& config,
                                                   const CraneParams& design,
                                                   QuinticTrajectory trajectory,
                                                   StretchModel stretch) {
  validate(config);
  design.validate();
  if (design.modes > 0 && stretch != StretchModel::kStatic)
    throw std::invalid_argument(fmt::format(
        "mu_tip: stretch = \"none\" is not allowed with a flexible design model ({} modes); use "
        "stretch = \"static\" (q_e,d = the static stretch at l_d, the only desired axial state the "
        "law defines) or design modes = 0",
        design.modes));
  if (design.modes == 0 && stretch != StretchModel::kNone)
    throw std::invalid_argument(
        "mu_tip: stretch = \"static\" is not allowed with a rigid design model (modes = 0); use "
        "stretch = \"none\"");
  return std::make_unique<MuTipController>(config, design, std::move(trajectory), stretch);
}

}  // namespace cranelab

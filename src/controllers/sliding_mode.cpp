// Adaptive sliding-mode-inspired control, thesis (4.5)-(4.21), (4.24)-(4.43), (4.46), (5.1), (5.2).
// docs/controllers/sliding_mode.md derives every term and lists the errata.
#include "cranelab/controllers/sliding_mode.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>

#include "cranelab/analysis/mass_bounds.h"
#include "cranelab/rigid_reduction.h"

namespace cranelab {
namespace {

// Matrices from a scenario file are typed in decimal: symmetric to this relative precision.
constexpr double kSymmetryTolerance = 1e-12;
// An eigenvalue of Gamma counts as zero (PSD check) if above -this * its largest |eigenvalue|.
constexpr double kSemidefiniteTolerance = 1e-12;

std::string matrix_text(const Eigen::MatrixXd& m) {
  std::string out = "[";
  for (int i = 0; i < m.rows(); ++i) {
    if (i > 0) out += "; ";
    for (int j = 0; j < m.cols(); ++j) out += fmt::format("{}{}", j > 0 ? ", " : "", m(i, j));
  }
  return out + "]";
}

bool is_symmetric(const Eigen::MatrixXd& m) {
  const double scale = m.cwiseAbs().maxCoeff();
  return (m - m.transpose()).cwiseAbs().maxCoeff() <= kSymmetryTolerance * scale;
}

void validate_config(const SlidingModeConfig& c) {
  if (!c.lambda.allFinite() || !(c.lambda.minCoeff() > 0.0))
    throw std::invalid_argument(fmt::format(
        "lambda = [{}, {}]: both entries of diag(lambda_1, lambda_2) must be finite and > 0 [1/s]",
        c.lambda(0), c.lambda(1)));
  if (!std::isfinite(c.alpha))
    throw std::invalid_argument(
        fmt::format("alpha = {}: must be a finite number [m/(s rad)]", c.alpha));
  if (!c.kd.allFinite() || !is_symmetric(c.kd) ||
      !(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(c.kd, Eigen::EigenvaluesOnly)
            .eigenvalues()
            .minCoeff() > 0.0))
    throw std::invalid_argument(fmt::format(
        "kd = {}: K_d must be finite, symmetric and positive definite", matrix_text(c.kd)));
  if (!std::isfinite(c.epsilon) || c.epsilon < 0.0)
    throw std::invalid_argument(fmt::format(
        "epsilon = {}: the boundary-layer thickness must be >= 0 (0 = the linear feedback "
        "-K_d s of (4.21))",
        c.epsilon));
  if (c.epsilon > 0.0 && (c.kd(0, 1) != 0.0 || c.kd(1, 0) != 0.0))
    throw std::invalid_argument(fmt::format(
        "kd = {}: with epsilon = {} > 0 K_d must be diagonal; the elementwise sat(s/epsilon) of "
        "(4.46) keeps s' K_d sat(s/epsilon) >= 0 (a passive feedback) only for diagonal K_d",
        matrix_text(c.kd), c.epsilon));
  if (!c.gamma.allFinite() || !is_symmetric(c.gamma))
    throw std::invalid_argument(
        fmt::format("gamma = {}: Gamma must be finite and symmetric", matrix_text(c.gamma)));
  const Eigen::Matrix<double, 12, 1> eig =
      Eigen::SelfAdjointEigenSolver<AdaptiveGain>(c.gamma, Eigen::EigenvaluesOnly).eigenvalues();
  const double eig_scale = eig.cwiseAbs().maxCoeff();
  if (c.feedforward == SlidingFeedforward::kFull) {
    if (!(eig.minCoeff() > 0.0))
      throw std::invalid_argument(fmt::format(
          "gamma: smallest eigenvalue {} but the full adaptive law needs Gamma positive definite "
          "(the storage V of Theorem 5 uses Gamma^-1); a semidefinite Gamma is allowed only with "
          "feedforward = gravity or none",
          eig.minCoeff()));
  } else if (eig.minCoeff() < -kSemidefiniteTolerance * eig_scale) {
    throw std::invalid_argument(fmt::format(
        "gamma: smallest eigenvalue {}: Gamma must be positive semidefinite", eig.minCoeff()));
  }
  const auto check_delta = [](const std::optional<double>& d, const char* key) {
    if (d && (!std::isfinite(*d) || *d < 0.0))
      throw std::invalid_argument(fmt::format(
          "{} = {}: must be >= 0 (a bound on |eigenvalues| of dM_bar/dq), or unset to compute it "
          "from the design model",
          key, *d));
  };
  check_delta(c.delta_theta, "delta_theta");
  check_delta(c.delta_phi, "delta_phi");
}

// p = diag(J_ra0^-1).
Eigen::Vector2d inverse_jacobian_diagonal(double r) { return {1.0, -1.0 / r}; }

// Row-major vectorisation of (4.4), optionally transformed by P = J^-1 (P diagonal): M -> P M P.
AdaptiveVector pack(const RigidReduction& red, const Eigen::Vector2d& p) {
  AdaptiveVector a;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      a(2 * i + j) = p(i) * red.m_bar(i, j) * p(j);
      a(4 + 2 * i + j) = p(i) * red.b_bar(i, j) * p(j);
    }
  for (int i = 0; i < 2; ++i) {
    a(8 + i) = p(i) * red.c_bar(i);
    a(10 + i) = p(i) * red.g_bar(i);
  }
  return a;
}

// W a and W' s with W = sliding_regressor(acc_r, vel, rate_u) written out: row i of W holds acc_r'
// in columns 2i, 2i+1, vel' in 4+2i, 5+2i, rate_u in 8+i and 1 in 10+i, and zeros elsewhere (a
// dense 2 x 12 product is a call into Eigen's general matrix-vector kernel, most of the law's cost).
Eigen::Vector2d regressor_times(const Eigen::Vector2d& acc_r, const Eigen::Vector2d& vel,
                                double rate_u, const AdaptiveVector& a) {
  Eigen::Vector2d out;
  for (int i = 0; i < 2; ++i)
    out(i) = acc_r(0) * a(2 * i) + acc_r(1) * a(2 * i + 1) + vel(0) * a(4 + 2 * i) +
             vel(1) * a(5 + 2 * i) + rate_u * a(8 + i) + a(10 + i);
  return out;
}

AdaptiveVector regressor_transpose_times(const Eigen::Vector2d& acc_r, const Eigen::Vector2d& vel,
                                         double rate_u, const Eigen::Vector2d& s) {
  AdaptiveVector out;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      out(2 * i + j) = acc_r(j) * s(i);
      out(4 + 2 * i + j) = vel(j) * s(i);
    }
    out(8 + i) = rate_u * s(i);
    out(10 + i) = s(i);
  }
  return out;
}

class SlidingModeController final : public Controller {
 public:
  SlidingModeController(const SlidingModeConfig& config, const CraneParams& design,
                        QuinticTrajectory trajectory, StretchModel stretch)
      : config_(config),
        design_(design),
        trajectory_(std::move(trajectory)),
        desired_(design, stretch) {
    validate_config(config_);
    const Eigen::Vector2d deltas = resolved_sliding_deltas(config_, design_);
    delta_theta_ = deltas(0);
    delta_phi_ = deltas(1);
    rho_ = config_.coordinates == SlidingCoordinates::kRhoA;
    jac_ = rho_ ? Eigen::Array2d(actuated_payload_jacobian(design_.winch_radius).diagonal())
                : Eigen::Array2d::Ones();
    p_ = rho_ ? inverse_jacobian_diagonal(design_.winch_radius) : Eigen::Vector2d::Ones();
    alpha_ = Eigen::Vector2d(config_.alpha, 0.0);
    states_ = config_.feedforward == SlidingFeedforward::kNone ? 0 : 12;
    if (config_.feedforward == SlidingFeedforward::kFull)
      gamma_inverse_ = config_.gamma.llt().solve(AdaptiveGain::Identity());
    gamma_diagonal_ = config_.gamma.isDiagonal(0.0);  // exactly: then Gamma v is elementwise
  }

  std::string_view name() const override {
    switch (config_.feedforward) {
      case SlidingFeedforward::kNone: return "asmc_5_1";
      case SlidingFeedforward::kGravity: return "asmc_5_2";
      case SlidingFeedforward::kFull: break;
    }
    if (rho_) return config_.epsilon > 0.0 ? "asmc_rho_a_boundary" : "asmc_rho_a";
    return config_.epsilon > 0.0 ? "asmc_boundary" : "asmc_qa";
  }

  std::string_view equation() const override {
    switch (config_.feedforward) {
      case SlidingFeedforward::kNone: return "(5.1)";
      case SlidingFeedforward::kGravity: return "(5.2)";
      case SlidingFeedforward::kFull: break;
    }
    if (rho_) return config_.epsilon > 0.0 ? "(4.43) with the boundary layer of (4.46)" : "(4.43)";
    return config_.epsilon > 0.0 ? "(4.46)" : "(4.21)";
  }

  bool has_passivity_theorem() const override {
    return config_.feedforward == SlidingFeedforward::kFull;
  }

  int state_size() const override { return states_; }

  std::vector<ChannelName> state_names() const override {
    std::vector<ChannelName> out;
    if (states_ == 0) return out;
    // Units of each entry of a (q_a) or a_rho: row 1 of (4.4) is in N, row 2 in N m; in rho_a
    // coordinates both rows are in N and both coordinates in m.
    static constexpr std::array<const char*, 12> kKeys = {"m11", "m12", "m21", "m22", "b11", "b12",
                                                          "b21", "b22", "c1",  "c2",  "g1",  "g2"};
    static constexpr std::array<const char*, 12> kUnitsQa = {
        "kg", "kg m", "kg m", "kg m^2", "kg/s", "kg m/s", "kg m/s", "kg m^2/s",
        "kg m/s", "kg m^2/s", "N", "N m"};
    static constexpr std::array<const char*, 12> kUnitsRho = {
        "kg", "kg", "kg", "kg", "kg/s", "kg/s", "kg/s", "kg/s", "kg m/s", "kg m/s", "N", "N"};
    for (int k = 0; k < 12; ++k)
      out.push_back({std::string(rho_ ? "a_hat_rho_" : "a_hat_") + kKeys[k],
                     rho_ ? kUnitsRho[k] : kUnitsQa[k]});
    return out;
  }

  std::vector<ChannelName> diagnostic_names() const override {
    std::vector<ChannelName> out;
    if (rho_) {
      out.push_back({"s_rho_1", "m/s"});
      out.push_back({"s_rho_2", "m/s"});
    } else {
      out.push_back({"s_1", "m/s"});
      out.push_back({"s_2", "rad/s"});
    }
    if (config_.epsilon > 0.0) {
      out.push_back({"sat_1", "1"});
      out.push_back({"sat_2", "1"});
    }
    out.push_back({"qtilde_x_a", "m"});
    out.push_back({"qtilde_phi", "rad"});
    out.push_back({"qtilde_dot_x_a", "m/s"});
    out.push_back({"qtilde_dot_phi", "rad/s"});
    // The three parts of U = U_hat (adaptive feedforward) + U_delta + u_bar, each in [f, tau].
    out.push_back({"u_hat_f", "N"});
    out.push_back({"u_hat_tau", "N m"});
    out.push_back({"u_delta_f", "N"});
    out.push_back({"u_delta_tau", "N m"});
    out.push_back({"u_bar_f", "N"});
    out.push_back({"u_bar_tau", "N m"});
    return out;
  }

  void check_plant(int plant_dof) const override {
    if (plant_dof < 3 || plant_dof > 3 + kMaxModes)
      throw std::invalid_argument(fmt::format(
          "sliding-mode law: plant has {} generalised coordinates; it reads [x_a, phi, theta] and "
          "needs 3 .. {} (0 .. {} axial modes)",
          plant_dof, 3 + kMaxModes, kMaxModes));
  }

  void initialize(double /*t0*/, const VectorRef& q, const VectorRef& qdot,
                  Eigen::Ref<Eigen::VectorXd> z) const override {
    if (states_ == 0) return;
    if (config_.initial_estimate == AdaptiveInit::kZero) {
      z.setZero();
      return;
    }
    z = sliding_parameter_vector(design_, config_.coordinates, q.head<3>(), qdot.head<3>());
  }

  void evaluate(double t, const VectorRef& q, const VectorRef& qdot, const VectorRef& z,
                Eigen::Ref<Eigen::VectorXd> zdot, ControlOutput& out) const override {
    const Eigen::Vector3d qm = q.head<3>(), qdm = qdot.head<3>();
    const double thetadot = qdm(2);
    const Reference r = reference(t, qm, qdm);
    const Eigen::Vector2d &qt = r.qt, &qtd = r.qtd, &s = r.s, &acc_r = r.acc_r, &vel = r.vel;

    // Feedback u_bar: (4.20) / (4.42), or the boundary layer (4.46).
    Eigen::Vector2d sat = s;
    if (config_.epsilon > 0.0)
      for (int i = 0; i < 2; ++i) sat(i) = std::clamp(s(i) / config_.epsilon, -1.0, 1.0);
    const Eigen::Vector2d u_bar = -config_.kd * sat;

    Eigen::Vector2d u_hat = Eigen::Vector2d::Zero(), u_delta = Eigen::Vector2d::Zero();
    switch (config_.feedforward) {
      case SlidingFeedforward::kFull: {
        u_hat = regressor_times(acc_r, vel, thetadot, z.head<12>());
        const bool abs = config_.delta_rate == DeltaRate::kAbsolute;
        const double rt = abs ? std::abs(thetadot) : thetadot;
        const double rp = abs ? std::abs(qdm(1)) : qdm(1);
        u_delta = -0.5 * (delta_theta_ * rt + delta_phi_ * rp) * s;  // (4.13) / (4.35)
        break;
      }
      case SlidingFeedforward::kGravity: u_hat = z.segment<2>(10); break;  // (5.2)
      case SlidingFeedforward::kNone: break;                                // (5.1)
    }
    // U = J_ra0' U_rho (J symmetric); identity in q_a coordinates.
    out.u = jac_ * (u_hat + u_delta + u_bar).array();

    if (states_ > 0) {
      // (4.21)'s adaptation a_hat_dot = -Gamma W' s.
      const AdaptiveVector wts = regressor_transpose_times(acc_r, vel, thetadot, s);
      if (gamma_diagonal_)
        zdot.head<12>() = -(config_.gamma.diagonal().array() * wts.array()).matrix();
      else
        zdot.head<12>() = -config_.gamma * wts;
    }

    if (has_passivity_theorem()) {
      out.passive_output = s;
      out.passive_input = u_bar;
    } else {
      out.passive_output.setZero();
      out.passive_input.setZero();
      out.storage = 0.0;
    }
    if (out.rates_only) return;
    if (has_passivity_theorem()) {
      // V of (4.17) / V_rho of (4.39) as it should read: 1/2 s' M s + 1/2 a_tilde' Gamma^-1 a_tilde,
      // a_tilde = a_hat - a(q, qdot).
      const RigidReduction red = rigid_reduction(design_, qm(1), qm(2), qdm);
      const Eigen::Matrix2d m = p_.asDiagonal() * red.m_bar * p_.asDiagonal();
      const AdaptiveVector a_tilde = z.head<12>() - pack(red, p_);
      // Gamma^-1 a_tilde: elementwise where Gamma is diagonal (so is its inverse, exactly; the
      // product's other terms are zeros), instead of a 12 x 12 matrix-vector product.
      const AdaptiveVector weighted =
          gamma_diagonal_ ? AdaptiveVector(gamma_inverse_.diagonal().cwiseProduct(a_tilde))
                          : AdaptiveVector(gamma_inverse_ * a_tilde);
      out.storage = 0.5 * s.dot(m * s) + 0.5 * a_tilde.dot(weighted);
    }

    out.diagnostics.resize(config_.epsilon > 0.0 ? 14 : 12);
    int k = 0;
    const auto put = [&out, &k](const Eigen::Vector2d& v) {
      out.diagnostics.segment<2>(k) = v;
      k += 2;
    };
    put(s);
    if (config_.epsilon > 0.0) put(sat);
    put(qt);
    put(qtd);
    put(jac_ * u_hat.array());
    put(jac_ * u_delta.array());
    put(jac_ * u_bar.array());
  }

  // u = J (W a_hat + u_delta + u_bar) with W = W(acc_r, vel, thetadot) of (4.21) / (4.43), or
  // u_hat = [a_hat_g1, a_hat_g2] for (5.2); a_hat_dot = -Gamma W' s and (s, u_bar) do not read z.
  bool input_state_slope(double t, const VectorRef& q, const VectorRef& qdot,
                         const VectorRef& /*z*/,
                         Eigen::Ref<Eigen::MatrixXd> du_dz) const override {
    switch (config_.feedforward) {
      case SlidingFeedforward::kNone: return false;  // no state
      case SlidingFeedforward::kGravity:
        du_dz.setZero();
        du_dz.block<2, 2>(0, 10) = jac_.matrix().asDiagonal();
        return true;
      case SlidingFeedforward::kFull: break;
    }
    const Eigen::Vector3d qm = q.head<3>(), qdm = qdot.head<3>();
    const Reference r = reference(t, qm, qdm);
    du_dz = jac_.matrix().asDiagonal() * sliding_regressor(r.acc_r, r.vel, qdm(2));
    return true;
  }

  void append_breakpoints(std::vector<double>& out) const override {
    trajectory_.append_breakpoints(out);
  }

 private:
  // The tracking errors, the sliding variable and the reference acceleration at (t, q, qdot).
  struct Reference {
    Eigen::Vector2d qt, qtd;  // qtilde_a, qtilde_a_dot
    Eigen::Vector2d s;        // (4.6) / (4.28)
    Eigen::Vector2d acc_r;    // (4.9) / (4.31)
    Eigen::Vector2d vel;      // J qdot_a
  };

  // [q_a,d, qdot_a,d, qddot_a,d] at t.
  struct Desired {
    Eigen::Vector2d qa, qa_dot, qa_ddot;
  };

  // The desired state depends on t alone, and a step of an implicit integrator evaluates the law
  // at a few times again and again (radau5: three nodes per Newton iteration, J's columns at one).
  // A small cache per thread, keyed by this law's identity (not its address, which a law built
  // later may reuse) and t, keeps evaluate() safe to call from several threads at once.
  Desired desired_at(double t) const {
    struct Entry {
      std::uint64_t law = 0;  // 0: empty
      double t = 0.0;
      Desired d;
    };
    constexpr unsigned kEntries = 4;
    thread_local std::array<Entry, kEntries> cache{};
    thread_local unsigned next = 0;
    for (const Entry& e : cache)
      if (e.law == id_ && e.t == t) return e.d;
    DesiredState d;
    desired_.evaluate(trajectory_.evaluate(t), d);
    Entry& e = cache[next++ % kEntries];
    e = {id_, t, {d.qa, d.qa_dot, d.qa_ddot}};
    return e.d;
  }

  Reference reference(double t, const Eigen::Vector3d& qm, const Eigen::Vector3d& qdm) const {
    const double theta = qm(2), thetadot = qdm(2);
    const Desired d = desired_at(t);
    Reference r;
    r.qt = qm.head<2>() - d.qa;
    r.qtd = qdm.head<2>() - d.qa_dot;
    // The law's coordinates: q_a, or rho_a = J q_a + [0, L] (so rho_tilde_a = J qtilde_a).
    const Eigen::Vector2d e = jac_ * r.qt.array(), ed = jac_ * r.qtd.array();
    const Eigen::Vector2d acc_d = jac_ * d.qa_ddot.array();
    r.vel = jac_ * qdm.head<2>().array();
    const Eigen::Array2d lam = config_.lambda.array();
    r.s = ed + (lam * e.array()).matrix() + alpha_ * theta;
    r.acc_r = acc_d - (2.0 * lam * ed.array()).matrix() - (lam * lam * e.array()).matrix() -
              alpha_ * thetadot - (lam * alpha_.array()).matrix() * theta;
    return r;
  }

  static std::uint64_t next_id() {
    static std::atomic<std::uint64_t> last{0};
    return ++last;
  }

  std::uint64_t id_ = next_id();  // desired_at's key: unique among the laws of this process
  SlidingModeConfig config_;
  CraneParams design_;
  QuinticTrajectory trajectory_;
  DesiredMap desired_;
  double delta_theta_ = 0.0, delta_phi_ = 0.0;
  bool rho_ = false;
  // J_ra0 = diag(1, -r) (rho_a) or 1 (q_a), by its diagonal: the products are elementwise.
  Eigen::Array2d jac_;
  Eigen::Vector2d p_;       // diag(jac_^-1)
  Eigen::Vector2d alpha_;   // [alpha, 0]
  int states_ = 12;
  bool gamma_diagonal_ = true;
  AdaptiveGain gamma_inverse_ = AdaptiveGain::Zero();
};

}  // namespace

SlidingRegressor sliding_regressor(const Eigen::Vector2d& acc_r, const Eigen::Vector2d& vel,
                                   double rate_u) {
  SlidingRegressor w = SlidingRegressor::Zero();
  for (int i = 0; i < 2; ++i) {
    w.block<1, 2>(i, 2 * i) = acc_r.transpose();
    w.block<1, 2>(i, 4 + 2 * i) = vel.transpose();
    w(i, 8 + i) = rate_u;
    w(i, 10 + i) = 1.0;
  }
  return w;
}

AdaptiveVector sliding_parameter_vector(const CraneParams& design, SlidingCoordinates coordinates,
                                        const Eigen::Vector3d& q, const Eigen::Vector3d& qdot) {
  const Eigen::Vector2d p = coordinates == SlidingCoordinates::kRhoA
                                ? inverse_jacobian_diagonal(design.winch_radius)
                                : Eigen::Vector2d::Ones();
  return pack(rigid_reduction(design, q(1), q(2), qdot), p);
}

AdaptiveVector rho_parameter_map(double winch_radius) {
  const Eigen::Vector2d p = inverse_jacobian_diagonal(winch_radius);
  AdaptiveVector t;
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) t(2 * i + j) = t(4 + 2 * i + j) = p(i) * p(j);
    t(8 + i) = t(10 + i) = p(i);
  }
  return t;
}

Eigen::Vector2d resolved_sliding_deltas(const SlidingModeConfig& config, const CraneParams& design) {
  if (config.feedforward != SlidingFeedforward::kFull) return Eigen::Vector2d::Zero();
  Eigen::Vector2d out;
  if (!config.delta_theta || !config.delta_phi) {
    const MassBounds b = compute_mass_bounds(design);
    const bool rho = config.coordinates == SlidingCoordinates::kRhoA;
    out(0) = rho ? b.delta_theta_rho : b.delta_theta;
    out(1) = rho ? b.delta_phi_rho : b.delta_phi;
  }
  if (config.delta_theta) out(0) = *config.delta_theta;
  if (config.delta_phi) out(1) = *config.delta_phi;
  return out;
}

std::unique_ptr<Controller> make_sliding_mode_controller(const SlidingModeConfig& config,
                                                         const CraneParams& design,
                                                         QuinticTrajectory trajectory,
                                                         StretchModel stretch) {
  design.validate();
  return std::make_unique<SlidingModeController>(config, design, std::move(trajectory), stretch);
}

}  // namespace cranelab

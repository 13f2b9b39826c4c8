#include "cranelab/crane_params.h"

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>

namespace cranelab {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

const std::array<ScalarField, 11> kScalarFields{{
    {"trolley_mass", "kg", "m1", &CraneParams::trolley_mass, 0.0, kInf, true, "trolley mass"},
    {"payload_mass", "kg", "m2", &CraneParams::payload_mass, 0.0, kInf, true, "payload mass"},
    {"winch_mass", "kg", "mw", &CraneParams::winch_mass, 0.0, kInf, true,
     "winch drum mass (disc inertia mw r^2/2)"},
    {"winch_radius", "m", "r", &CraneParams::winch_radius, 0.0, kInf, true, "winch drum radius"},
    {"winch_inertia", "kg m^2", "J_m", &CraneParams::winch_inertia, 0.0, kInf, false,
     "motor and gearbox inertia reflected to the drum axis, added to mw r^2/2"},
    {"cable_youngs_modulus", "Pa", "E", &CraneParams::cable_youngs_modulus, 0.0, kInf, true,
     "cable Young's modulus"},
    {"cable_density", "kg/m^3", "rho_c", &CraneParams::cable_density, 0.0, kInf, false,
     "cable density (0 = massless, rigid cable only)"},
    {"cable_radius", "m", "r_c", &CraneParams::cable_radius, 0.0, kInf, true, "cable radius"},
    {"nominal_length", "m", "L", &CraneParams::nominal_length, 0.0, kInf, true,
     "free cable length at phi = 0"},
    {"gravity", "m/s^2", "g", &CraneParams::gravity, 0.0, kInf, false, "gravitational acceleration"},
    {"sway_damping", "N m s/rad", "c_theta", &CraneParams::sway_damping, 0.0, kInf, false,
     "viscous sway damping"},
}};

std::string range_text(const ScalarField& f) {
  const char* lo = f.min_exclusive ? "(" : "[";
  if (std::isinf(f.max)) return fmt::format("{}{}, inf)", lo, f.min);
  return fmt::format("{}{}, {}]", lo, f.min, f.max);
}

}  // namespace

double min_symmetric_eigenvalue(const Eigen::MatrixXd& a) {
  if (a.size() == 0) return 0.0;
  const Eigen::MatrixXd sym = 0.5 * (a + a.transpose());
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(sym, Eigen::EigenvaluesOnly)
      .eigenvalues()
      .minCoeff();
}

std::span<const ScalarField> plant_scalar_fields() { return kScalarFields; }

namespace {

// The one list behind parsing, printing and the error message.
constexpr std::pair<RitzBasisKind, std::string_view> kBasisNames[] = {
    {RitzBasisKind::kSine, "sine"},
    {RitzBasisKind::kOrthonormal, "orthonormal"},
};

}  // namespace

RitzBasisKind parse_ritz_basis_kind(std::string_view name) {
  std::string allowed;
  for (const auto& [kind, text] : kBasisNames) {
    if (text == name) return kind;
    allowed += fmt::format("{}{}", allowed.empty() ? "" : ", ", text);
  }
  throw std::invalid_argument(
      fmt::format("plant.basis = \"{}\" is not one of: {}", name, allowed));
}

std::string_view to_string(RitzBasisKind kind) {
  for (const auto& [k, text] : kBasisNames) {
    if (k == kind) return text;
  }
  throw std::invalid_argument(
      fmt::format("to_string: unknown RitzBasisKind {}", static_cast<int>(kind)));
}

double CraneParams::cable_area() const { return std::numbers::pi * cable_radius * cable_radius; }

double CraneParams::cable_mass_per_length() const { return cable_density * cable_area(); }

void CraneParams::validate() const {
  for (const ScalarField& f : kScalarFields) {
    const double v = this->*f.member;
    const bool below = f.min_exclusive ? !(v > f.min) : !(v >= f.min);
    if (!std::isfinite(v) || below || v > f.max) {
      throw std::invalid_argument(fmt::format("plant.{} = {} [{}] is out of range; allowed: {}",
                                              f.key, v, f.unit, range_text(f)));
    }
  }
  if (basis != RitzBasisKind::kSine && basis != RitzBasisKind::kOrthonormal) {
    throw std::invalid_argument(fmt::format("plant.basis = {} is not a RitzBasisKind",
                                            static_cast<int>(basis)));
  }
  const int max_modes = basis == RitzBasisKind::kSine ? kMaxSineModes : kMaxModes;
  if (modes < 0 || modes > max_modes) {
    throw std::invalid_argument(fmt::format(
        "plant.modes = {} is out of range for plant.basis = \"{}\"; allowed: integer 0..{}{}", modes,
        to_string(basis), max_modes,
        basis == RitzBasisKind::kSine
            ? fmt::format(" (up to {} with plant.basis = \"orthonormal\")", kMaxModes)
            : std::string()));
  }
  if (modes > 0 && !(cable_density > 0.0)) {
    throw std::invalid_argument(fmt::format(
        "plant.cable_density = {} with plant.modes = {}: an elastic cable (modes > 0) needs a "
        "positive density; a massless cable is allowed only with modes = 0",
        cable_density, modes));
  }
  if (cable_damping.size() != 0 && cable_damping_ratio >= 0.0) {
    throw std::invalid_argument(
        "plant.cable_damping and plant.cable_damping_ratio are both set; give one of them");
  }
  if (cable_damping.size() != 0) {
    if (cable_damping.rows() != modes || cable_damping.cols() != modes) {
      throw std::invalid_argument(fmt::format(
          "plant.cable_damping is {}x{}; allowed: an N x N array with N = plant.modes = {}",
          cable_damping.rows(), cable_damping.cols(), modes));
    }
    if (!cable_damping.allFinite()) {
      throw std::invalid_argument("plant.cable_damping has a non-finite entry");
    }
  }
  if (cable_damping.size() != 0 && !allow_indefinite_damping) {
    const double min_eig = min_symmetric_eigenvalue(cable_damping);
    // Relative slack for round-off in a matrix that is PSD on paper.
    constexpr double kPsdRelTol = 1e-12;
    if (min_eig < -kPsdRelTol * cable_damping.cwiseAbs().maxCoeff()) {
      throw std::invalid_argument(fmt::format(
          "plant.cable_damping: its symmetric part has eigenvalue {:.6g} < 0, so it can feed "
          "energy into the cable; allowed: a matrix with positive semidefinite symmetric part, or "
          "set plant.allow_indefinite_damping = true to accept it (with a warning)",
          min_eig));
    }
  }
  if (cable_damping_length > 0.0 && !(cable_damping_length <= nominal_length)) {
    throw std::invalid_argument(fmt::format(
        "plant.cable_damping_length = {} [m] is out of range; allowed: (0, nominal_length = {}]",
        cable_damping_length, nominal_length));
  }
  if (cable_damping_ratio >= 0.0 && !(cable_damping_ratio < 1.0)) {
    throw std::invalid_argument(fmt::format(
        "plant.cable_damping_ratio = {} is out of range; allowed: [0, 1)", cable_damping_ratio));
  }
  if (nominal_length / winch_radius > 1e9) {
    throw std::invalid_argument(fmt::format(
        "plant.nominal_length / plant.winch_radius = {} is too large; allowed: <= 1e9",
        nominal_length / winch_radius));
  }
}

}  // namespace cranelab

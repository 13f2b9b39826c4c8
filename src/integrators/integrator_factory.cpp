// make_integrator(), the option checks and the name <-> kind mapping.
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>

#include "cranelab/integrator.h"
#include "cvode_integrator.h"
#include "dop853.h"
#include "dopri5.h"
#include "integrator_checks.h"
#include "radau5.h"
#include "rk4.h"
#include "rodas4.h"

namespace cranelab {

// arkode_integrator.cpp (the class is private to that file).
std::unique_ptr<Integrator> make_arkode_dirk_integrator(const IntegratorOptions& options);

namespace {

struct KindName {
  IntegratorKind kind;
  std::string_view name;
};

// The one list behind parsing, printing and the error message.
constexpr KindName kKindNames[] = {
    {IntegratorKind::kRk4, "rk4"},
    {IntegratorKind::kDopri5, "dopri5"},
    {IntegratorKind::kCvodeBdf, "cvode"},
    {IntegratorKind::kArkodeDirk, "arkode_dirk"},
    {IntegratorKind::kRodas4, "rodas4"},
    {IntegratorKind::kDop853, "dop853"},
    {IntegratorKind::kRadau5, "radau5"},
};

std::string allowed_names() {
  std::string names;
  for (const KindName& entry : kKindNames) {
    if (!names.empty()) names += ", ";
    names += entry.name;
  }
  return names;
}

[[noreturn]] void throw_out_of_range(std::string_view option, const std::string& value,
                                     std::string_view range) {
  throw std::invalid_argument("integrator option " + std::string(option) + " = " + value +
                              " is outside the allowed range " + std::string(range));
}

void require(bool ok, std::string_view option, double value, const std::string& range) {
  if (!ok) throw_out_of_range(option, integrator_checks::format_number(value), range);
}

void validate(const IntegratorOptions& o) {
  const double kEpsilon = std::numeric_limits<double>::epsilon();
  require(o.rtol > 0.0 && o.rtol < 1.0, "rtol", o.rtol, "(0, 1)");
  require(o.atol > 0.0 && std::isfinite(o.atol), "atol", o.atol, "(0, inf)");
  require(o.fixed_step > 0.0 && std::isfinite(o.fixed_step), "fixed_step", o.fixed_step,
          "(0, inf) s");
  require(o.initial_step >= 0.0 && std::isfinite(o.initial_step), "initial_step", o.initial_step,
          "[0, inf) s (0 = chosen by the method)");
  require(o.max_step >= 0.0 && std::isfinite(o.max_step), "max_step", o.max_step,
          "[0, inf) s (0 = unlimited)");
  // Below machine epsilon t + h could equal t and the step would not advance.
  require(o.min_step >= kEpsilon && o.min_step < 1.0, "min_step", o.min_step,
          "[" + integrator_checks::format_number(kEpsilon) + ", 1) (relative to |t| + 1)");
  if (o.max_steps <= 0) throw_out_of_range("max_steps", std::to_string(o.max_steps), "[1, inf)");
  if (o.cvode_max_order < 1 || o.cvode_max_order > 5) {
    throw_out_of_range("cvode_max_order", std::to_string(o.cvode_max_order),
                       "1..5 (BDF is unstable above 5)");
  }
  switch (o.arkode_table) {
    case ArkodeDirkTable::kArk436L2SA:
    case ArkodeDirkTable::kArk437L2SA:
    case ArkodeDirkTable::kArk548L2SA:
    case ArkodeDirkTable::kArk548L2SAb:
      break;
    default:
      throw_out_of_range("arkode_table", std::to_string(static_cast<int>(o.arkode_table)),
                         "the ArkodeDirkTable values");
  }
  if (o.arkode_interpolant != ArkodeInterpolant::kHermite &&
      o.arkode_interpolant != ArkodeInterpolant::kLagrange) {
    throw_out_of_range("arkode_interpolant", std::to_string(static_cast<int>(o.arkode_interpolant)),
                       "kHermite, kLagrange");
  }
}

}  // namespace

IntegratorKind parse_integrator_kind(std::string_view name) {
  for (const KindName& entry : kKindNames) {
    if (entry.name == name) return entry.kind;
  }
  throw std::invalid_argument("integrator \"" + std::string(name) +
                              "\" is not one of: " + allowed_names());
}

std::string_view to_string(IntegratorKind kind) {
  for (const KindName& entry : kKindNames) {
    if (entry.kind == kind) return entry.name;
  }
  throw std::invalid_argument("to_string: unknown IntegratorKind " +
                              std::to_string(static_cast<int>(kind)));
}

std::unique_ptr<Integrator> make_integrator(IntegratorKind kind, const IntegratorOptions& options) {
  validate(options);
  switch (kind) {
    case IntegratorKind::kRk4:
      return std::make_unique<Rk4Integrator>(options);
    case IntegratorKind::kDopri5:
      return std::make_unique<Dopri5Integrator>(options);
    case IntegratorKind::kCvodeBdf:
      return std::make_unique<CvodeIntegrator>(options);
    case IntegratorKind::kArkodeDirk:
      return make_arkode_dirk_integrator(options);
    case IntegratorKind::kRodas4:
      return std::make_unique<Rodas4Integrator>(options);
    case IntegratorKind::kDop853:
      return std::make_unique<Dop853Integrator>(options);
    case IntegratorKind::kRadau5:
      return std::make_unique<Radau5Integrator>(options);
  }
  throw std::invalid_argument("make_integrator: unknown IntegratorKind " +
                              std::to_string(static_cast<int>(kind)));
}

}  // namespace cranelab

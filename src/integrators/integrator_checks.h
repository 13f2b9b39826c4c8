// Checks shared by the integrators in this directory (private header, not installed).
#pragma once

#include <Eigen/Core>
#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <string_view>

#include "cranelab/ode_system.h"

namespace cranelab::integrator_checks {

// Shortest text that reads back to the same double ("1e-20", "0.1"), for error messages.
inline std::string format_number(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

inline void require_initialized(std::string_view integrator, bool initialized) {
  if (!initialized) {
    throw std::logic_error(std::string(integrator) +
                           ": step() or reinitialize() called before initialize()");
  }
}

inline void require_dimension(std::string_view integrator, const OdeSystem& system,
                              const Eigen::VectorXd& x) {
  if (system.dimension() <= 0 || x.size() != system.dimension()) {
    throw std::invalid_argument(std::string(integrator) + ": state has " +
                                std::to_string(x.size()) + " entries but the system dimension is " +
                                std::to_string(system.dimension()));
  }
}

// step() integrates forward to a finite t_stop; one behind time() is a caller bug, not a
// simulation outcome.
inline void require_forward(std::string_view integrator, double t_stop, double t) {
  if (!(t_stop >= t) || !std::isfinite(t_stop)) {
    throw std::invalid_argument(std::string(integrator) +
                                ": step(t_stop = " + format_number(t_stop) +
                                ") is not finite or is behind time() = " + format_number(t));
  }
}

// Roundoff slack when testing that t lies in the last step [t0, t1]: callers compute t as
// t0 + s * (t1 - t0), which can miss an end by a few ulps. Same factor as CVODE's tfuzz.
inline bool within_step(double t, double t0, double t1) {
  constexpr double kFuzzUlps = 100.0;
  const double fuzz =
      kFuzzUlps * std::numeric_limits<double>::epsilon() * (std::abs(t1) + (t1 - t0));
  return t >= t0 - fuzz && t <= t1 + fuzz;
}

}  // namespace cranelab::integrator_checks

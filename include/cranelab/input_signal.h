// Open-loop inputs f(t) and tau(t): each a sum of terms (constant, step, sine, piecewise-linear
// table, or the holding torque of the hanging equilibrium). Controllers come in a later issue.
#pragma once

#include <string>
#include <vector>

namespace cranelab {

struct SignalTerm {
  enum class Kind { kConstant, kStep, kSine, kTable, kHolding };
  Kind kind = Kind::kConstant;
  double value = 0.0;       // kConstant: value; kHolding: resolved holding torque (set by the simulator)
  double before = 0.0;      // kStep: value for t < time
  double after = 0.0;       // kStep: value for t >= time
  double time = 0.0;        // kStep: switching time [s]
  double amplitude = 0.0;   // kSine: a sin(2 pi freq t + phase) + offset
  double frequency = 0.0;   // kSine [Hz]
  double phase = 0.0;       // kSine [rad]
  double offset = 0.0;      // kSine
  double scale = 1.0;       // kHolding: multiple of the holding torque
  std::vector<double> times, values;  // kTable: strictly increasing knots; held constant outside

  double evaluate(double t) const;
  // Times where the signal or its slope jumps (integrators restart there).
  void append_breakpoints(std::vector<double>& out) const;
};

struct Signal {
  std::vector<SignalTerm> terms;  // summed; empty = 0
  double evaluate(double t) const;
  void append_breakpoints(std::vector<double>& out) const;
  bool has_holding() const;
};

std::string to_string(SignalTerm::Kind kind);

}  // namespace cranelab

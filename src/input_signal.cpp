#include "cranelab/input_signal.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace cranelab {

double SignalTerm::evaluate(double t) const {
  switch (kind) {
    case Kind::kConstant:
    case Kind::kHolding:
      return value;
    case Kind::kStep:
      return t < time ? before : after;
    case Kind::kSine:
      return amplitude * std::sin(2.0 * std::numbers::pi * frequency * t + phase) + offset;
    case Kind::kTable: {
      if (times.empty()) return 0.0;
      if (t <= times.front()) return values.front();
      if (t >= times.back()) return values.back();
      const auto it = std::upper_bound(times.begin(), times.end(), t);
      const size_t i = static_cast<size_t>(it - times.begin());
      const double w = (t - times[i - 1]) / (times[i] - times[i - 1]);
      return (1.0 - w) * values[i - 1] + w * values[i];
    }
  }
  return 0.0;
}

void SignalTerm::append_breakpoints(std::vector<double>& out) const {
  if (kind == Kind::kStep) out.push_back(time);
  if (kind == Kind::kTable) out.insert(out.end(), times.begin(), times.end());
}

double Signal::evaluate(double t) const {
  double sum = 0.0;
  for (const SignalTerm& term : terms) sum += term.evaluate(t);
  return sum;
}

void Signal::append_breakpoints(std::vector<double>& out) const {
  for (const SignalTerm& term : terms) term.append_breakpoints(out);
}

bool Signal::has_holding() const {
  return std::any_of(terms.begin(), terms.end(),
                     [](const SignalTerm& term) { return term.kind == SignalTerm::Kind::kHolding; });
}

std::string to_string(SignalTerm::Kind kind) {
  switch (kind) {
    case SignalTerm::Kind::kConstant: return "constant";
    case SignalTerm::Kind::kStep: return "step";
    case SignalTerm::Kind::kSine: return "sine";
    case SignalTerm::Kind::kTable: return "table";
    case SignalTerm::Kind::kHolding: return "holding";
  }
  return "?";
}

}  // namespace cranelab

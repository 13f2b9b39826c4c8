// Private: sin and cos of the sway angle, remembered per thread for the last angle asked.
//
// The implicit integrators evaluate the crane at one sway angle many times in a row: every column
// of a difference-quotient Jacobian but theta's, the input slopes' extra evaluations, and a
// sample's model and law evaluations. A pure function of its argument (compared to the bit, so
// -0 is not +0), so the cache is correct whatever called it last, and per thread, so it is safe
// to call from several.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>

namespace cranelab::detail {

inline void sin_cos(double angle, double& s, double& c) {
  struct Last {
    std::uint64_t bits = std::bit_cast<std::uint64_t>(0.0);
    double s = 0.0, c = 1.0;
  };
  thread_local Last last;
  const std::uint64_t bits = std::bit_cast<std::uint64_t>(angle);
  if (bits != last.bits) last = {bits, std::sin(angle), std::cos(angle)};
  s = last.s;
  c = last.c;
}

}  // namespace cranelab::detail

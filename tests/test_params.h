// Parameter sets and seeds shared by the model and controller suites.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "cranelab/crane_params.h"

namespace cranelab::test_params {

// The thesis' Section 3.4 crane, written out (not left to CraneParams' defaults, so a changed
// default cannot move the tests): m1 = 5, m2 = 500, mw = 20 kg, r = 0.1 m, E = 20 GPa,
// rho_c = 1000 kg/m^3, r_c = 2 mm, L = 5 m, g = 9.81.
inline CraneParams section_34(int modes) {
  CraneParams p;
  p.trolley_mass = 5.0;
  p.payload_mass = 500.0;
  p.winch_mass = 20.0;
  p.winch_radius = 0.1;
  p.cable_youngs_modulus = 20e9;
  p.cable_density = 1000.0;
  p.cable_radius = 0.002;
  p.nominal_length = 5.0;
  p.gravity = 9.81;
  p.modes = modes;
  return p;
}

// The base seed of a suite's randomized tests: CRANELAB_TEST_SEED if set, else `fallback`;
// printed so that a failure can be replayed.
inline unsigned base_seed(unsigned fallback) {
  unsigned seed = fallback;
  if (const char* s = std::getenv("CRANELAB_TEST_SEED")) seed = static_cast<unsigned>(std::stoul(s));
  return seed;
}

}  // namespace cranelab::test_params

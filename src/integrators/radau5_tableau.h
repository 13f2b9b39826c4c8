// The 3-stage Radau IIA method of order 5 (Hairer & Wanner II, §IV.5 and §IV.8; radau5.f, 1996)
// in the form the "radau5" integrator uses (radau5.h): its nodes, the eigenvalues of A^-1 and the
// matrices T, T^-1 that block-diagonalise it, T^-1 A^-1 T = diag(gamma, [[alpha, -beta], [beta,
// alpha]]), and the coefficients of the embedded error estimate. The numbers are radau5.f's;
// tests/test_radau5.cpp builds A from the collocation conditions and checks every one of them.
//
// Private header, shared with tests/test_radau5.cpp.
#pragma once

#include <cmath>

namespace cranelab::radau5_tableau {

inline const double kSqrt6 = std::sqrt(6.0);
inline const double kC1 = (4.0 - kSqrt6) / 10.0;  // nodes c = (c1, c2, 1)
inline const double kC2 = (4.0 + kSqrt6) / 10.0;

// Error estimate: err = (gamma / h I - J)^-1 (f(x0) + (d1 Z1 + d2 Z2 + d3 Z3) / h).
inline const double kD1 = -(13.0 + 7.0 * kSqrt6) / 3.0;
inline const double kD2 = (-13.0 + 7.0 * kSqrt6) / 3.0;
inline const double kD3 = -1.0 / 3.0;

// The real eigenvalue gamma and the complex pair alpha +- i beta of A^-1.
inline const double kGamma = 30.0 / (6.0 + std::cbrt(81.0) - std::cbrt(9.0));
inline const double kAlphaBetaNorm = [] {
  const double a = (12.0 - std::cbrt(81.0) + std::cbrt(9.0)) / 60.0;
  const double b = (std::cbrt(81.0) + std::cbrt(9.0)) * std::sqrt(3.0) / 60.0;
  return a * a + b * b;
}();
inline const double kAlpha = (12.0 - std::cbrt(81.0) + std::cbrt(9.0)) / 60.0 / kAlphaBetaNorm;
inline const double kBeta =
    (std::cbrt(81.0) + std::cbrt(9.0)) * std::sqrt(3.0) / 60.0 / kAlphaBetaNorm;

// T (row-major; T32 = 1, T33 = 0) and T^-1.
inline constexpr double kT[3][3] = {
    {9.1232394870892942792e-02, -0.14125529502095420843, -3.0029194105147424492e-02},
    {0.24171793270710701896, 0.20412935229379993199, 0.38294211275726193779},
    {0.96604818261509293619, 1.0, 0.0},
};
inline constexpr double kTi[3][3] = {
    {4.3255798900631553510, 0.33919925181580986954, 0.54177053993587487119},
    {-4.1787185915519047273, -0.32768282076106238708, 0.47662355450055045196},
    {-0.50287263494578687595, 2.5719269498556054292, -0.59603920482822492497},
};

}  // namespace cranelab::radau5_tableau

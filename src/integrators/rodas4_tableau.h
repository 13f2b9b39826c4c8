// The coefficients of RODAS4 (Hairer & Wanner II, §IV.7, Table 7.2; rodas.f, METH = 1) in the
// transformed form the integrator uses (rodas4.h):
//
//   X_i = x0 + sum_{j<i} a_ij K_j,
//   (I / (h gamma) - J) K_i = f(t0 + alpha_i h, X_i) + sum_{j<i} (c_ij / h) K_j + gamma_i h f_t,
//   x1 = X_6 + K_6 (stiffly accurate), error estimate K_6.
//
// Private header, shared with tests/test_rodas4.cpp, which recovers the method's classical form
// (alpha_ij, gamma_ij, b_i) from these numbers and checks its order conditions, the embedded
// method's, L-stability and the row sums alpha_i and gamma_i.
#pragma once

namespace cranelab::rodas4_tableau {

inline constexpr int kStages = 6;
inline constexpr double kGamma = 0.25;  // the diagonal gamma_ii
inline constexpr double kAlpha[kStages] = {0.0, 0.386, 0.21, 0.63, 1.0, 1.0};
inline constexpr double kGammaSum[kStages] = {0.25, -0.1043, 0.1035, -0.0362, 0.0, 0.0};
inline constexpr double kA[kStages][kStages - 1] = {
    {},
    {1.544},
    {0.9466785280815826, 0.2557011698983284},
    {3.314825187068521, 2.896124015972201, 0.9986419139977817},
    {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895},
    {1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895, 1.0},
};
inline constexpr double kC[kStages][kStages - 1] = {
    {},
    {-5.6688},
    {-2.430093356833875, -0.2063599157091915},
    {-0.1073529058151375, -9.594562251023355, -20.47028614809616},
    {7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616},
    {8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
     -6.058818238834054},
};

}  // namespace cranelab::rodas4_tableau

// The paper's model (Cho, Kim, Kim, ICCAS 2005, Eq. 5-8) and its closed form.
//
// Theta nodes in the text's order (Section 3.1): theta_j = -90, 0, 90, 180 deg
// for j = 1..4; z nodes z_i = 0, z_m/2, z_m for i = 1..3. delta[i][j] is the
// sag in mm at z = z_i, theta = theta_j, x = x_m.
//
// f_i(theta) = sum_{k=1..7} a_k theta^(7-k), theta in rad wrapped to [-pi, pi),
// meets f(theta_j) = delta_ij, f(-pi) = f(pi) and f'(-pi) = f'(pi) (C1 across
// the wrap). Those six conditions leave a6 free; the printed a2, a4, a6 fix it
// by f'(+-pi) = 0, which makes the sextic unique. The printed a1 (Eq. 6 and
// Eq. 17) is wrong; PaperSexticCoefficients uses the derived one. See
// docs/model.md and notebooks/closed_form.ipynb.
#pragma once

#include <array>

#include "libfit/model/model.hpp"

namespace libfit::model {

using Deltas = std::array<std::array<double, 4>, 3>;  // [z node i][theta node j], mm
using SexticCoeffs = std::array<double, 7>;            // a_1..a_7, a_k multiplies theta^(7-k)

// Theta nodes (deg) in the text's order.
inline constexpr std::array<double, 4> kPaperThetaNodesDeg = {-90.0, 0.0, 90.0, 180.0};

// The derived (correct) closed form: a_1..a_7 from the four node values d[j]
// at kPaperThetaNodesDeg.
SexticCoeffs PaperSexticCoefficients(const std::array<double, 4>& d) noexcept;

// f(theta) = sum a_k theta^(7-k) at theta in rad (no wrapping), and its derivative.
double EvaluateSextic(const SexticCoeffs& a, double theta_rad, double* df_dtheta = nullptr) noexcept;

// The paper model as a general Model: one block x^2/x_m^2 (x) Lagrange z at
// {0, z_m/2, z_m} (x) PaperSextic(theta), coefficients = delta[i][j], row-major.
Model PaperModel(double x_max_mm, double z_max_mm, const Deltas& delta);
// The inverse: reads delta back from a Model built by PaperModel (or fitted in its layout).
Deltas PaperDeltas(const Model& model);

}  // namespace libfit::model

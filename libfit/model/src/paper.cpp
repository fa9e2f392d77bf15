#include "libfit/model/paper.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace libfit::model {

SexticCoeffs PaperSexticCoefficients(const std::array<double, 4>& d) noexcept {
  // Derived form (notebooks/closed_form.ipynb, docs/model.md), d in the text's
  // node order -90, 0, 90, 180 deg. a2..a7 equal the print (Eq. 6 and 17);
  // a1 is printed with the deltas rotated to Eq. 7's node order (and, in Eq. 6,
  // over pi^5 instead of pi^6).
  constexpr double pi = std::numbers::pi;
  const double pi2 = pi * pi, pi3 = pi2 * pi, pi4 = pi3 * pi, pi5 = pi4 * pi, pi6 = pi5 * pi;
  SexticCoeffs a;
  a[0] = 4.0 * (8.0 * d[0] - 9.0 * d[1] + 8.0 * d[2] - 7.0 * d[3]) / (9.0 * pi6);
  a[1] = 16.0 * (d[2] - d[0]) / (9.0 * pi5);
  a[2] = (47.0 * d[3] - 64.0 * d[2] + 81.0 * d[1] - 64.0 * d[0]) / (9.0 * pi4);
  a[3] = 32.0 * (d[0] - d[2]) / (9.0 * pi3);
  a[4] = 2.0 * (-5.0 * d[3] + 16.0 * d[2] - 27.0 * d[1] + 16.0 * d[0]) / (9.0 * pi2);
  a[5] = 16.0 * (d[2] - d[0]) / (9.0 * pi);
  a[6] = d[1];
  return a;
}

double EvaluateSextic(const SexticCoeffs& a, double theta_rad, double* df_dtheta) noexcept {
  double f = a[0], df = 0.0;
  for (int k = 1; k < 7; ++k) {
    df = df * theta_rad + f;
    f = f * theta_rad + a[k];
  }
  if (df_dtheta) *df_dtheta = df;
  return f;
}

Model PaperModel(double x_max_mm, double z_max_mm, const Deltas& delta) {
  if (!std::isfinite(x_max_mm) || !(x_max_mm > 0.0)) throw std::invalid_argument("paper model: x_max_mm must be > 0");
  if (!std::isfinite(z_max_mm) || !(z_max_mm > 0.0)) throw std::invalid_argument("paper model: z_max_mm must be > 0");
  Model m;
  Block b;
  b.name = "paper";
  b.factors.push_back({kSlotX, Basis::Power({2}, x_max_mm)});                               // (x/x_m)^2, Eq. 5
  b.factors.push_back({kSlotZ, Basis::Lagrange({0.0, 0.5 * z_max_mm, z_max_mm})});          // Eq. 8
  b.factors.push_back({kSlotTheta, Basis::PaperSextic()});                                 // Eq. 6
  const int idx = m.AddBlock(std::move(b));
  const int off = m.blocks()[idx].offset;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) m.coefficients()[off + 4 * i + j] = delta[i][j];
  return m;
}

namespace {
bool IsPaperBlock(const Block& b) {
  if (b.factors.size() != 3) return false;
  const Factor& fx = b.factors[0];
  const Factor& fz = b.factors[1];
  const Factor& ft = b.factors[2];
  return fx.variable == kSlotX && fx.basis.kind() == BasisKind::kPower && fx.basis.size() == 1 &&
         fx.basis.params()[0] == 2.0 && fz.variable == kSlotZ && fz.basis.kind() == BasisKind::kLagrange &&
         fz.basis.size() == 3 && fz.basis.params()[0] == 0.0 &&
         fz.basis.params()[1] == 0.5 * fz.basis.params()[2] && ft.variable == kSlotTheta &&
         ft.basis.kind() == BasisKind::kPaperSextic;
}
}  // namespace

Deltas PaperDeltas(const Model& model) {
  for (const Block& b : model.blocks()) {
    if (!IsPaperBlock(b)) continue;
    Deltas d;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) d[i][j] = model.coefficients()[b.offset + 4 * i + j];
    return d;
  }
  throw std::invalid_argument("paper deltas: the model has no block in the paper's layout (x^2 x Lagrange z{0,zm/2,zm} x paper sextic)");
}

}  // namespace libfit::model

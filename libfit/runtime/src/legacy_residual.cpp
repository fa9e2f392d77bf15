#include "libfit/runtime/legacy_residual.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "comp_file_internal.hpp"
#include "envelope_grid.hpp"

namespace libfit::runtime {
namespace {
constexpr int kN = 12;  // paper deltas, k = 4 i + j
}  // namespace

std::vector<GridAxis> LegacyGrid(const model::Model& m, const std::vector<ChannelRange>& envelope) {
  internal::GridSizes sizes;
  sizes.z = kLegacyGridZ;
  sizes.x = kLegacyGridX;
  sizes.theta_full = kLegacyGridThetaFull;
  sizes.channel = kLegacyGridChannel;
  std::vector<internal::GridAxis> axes;
  std::string err;
  for (;;) {
    if (!internal::BuildGrid(m, envelope, sizes, &axes, &err)) throw std::invalid_argument(err);
    if (internal::GridPoints(axes) <= kLegacyMaxGridPoints || sizes.channel <= 2) break;
    --sizes.channel;
  }
  return axes;
}

LegacyResidual EvaluateLegacyTable(const model::Model& m, const std::vector<ChannelRange>& envelope, double x_max_mm,
                                   double z_max_mm, const model::Deltas& delta_mm) {
  const model::Model paper = model::PaperModel(x_max_mm, z_max_mm, model::Deltas{});
  if (paper.num_coefficients() != kN) throw std::logic_error("PaperModel does not have 12 coefficients");
  std::array<double, kN> c{}, row{}, a_r{}, a_a{}, a_max{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) c[static_cast<std::size_t>(4 * i + j)] = delta_mm[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  LegacyResidual res;
  double ss = 0.0;
  // The paper model sees only z, x, theta (slots 0..2 of both models).
  internal::ForEachGridPoint(LegacyGrid(m, envelope), [&](const double* in) {
    paper.DesignRow(in, row.data());
    double yp = 0.0;
    for (int k = 0; k < kN; ++k) yp += row[static_cast<std::size_t>(k)] * c[static_cast<std::size_t>(k)];
    const double y = m.Evaluate(in);
    const double r = y - yp;
    for (std::size_t k = 0; k < row.size(); ++k) {
      a_r[k] += row[k] * r;
      a_a[k] += row[k] * row[k];
      a_max[k] = std::max(a_max[k], std::abs(row[k]));
    }
    ss += r * r;
    res.max_abs_mm = std::max(res.max_abs_mm, std::abs(r));
    res.model_max_abs_mm = std::max(res.model_max_abs_mm, std::abs(y));
    ++res.grid_points;
  });
  const double n = static_cast<double>(res.grid_points);
  res.rms_mm = res.grid_points > 0 ? std::sqrt(ss / n) : 0.0;
  for (std::size_t k = 0; k < row.size(); ++k)
    res.correction_mm[k] = a_a[k] > 0.0 ? std::abs(a_r[k]) / a_a[k] * a_max[k] : 0.0;
  return res;
}

bool internal::LegacyAgrees(const model::Model& m, const std::vector<ChannelRange>& envelope, double x_max_mm,
                            double z_max_mm, const LegacyTable& stored, std::string* why) {
  const LegacyResidual res = EvaluateLegacyTable(m, envelope, x_max_mm, z_max_mm, stored.delta_mm);
  const double tol = 1e-6 + 1e-6 * res.model_max_abs_mm;  // mm; far above the rounding of another build
  auto num = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.6g", v);
    return std::string(b);
  };
  // A table off the projection by d leaves A d in the residual, which a
  // correction of some single delta takes back (an undetermined direction,
  // A d = 0, is no contradiction).
  const auto worst = std::max_element(res.correction_mm.begin(), res.correction_mm.end());
  if (*worst > tol) {
    const long k = worst - res.correction_mm.begin();
    *why = "\"legacy.delta_mm\" contradicts the model's coefficients: the paper table is not the model's least-squares "
           "projection, correcting delta_" + std::to_string(k / 4 + 1) + std::to_string(k % 4 + 1) + " alone changes dz by " +
           num(*worst) + " mm (at most " + num(tol) + ") (edited file?); re-export it with deflect";
    return false;
  }
  auto close = [&](double a, double b) { return std::abs(a - b) <= tol + 1e-6 * std::abs(b); };
  if (!close(stored.projection_rms_mm, res.rms_mm) || !close(stored.projection_max_abs_mm, res.max_abs_mm) ||
      stored.grid_points != res.grid_points) {
    *why = "\"legacy\" projection figures contradict the model: rms " + num(stored.projection_rms_mm) + " / max " +
           num(stored.projection_max_abs_mm) + " mm / " + std::to_string(stored.grid_points) +
           " points stated, the table and the model give " + num(res.rms_mm) + " / " + num(res.max_abs_mm) + " mm / " +
           std::to_string(res.grid_points) + "; re-export it with deflect";
    return false;
  }
  return true;
}

}  // namespace libfit::runtime

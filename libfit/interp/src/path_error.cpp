#include "libfit/interp/path_error.hpp"

#include <cmath>

namespace libfit::interp {

double PathDistance(const std::vector<SegmentGeometry>& geometry, double x, double y, double* signed_mm,
                    const std::vector<bool>* mask) noexcept {
  double best = -1.0, best_signed = 0.0;
  for (std::size_t i = 0; i < geometry.size(); ++i) {
    const auto& g = geometry[i];
    if (g.type == SegmentType::kPtp) continue;
    if (mask && (i >= mask->size() || !(*mask)[i])) continue;
    const double d = g.SignedDistance(x, y);
    if (best < 0.0 || std::fabs(d) < best) {
      best = std::fabs(d);
      best_signed = d;
    }
  }
  if (signed_mm) *signed_mm = best_signed;
  return best;
}

void PathErrorStats::Add(double e) noexcept {
  if (samples == 0) {
    min_signed_mm = max_signed_mm = e;
  } else {
    min_signed_mm = std::fmin(min_signed_mm, e);
    max_signed_mm = std::fmax(max_signed_mm, e);
  }
  max_abs_mm = std::fmax(max_abs_mm, std::fabs(e));
  sum_sq += e * e;
  ++samples;
}

double PathErrorStats::Rms() const noexcept { return samples ? std::sqrt(sum_sq / samples) : 0.0; }

}  // namespace libfit::interp

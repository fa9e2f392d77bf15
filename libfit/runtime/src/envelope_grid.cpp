#include "libfit/runtime/envelope_grid.hpp"

#include <algorithm>
#include <cmath>

namespace libfit::runtime {

const ChannelRange* FindRange(const std::vector<ChannelRange>& envelope, const std::string& name) noexcept {
  for (const auto& r : envelope)
    if (r.name == name) return &r;
  return nullptr;
}

bool ThetaPeriodic(const model::Model& model) noexcept {
  for (const auto& b : model.blocks())
    for (const auto& f : b.factors)
      if (f.variable == model::kSlotTheta && !f.basis.periodic()) return false;
  return true;
}

namespace {
std::vector<double> Linspace(double lo, double hi, int n) {
  if (!(hi > lo) || n < 2) return {lo};
  std::vector<double> v(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) v[static_cast<std::size_t>(i)] = lo + (hi - lo) * i / (n - 1);
  v.back() = hi;
  return v;
}
}  // namespace

bool BuildGrid(const model::Model& model, const std::vector<ChannelRange>& envelope, const GridSizes& sizes,
               std::vector<GridAxis>* axes, std::string* error) {
  axes->clear();
  const auto& vars = model.variables();
  for (int slot = 0; slot < model.num_variables(); ++slot) {
    const ChannelRange* r = FindRange(envelope, vars[static_cast<std::size_t>(slot)]);
    if (r == nullptr) {
      if (error != nullptr) *error = "envelope lacks model variable \"" + vars[static_cast<std::size_t>(slot)] + "\"";
      return false;
    }
    GridAxis a;
    a.slot = slot;
    if (slot == model::kSlotZ) {
      a.values = Linspace(r->min, r->max, sizes.z);
    } else if (slot == model::kSlotX) {
      a.values = Linspace(r->min, r->max, sizes.x);
    } else if (slot == model::kSlotTheta) {
      const double span = r->max - r->min;
      if (span >= 360.0) {
        for (int k = 0; k < sizes.theta_full; ++k) a.values.push_back(r->min + 360.0 * k / sizes.theta_full);
      } else {
        const int n = std::max(2, static_cast<int>(std::ceil(sizes.theta_full * span / 360.0)) + 1);
        a.values = Linspace(r->min, r->max, n);
      }
    } else {
      std::vector<double> levels;
      for (const auto& b : model.blocks())
        for (const auto& f : b.factors)
          if (f.variable == slot && f.basis.kind() == model::BasisKind::kIndicator)
            for (double l : f.basis.params())
              if (l >= r->min && l <= r->max) levels.push_back(l);
      std::sort(levels.begin(), levels.end());
      levels.erase(std::unique(levels.begin(), levels.end()), levels.end());
      a.values = levels.empty() ? Linspace(r->min, r->max, sizes.channel) : levels;
    }
    axes->push_back(std::move(a));
  }
  return true;
}

long GridPoints(const std::vector<GridAxis>& axes) noexcept {
  long n = 1;
  for (const auto& a : axes) n *= static_cast<long>(a.values.size());
  return n;
}

}  // namespace libfit::runtime

#include "libfit/export/envelope.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "libfit/runtime/envelope_grid.hpp"

namespace libfit::exporter {

std::vector<runtime::ChannelRange> MakeEnvelope(const model::Model& model,
                                                const std::map<std::string, std::pair<double, double>>& ranges,
                                                const std::vector<double>& theta_deg) {
  std::set<std::string> used;
  for (const auto& b : model.blocks())
    if (b.compensable)
      for (const auto& f : b.factors) used.insert(model.variables()[static_cast<std::size_t>(f.variable)]);
  std::vector<runtime::ChannelRange> env;
  for (const auto& [name, range] : ranges) {
    if (name == "t_s" || name == "station" || name == "comp_mm") continue;
    if (name.find(':') != std::string::npos && !used.count(name)) continue;
    env.push_back({name, range.first, range.second});
    if (name != "theta_deg" || !runtime::ThetaPeriodic(model)) continue;
    std::vector<double> th;  // each direction in [min, min + 360)
    for (double t : theta_deg) {
      double d = std::fmod(t - range.first, 360.0);
      if (!std::isfinite(d)) continue;
      if (d < 0.0) d += 360.0;
      th.push_back(range.first + d);
    }
    std::sort(th.begin(), th.end());
    double widest = 0.0;
    for (std::size_t k = 1; k < th.size(); ++k) widest = std::max(widest, th[k] - th[k - 1]);
    const double wrap_gap = 360.0 - (range.second - range.first);
    if (th.size() >= 2 && widest > 0.0 && wrap_gap <= widest + kFullTurnGapToleranceDeg)
      env.back().max = range.first + 360.0;
  }
  return env;
}

}  // namespace libfit::exporter

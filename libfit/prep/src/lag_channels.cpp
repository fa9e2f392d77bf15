#include "libfit/prep/lag_channels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

#include "libfit/model/lag.hpp"

namespace libfit::prep {

using io::Log;
using io::Channel;
namespace {
constexpr int kMinLevels = 10;  // a sensor, not a setting (payload 0/80, arm 1/2)
}

std::vector<double> DefaultLagTimes() { return {300.0, 600.0, 1200.0, 2400.0, 4800.0}; }

int AddLagChannels(Log& log, const std::vector<double>& taus) {
  const std::size_t n = log.size();
  if (n < 2) return 0;
  const double duration = log.t_s.back() - log.t_s.front();
  int added = 0;
  std::vector<Channel> out;
  for (const Channel& c : log.extra) {
    bool integer = true;
    std::set<double> levels;
    for (double v : c.values) {
      if (!std::isfinite(v)) continue;
      if (std::abs(v - std::round(v)) > 1e-6) integer = false;
      if (levels.size() < kMinLevels) levels.insert(v);
    }
    if (integer || static_cast<int>(levels.size()) < kMinLevels) continue;
    for (double tau : taus) {
      if (!(tau > 0.0) || tau > 2.0 * duration) continue;
      std::vector<double> y(n);
      double state = std::numeric_limits<double>::quiet_NaN();
      for (std::size_t i = 0; i < n; ++i) {
        const double dt = i > 0 ? std::max(log.t_s[i] - log.t_s[i - 1], 0.0) : 0.0;
        state = model::LagStep(state, c.values[i], dt, tau);
        y[i] = state;
      }
      out.push_back(Channel{model::LagChannelName(c.name, tau), std::move(y)});
      ++added;
    }
  }
  for (Channel& c : out) {
    auto it = std::find_if(log.derived.begin(), log.derived.end(), [&](const Channel& d) { return d.name == c.name; });
    if (it != log.derived.end()) *it = std::move(c);
    else log.derived.push_back(std::move(c));
  }
  return added;
}

}  // namespace libfit::prep

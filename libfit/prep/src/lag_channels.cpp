#include "libfit/prep/lag_channels.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "libfit/io/channel_levels.hpp"
#include "libfit/model/lag.hpp"

namespace libfit::prep {

using io::Log;
using io::Channel;
namespace {
constexpr int kMinLevels = 10;  // a sensor, not a setting (payload 0/80, arm 1/2)
}

std::vector<double> DefaultLagTimes() { return {300.0, 600.0, 1200.0, 2400.0, 4800.0}; }

namespace {

// The lag of channel c over the log's rows (starts at steady state, y = x).
Channel Lagged(const Log& log, const Channel& c, double tau) {
  const std::size_t n = log.size();
  std::vector<double> y(n);
  double state = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < n; ++i) {
    const double dt = i > 0 ? std::max(log.t_s[i] - log.t_s[i - 1], 0.0) : 0.0;
    state = model::LagStep(state, c.values[i], dt, tau);
    y[i] = state;
  }
  return Channel{model::LagChannelName(c.name, tau), std::move(y)};
}

void Put(Log& log, std::vector<Channel>& out) {
  for (Channel& c : out) {
    auto it = std::find_if(log.derived.begin(), log.derived.end(), [&](const Channel& d) { return d.name == c.name; });
    if (it != log.derived.end()) *it = std::move(c);
    else log.derived.push_back(std::move(c));
  }
}

}  // namespace

int AddLagChannels(Log& log, const std::vector<double>& taus) {
  const std::size_t n = log.size();
  if (n < 2) return 0;
  const double duration = log.t_s.back() - log.t_s.front();
  std::vector<Channel> out;
  for (const Channel& c : log.extra) {
    const io::LevelCount lc = io::CountLevels(c.values, kMinLevels);
    if (lc.integer || lc.distinct < kMinLevels) continue;
    // A tau longer than the log: over it the lag is a ramp in time, which
    // the log cannot tell from a drift (t_s), nor tau from another.
    for (double tau : taus)
      if (tau > 0.0 && tau <= duration) out.push_back(Lagged(log, c, tau));
  }
  const int added = static_cast<int>(out.size());
  Put(log, out);
  return added;
}

int AddLagChannelsFor(Log& log, const std::vector<std::string>& names) {
  std::vector<Channel> out;
  for (const std::string& name : names) {
    std::string column;
    double tau = 0.0;
    if (!model::ParseLagChannel(name, &column, &tau)) continue;
    const auto it = std::find_if(log.extra.begin(), log.extra.end(), [&](const Channel& c) { return c.name == column; });
    if (it == log.extra.end() || it->values.size() != log.size()) continue;
    out.push_back(Lagged(log, *it, tau));
    out.back().name = name;  // as the file spells it
  }
  const int added = static_cast<int>(out.size());
  Put(log, out);
  return added;
}

}  // namespace libfit::prep

#include "libfit/io/channel_levels.hpp"

#include <set>

namespace libfit::io {

LevelCount CountLevels(const std::vector<double>& values, int cap) {
  LevelCount c;
  std::set<double> seen;
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    const bool integer = IsIntegerValue(v);
    c.integer = c.integer && integer;
    if (static_cast<int>(seen.size()) <= cap) seen.insert(integer ? std::round(v) : v);
    if (!c.integer && static_cast<int>(seen.size()) > cap) break;  // nothing left to learn
  }
  c.distinct = static_cast<int>(seen.size());
  return c;
}

}  // namespace libfit::io

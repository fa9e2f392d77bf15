#include "libfit/plot/labels.hpp"

#include <array>
#include <utility>

namespace libfit::plot {

std::string ChannelLabel(const std::string& channel) {
  std::string base = channel, derived;
  if (const auto colon = channel.find(':'); colon != std::string::npos) {
    base = channel.substr(0, colon);
    derived = channel.substr(colon + 1);
  }
  if (base == "t_s") base = "time_s";
  // Unit suffixes of log columns (docs/formats.md) and common extras.
  static const std::array<std::pair<const char*, const char*>, 9> kUnits = {{{"_mm", "mm"},
                                                                             {"_deg", "deg"},
                                                                             {"_s", "s"},
                                                                             {"_kg", "kg"},
                                                                             {"_degC", "degC"},
                                                                             {"_C", "degC"},
                                                                             {"_rad", "rad"},
                                                                             {"_um", "um"},
                                                                             {"_m", "m"}}};
  std::string quantity = base, unit;
  for (const auto& [suffix, u] : kUnits) {
    const std::string s = suffix;
    if (base.size() > s.size() && base.compare(base.size() - s.size(), s.size(), s) == 0) {
      quantity = base.substr(0, base.size() - s.size());
      unit = u;
      break;
    }
  }
  if (derived == "velocity") return quantity + " velocity (" + (unit.empty() ? "1" : unit) + "/s)";
  if (derived == "acceleration") return quantity + " acceleration (" + (unit.empty() ? "1" : unit) + "/s^2)";
  if (derived == "direction") return quantity + " direction of motion (-1, 0, +1)";
  if (!derived.empty()) return quantity + " " + derived + (unit.empty() ? "" : " (" + unit + ")");
  return unit.empty() ? quantity : quantity + " (" + unit + ")";
}

}  // namespace libfit::plot

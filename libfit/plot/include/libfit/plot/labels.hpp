// Axis labels from channel names: "x_mm" -> "x (mm)", "T_mm:velocity" -> "T velocity (mm/s)".
#pragma once

#include <string>

namespace libfit::plot {

std::string ChannelLabel(const std::string& channel);

}  // namespace libfit::plot

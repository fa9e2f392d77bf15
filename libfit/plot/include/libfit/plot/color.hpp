// Colours of the one plot look: a qualitative palette for series and
// perceptually uniform colour maps for surfaces.
#pragma once

#include <cstdint>

namespace libfit::plot {

struct Color {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Color&, const Color&) = default;
};

// Series colour i (cycles through 10 distinguishable colours, matplotlib's tab10).
Color PaletteColor(int i) noexcept;

enum class Colormap { kViridis, kInferno, kCividis };

// Colour of t in [0, 1] (clamped; NaN gives mid grey).
Color MapColor(Colormap map, double t) noexcept;

}  // namespace libfit::plot

// Axis ticks by the 1-2-5 rule and the linear data -> pixel map of an axis.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace libfit::plot {

struct Ticks {
  double step = 0.0;           // tick spacing: 1, 2 or 5 x 10^exponent (0 if the range is empty)
  int exponent = 0;            // decimal exponent of step
  std::vector<double> values;  // ticks inside [lo, hi], ascending, -0 normalised to 0
};

// Ticks at integer multiples of the finest 1-2-5 step that puts at most
// max_count ticks (clamped to >= 2) inside [lo, hi]. lo > hi are swapped;
// lo == hi gives the one tick lo; non-finite input gives no ticks.
Ticks NiceTicks(double lo, double hi, int max_count);

// A tick label with as many decimals as the step needs ("0.25", "-10", "1e-07").
std::string FormatTick(double value, const Ticks& ticks);

// [lo, hi] widened by pad (a fraction of the span) on both sides; an empty or
// degenerate range is widened to a visible one; non-finite gives [0, 1].
std::pair<double, double> PaddedLimits(double lo, double hi, double pad);

// p = p0 + (d - d0) (p1 - p0) / (d1 - d0); pixels may run backwards (y axis).
struct LinearMap {
  double d0 = 0.0, d1 = 1.0;  // data range
  double p0 = 0.0, p1 = 1.0;  // pixel range, figure coordinates
  double operator()(double d) const noexcept { return p0 + (d - d0) * (p1 - p0) / (d1 - d0); }
  double Inverse(double p) const noexcept { return d0 + (p - p0) * (d1 - d0) / (p1 - p0); }
};

}  // namespace libfit::plot

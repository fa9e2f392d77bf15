#include "libfit/plot/ticks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace libfit::plot {

namespace {

// m x 10^e computed so that decimal values come out as close as doubles allow
// (0.1 * 3 would give 0.30000000000000004; 3 / 10 gives 0.3).
double Scaled(double m, int e) {
  return e >= 0 ? m * std::pow(10.0, e) : m / std::pow(10.0, -e);
}

}  // namespace

Ticks NiceTicks(double lo, double hi, int max_count) {
  Ticks t;
  if (!std::isfinite(lo) || !std::isfinite(hi)) return t;
  if (lo > hi) std::swap(lo, hi);
  max_count = std::max(max_count, 2);
  const double span = hi - lo;
  if (!(span > 0.0)) {
    t.values = {lo == 0.0 ? 0.0 : lo};
    return t;
  }
  static constexpr double kMantissa[] = {1.0, 2.0, 5.0};
  // Start one decade below the step that spreads max_count ticks over the span.
  int e = static_cast<int>(std::floor(std::log10(span / max_count))) - 1;
  for (;; ++e) {
    for (double m : kMantissa) {
      const double step = Scaled(m, e);
      // Tolerance of 1e-9 step so that a limit on a tick counts as inside.
      const double kmin = std::ceil(lo / step - 1e-9);
      const double kmax = std::floor(hi / step + 1e-9);
      const double count = kmax - kmin + 1.0;
      if (count <= max_count) {
        t.step = step;
        t.exponent = e;
        for (double k = kmin; k <= kmax; k += 1.0) {
          double v = Scaled(k * m, e);
          if (v == 0.0) v = 0.0;  // no "-0"
          t.values.push_back(v);
        }
        return t;
      }
    }
  }
}

std::string FormatTick(double value, const Ticks& ticks) {
  char buf[64];
  if (value == 0.0) return "0";
  const double mag = std::fabs(value);
  if (ticks.exponent < -5 || ticks.exponent > 6 || mag >= 1e7) {
    // Scientific with the digits the step needs relative to the value.
    const int digits = std::clamp(static_cast<int>(std::floor(std::log10(mag))) - ticks.exponent + 1, 1, 6);
    std::snprintf(buf, sizeof buf, "%.*g", digits, value);
  } else {
    const int decimals = ticks.step > 0.0 ? std::max(0, -ticks.exponent) : 3;
    std::snprintf(buf, sizeof buf, "%.*f", decimals, value);
  }
  return buf;
}

std::pair<double, double> PaddedLimits(double lo, double hi, double pad) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) return {0.0, 1.0};
  if (lo > hi) std::swap(lo, hi);
  double span = hi - lo;
  if (!(span > 1e-12 * std::max(std::fabs(lo), std::fabs(hi)))) {
    // Degenerate: a constant series gets a range of 10 % of its value (or +-1).
    const double half = lo != 0.0 ? 0.1 * std::fabs(lo) : 1.0;
    return {lo - half, hi + half};
  }
  return {lo - pad * span, hi + pad * span};
}

}  // namespace libfit::plot

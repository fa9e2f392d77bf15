// States and sensors: whether a channel's values are integers (an arm, a
// fork, a mode, a counter) and how many distinct values it takes. The one
// definition used by grouping (a change of state splits a dwell), the lag
// channels (made for sensors only) and the diagnosis (levels() candidates).
#pragma once

#include <cmath>
#include <vector>

namespace libfit::io {

// |v - round(v)| at most this: a mean of integer samples summed in floating
// point (49 rows of 2 give 1.9999999999999998) is still the integer.
inline constexpr double kIntegerTolerance = 1e-6;

inline bool IsIntegerValue(double v) noexcept { return std::abs(v - std::round(v)) <= kIntegerTolerance; }

struct LevelCount {
  bool integer = true;  // every finite value is an integer (vacuously true without one)
  int distinct = 0;     // distinct finite values (integers rounded), counted up to cap + 1
};

// NaN and inf are skipped (a channel switched off).
LevelCount CountLevels(const std::vector<double>& values, int cap);

}  // namespace libfit::io

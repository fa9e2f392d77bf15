// The time base of a log: its sample period, the resolution of its time
// stamps and the step beyond which rows are missing (a gap).
//
// Loggers often round t_s (an 800 Hz tracker written to 1 ms has steps of 1
// and 2 ms; a 2 kHz one repeats every stamp). The period is therefore the
// mean step outside gaps (rounding errors cancel along a run), not the median
// step, and the gap threshold lies above the largest step a stamp's rounding
// or jitter can produce:
//   gap_s = max(gap_factor * period_s, period_s + 1.5 * jitter_s)
// with jitter_s the larger of one quantum (when the period is not a multiple
// of it) and the spread of the steps (0.1 % / 99.9 % quantiles).
#pragma once

#include <cstddef>
#include <vector>

namespace libfit::prep {

struct TimeBase {
  std::size_t steps = 0;         // rows - 1
  double period_s = 0.0;         // mean step outside gaps; 0 when t_s never advances
  double median_step_s = 0.0;    // median of the positive steps
  double quantum_s = 0.0;        // every step is a multiple of it (0: stamps not on a grid)
  double jitter_s = 0.0;         // largest deviation of a regular step from period_s
  double gap_s = 0.0;            // a step longer than this is a gap (rows missing)
  std::size_t gaps = 0;          // steps > gap_s
  std::size_t repeated = 0;      // steps of zero (rows sharing a stamp)
  std::size_t max_repeat = 1;    // most rows sharing one stamp
  // Rows per stamp the time base explains: ceil(quantum / period) when stamps
  // are coarser than the period, else 1. A longer run of one stamp is a clock
  // that stopped.
  std::size_t normal_repeat = 1;

  double rate_hz() const noexcept { return period_s > 0 ? 1.0 / period_s : 0.0; }
  bool IsGap(double step_s) const noexcept { return step_s > gap_s; }
};

// t_s non-decreasing (the reader guarantees it). gap_factor > 1.
TimeBase EstimateTimeBase(const std::vector<double>& t_s, double gap_factor = 1.5);

}  // namespace libfit::prep

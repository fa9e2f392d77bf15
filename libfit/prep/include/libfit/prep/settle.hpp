// Settle window from the data: how long the structure rings after a stop.
//
// For every dwell (from the last moving row of a motion to the next motion,
// one station) each measured row's 3-D distance d from the dwell's late mean
// (the mean of its last late_fraction) is taken against tau, the time since
// the stop. The distance is frame-free: the tracker frame's orientation is
// unknown. Per dwell and bin of tau the median of d^2 (gross outliers out),
// pooled over dwells (10 % trimmed mean), is fitted by
//   m(tau) = F + B exp(-2 alpha tau)
// F = 2.366 sigma^2 the noise floor (the median of chi-square with 3 degrees
// of freedom; sigma per axis), B the ringing's mean square at the stop,
// alpha = zeta omega its decay rate (1/s). The structure has settled when the
// ringing's rms is at most tolerance x sigma:
//   needed_s = ln(B / (tolerance^2 sigma^2)) / (2 alpha).
// Window chosen (SettleEstimate::basis):
//   "data"          needed_s > default_s: the window is needed_s;
//   "default"       needed_s <= default_s, not proven in every bin: default_s;
//   "data-shorter"  every bin from needed_s to default_s is within tolerance
//                   at 2 standard errors: max(needed_s, min_s);
//   "dwell-limited" dwells shorter than needed_s + hold_s (median): the
//                   window is max(default_s, median dwell - hold_s), and the
//                   ringing left at it is reported (a warning);
//   "too-few-dwells" fewer than min_dwells usable dwells: default_s.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "libfit/io/log.hpp"

namespace libfit::prep {

struct SettleOptions {
  double default_s = 1.5;       // the window unless the data need more or prove less is enough
  double min_s = 0.25;          // shortest window the data can prove
  // Settled: ringing rms <= tolerance x the per-axis noise sigma. Over 50
  // simulated calibrations (zeta 0.1) the mean dz error was 0.77 um with 1,
  // 0.94 um with 0.5 (a longer window, fewer samples), 0.91 um with a fixed 1.5 s.
  double tolerance = 1.0;
  double bin_s = 0.25;          // tau bins (widened to 2 sample periods for slow logs)
  double late_fraction = 0.3;   // the reference is the mean of a dwell's last 30 %
  double hold_s = 1.0;          // settled time a dwell needs after the window (averaging)
  int min_dwells = 10;          // usable dwells for an estimate

  bool IsValid(std::string* error) const;
};

struct RingdownBin {
  double tau_s = 0.0;    // bin centre, time since the stop
  double rms_mm = 0.0;   // sqrt of the pooled median d^2 (3-D distance from the late mean)
  std::size_t dwells = 0;
};

struct SettleEstimate {
  double window_s = 0.0;              // the settle window the classifier uses
  double default_s = 0.0;             // SettleOptions::default_s
  double needed_s = 0.0;              // ringing within tolerance after this (NaN: no estimate)
  bool extrapolated = false;          // needed_s beyond the dwells (from the fitted decay)
  double noise_mm = 0.0;              // sigma per axis, sqrt(F / 2.366)
  double ringing_at_stop_mm = 0.0;    // sqrt(B)
  double ringing_at_window_mm = 0.0;  // rms ringing left at window_s (fitted decay)
  double decay_per_s = 0.0;           // alpha
  double dwell_median_s = 0.0;        // median time from a stop to the next motion
  std::size_t dwells = 0;             // dwells used
  std::string basis;                  // see above, or "fixed" (not estimated)
  std::vector<RingdownBin> curve;
};

// moving[i]: an axis moves at row i; usable[i]: a measured row fit for the
// estimate (not a re-lock). Rows share moving/usable's indexing with log.
SettleEstimate EstimateSettle(const io::Log& log, const std::vector<char>& moving, const std::vector<char>& usable,
                              double period_s, const SettleOptions& options);

}  // namespace libfit::prep

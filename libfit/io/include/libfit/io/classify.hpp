// Sample selection (issue 3): every row of a log gets a SampleClass from the
// tracker status and the controller's axis channels. The fitter uses
// kSettled rows; the robust loss handles what remains.
//
// Precedence, first match wins:
//   kNoMeasurement  valid == 0 or X/Y/Z missing (Log::measured)
//   kRelock         the first relock_samples measured rows, and all within
//                   relock_s, after a beam break (a no-measurement row or a
//                   time step > gap_factor x the median step)
//   kDynamic        an axis moving (|velocity| above its threshold, central
//                   differences, derived.hpp) or within settle_s after the
//                   last moving row (the fork rings at 2-5 Hz for ~1 s)
//   kSettled        otherwise
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "libfit/io/log.hpp"

namespace libfit::io {

struct ClassifyOptions {
  double velocity_threshold_mm_s = 0.5;    // z_mm, x_mm, T_mm
  double velocity_threshold_deg_s = 0.02;  // theta_deg
  double settle_s = 1.5;                   // after motion stops
  int relock_samples = 3;                  // first N measured rows after a break
  double relock_s = 0.0;                   // and every row this long after it
  double gap_factor = 1.5;                 // time step > gap_factor x median = break

  bool IsValid(std::string* error) const;
};

struct ClassifySummary {
  std::size_t total = 0;
  std::size_t settled = 0, no_measurement = 0, dynamic = 0, relock = 0;
  std::size_t beam_breaks = 0;    // breaks followed by a re-lock
  std::size_t motion_segments = 0;  // runs of moving rows
  std::size_t count(SampleClass c) const noexcept;
};

// The options `deflect fit` and `check` classify a log with: the defaults,
// without the re-lock rule for a stop-and-measure point log (metadata
// tracker_sampling: points, merge.hpp): each point is its own measurement
// between rows without one, not a beam coming back.
ClassifyOptions ClassifyOptionsFor(const Log& log);

// One class per row of `log` (needs t_s, z_mm, theta_deg, x_mm; T_mm if
// has_T). Throws std::invalid_argument on invalid options or a log without
// the controller columns.
std::vector<SampleClass> ClassifySamples(const Log& log, const ClassifyOptions& options,
                                         ClassifySummary* summary = nullptr);

}  // namespace libfit::io

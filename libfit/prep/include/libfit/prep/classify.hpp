// Sample selection: every row of a log gets a SampleClass from the tracker
// status and the controller's axis channels. The fitter uses kSettled rows;
// the robust loss handles what remains.
//
// Precedence, first match wins:
//   kNoMeasurement  valid == 0 or X/Y/Z missing (Log::measured)
//   kRelock         the first relock_samples measured rows, and all within
//                   relock_s, after a beam break (a no-measurement row or a
//                   gap in t_s: a step beyond TimeBase::gap_s, time_base.hpp,
//                   which rounded or jittered stamps never reach)
//   kDynamic        an axis moving (|velocity| above its threshold, three-point
//                   differences over DifferenceSpan, derived.hpp), rows whose
//                   stamp stopped while an axis moved, or within the settle
//                   window after the last moving row (the fork rings)
//   kSettled        otherwise
//
// The settle window is settle_s, or with settle_from_data the ring-down
// estimate of settle.hpp (settle_s its default).
//
// A time column that cannot be seconds is refused (io::InputError, located at
// the t_s column): every t_s equal; a sample period above kMaxPeriod_s or
// below kMinPeriod_s; axes that travel but never reach kMinPeakSpeed_mm_s /
// kMinPeakSpeed_deg_s (t_s in ms). Warnings (ClassifySummary::warnings): axes
// faster than kMaxPeakSpeed_mm_s / kMaxPeakSpeed_deg_s, stamps coarser than
// kCoarseQuantum_s, stamps that stop while an axis moves, dwells shorter than
// the ring-down needs.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "libfit/prep/derived.hpp"
#include "libfit/io/log.hpp"
#include "libfit/prep/settle.hpp"
#include "libfit/prep/time_base.hpp"

namespace libfit::prep {

inline constexpr double kMaxPeriod_s = 10.0;          // slower: no sample in a dwell
inline constexpr double kMinPeriod_s = 1e-5;          // faster than 100 kHz: no tracker
// The fastest axis of a calibration run at 1 % of a glass robot's speed
// still moves 30 mm/s (x 3200 mm/s, theta 180 deg/s at 100 %); t_s in
// milliseconds makes it at most 3.2.
inline constexpr double kMinPeakSpeed_mm_s = 20.0;
inline constexpr double kMinPeakSpeed_deg_s = 2.0;
inline constexpr double kMaxPeakSpeed_mm_s = 20000.0;
inline constexpr double kMaxPeakSpeed_deg_s = 7200.0;
inline constexpr double kCoarseQuantum_s = 0.1;

struct ClassifyOptions {
  double velocity_threshold_mm_s = 0.5;    // z_mm, x_mm, T_mm
  double velocity_threshold_deg_s = 0.02;  // theta_deg
  double settle_s = 1.5;                   // after motion stops (the default when settle_from_data)
  bool settle_from_data = true;            // estimate the window from the ring-down (settle.hpp)
  SettleOptions settle;                    // its options (default_s is settle_s)
  int relock_samples = 3;                  // first N measured rows after a break
  double relock_s = 0.0;                   // and every row this long after it
  double gap_factor = 1.5;                 // a step > gap_factor x the period is a break (time_base.hpp)
  DerivedOptions derived;                  // difference span when the log has no velocity channels

  bool IsValid(std::string* error) const;
};

struct ClassifySummary {
  std::size_t total = 0;
  std::size_t settled = 0, no_measurement = 0, dynamic = 0, relock = 0;
  std::size_t beam_breaks = 0;      // breaks followed by a re-lock
  std::size_t time_gaps = 0;        // of them, gaps in t_s
  std::size_t motion_segments = 0;  // runs of moving rows
  std::size_t stalled_rows = 0;     // rows whose stamp stopped while an axis moved
  TimeBase time_base;
  double span_s = 0.0;              // difference span of the velocities
  SettleEstimate settle;            // window_s is the window used
  std::vector<std::string> warnings;  // "file[:line]: what was found"
  std::size_t count(io::SampleClass c) const noexcept;
};

// The options `deflect fit` and `check` classify a log with: the defaults,
// without the re-lock rule for a stop-and-measure point log (metadata
// tracker_sampling: points, merge.hpp): each point is its own measurement
// between rows without one, not a beam coming back.
ClassifyOptions ClassifyOptionsFor(const io::Log& log);

// One class per row of `log` (needs t_s, z_mm, theta_deg, x_mm; T_mm if
// has_T). Uses the log's `COLUMN:velocity` channels when AddDerivedChannels
// made them. Throws std::invalid_argument on invalid options or a log without
// the controller columns, io::InputError on a time column that is not seconds.
std::vector<io::SampleClass> ClassifySamples(const io::Log& log, const ClassifyOptions& options,
                                         ClassifySummary* summary = nullptr);

}  // namespace libfit::prep

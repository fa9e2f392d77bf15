// Merging a separate tracker log and controller log (docs/formats.md)
// whose clocks differ by an unknown constant offset:
//
//   t_controller = t_tracker + offset_s
//
// The offset is estimated from the motion both logs see: the tracker's
// reflector speed |dP/dt| against the controller's Cartesian speed (contract
// section 2 kinematics; r0, e fitted by least squares). Coarse: masked
// cross-correlation on a uniform grid (FFT), normalised by whole-signal
// energies so the full overlap wins over repetitions of the program. Fine:
// Pearson correlation of per-tracker-interval speeds at continuous offsets
// (controller positions cubic-Hermite interpolated), coarse-to-fine grids,
// parabolic peak. Uncertainty: block bootstrap over contiguous stretches of
// the log (re-estimating the peak).
//
// The tracker is then interpolated linearly onto the controller rows, only
// inside continuous measurement: both bracketing tracker samples measured,
// same station, step <= gap_factor x the tracker's median period. Other rows
// become missing measurements (valid = 0, X/Y/Z NaN), counted.
//
// Point mode (MergeOptions::points): a stop-and-measure tracker whose samples
// are seconds apart sees no motion to correlate, and interpolating between
// two stops would mix poses. Each measured point goes to the nearest
// controller row instead (within one controller period), and the offset comes
// from EstimatePointClockOffset: the offset that puts the most points inside
// the controller's rest intervals (all axes still), the middle of that
// feasible interval, its width / sqrt(12) as 1-sigma. The merged log says
// `tracker_sampling: points` (classify.hpp ClassifyOptionsFor).
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>

#include "libfit/io/log.hpp"

namespace libfit::prep {

struct MergeOptions {
  // Known offset (s): skips the estimate. NaN = estimate it.
  double offset_s = std::numeric_limits<double>::quiet_NaN();
  // Search range of the estimate (s); default: any offset with enough overlap.
  double offset_min_s = -std::numeric_limits<double>::infinity();
  double offset_max_s = std::numeric_limits<double>::infinity();
  // The two motion signals must overlap over this fraction of the shorter one.
  double min_overlap = 0.25;
  // Below this peak correlation the estimate is refused (InputError).
  double min_correlation = 0.5;
  // Coarse correlation grid step (s); 0 = the tracker's median period.
  double grid_dt_s = 0.0;
  // Tracker step > gap_factor x median period = gap (no interpolation across).
  double gap_factor = 1.5;
  // Nominal reflector offsets (mm) for the controller's Cartesian speed in
  // the coarse search; then fitted.
  double r0_mm = 0.0, e_mm = 0.0;
  // Block bootstrap of the offset uncertainty.
  int bootstrap_blocks = 20;
  int bootstrap_samples = 200;
  std::uint64_t seed = 1;
  // Point mode (see above): needs offset_s (EstimatePointClockOffset).
  bool points = false;

  bool IsValid(std::string* error) const;
};

struct MergeSummary {
  bool estimated = false;          // false: MergeOptions::offset_s was given
  double offset_s = 0.0;           // t_controller = t_tracker + offset_s
  double offset_sigma_s = 0.0;     // 1-sigma (bootstrap); 0 when given
  double correlation = 0.0;        // Pearson at the estimate
  // Coarse score of the best offset more than 1 s away / the peak's: near 1
  // means a repetitive program made the offset ambiguous (check it).
  double ambiguity = 0.0;
  // Reflector offsets used for the controller speed (fitted unless theta
  // hardly moves; then MergeOptions' nominal values).
  double r0_mm = 0.0, e_mm = 0.0;
  bool offsets_fitted = false;
  double tracker_period_s = 0.0;   // mean steps outside gaps (time_base.hpp)
  double controller_period_s = 0.0;
  std::size_t tracker_rows = 0, controller_rows = 0;
  std::size_t tracker_gaps = 0;    // gaps in continuous measurement
  std::size_t rows = 0;            // merged rows (= controller rows)
  std::size_t interpolated = 0;    // rows with a measurement
  std::size_t missing_gap = 0;     // inside the tracker's time span, in a gap
  std::size_t missing_outside = 0; // outside the tracker's time span
  // Point mode: points placed on a controller row (= interpolated), points no
  // row was near, points sharing a row with an earlier one (the first kept),
  // and from the estimate: points inside a rest interval at the offset.
  bool point_mode = false;
  std::size_t points = 0, points_unmatched = 0, points_duplicate = 0, points_at_rest = 0;
  std::string message;
};

// Estimates the clock offset only (fills the offset/correlation fields).
// Throws InputError when the logs share no usable motion.
double EstimateClockOffset(const io::Log& tracker, const io::Log& controller, const MergeOptions& options,
                           MergeSummary* summary = nullptr);

// Point mode: the clock offset that places the tracker's measured points in
// the controller's rest intervals (rows with every axis below the classifier's
// velocity thresholds, ClassifyOptions), searched over start_s +- window_s
// (start_s NaN: every offset keeping the points inside the controller's time
// span). Fills offset_s, offset_sigma_s, points, points_at_rest, message.
// Throws InputError when fewer than half the points fit, or without a start
// when several separate offsets fit equally well (give the offset or time origins).
double EstimatePointClockOffset(const io::Log& tracker, const io::Log& controller, double start_s, double window_s,
                                MergeSummary* summary = nullptr);

// One Log on the controller's rows and clock: controller columns, extras and
// line numbers, plus X/Y/Z, valid, station and the tracker's extra channels
// interpolated. Metadata of both (a conflict is an InputError; the tracker's
// time_origin is kept as tracker_time_origin) plus
// tracker_file, tracker_sha256, clock_offset_s, clock_offset_sigma_s.
// `tracker` is read with LogKind::kTracker, `controller` with kController.
io::Log MergeLogs(const io::Log& tracker, const io::Log& controller, const MergeOptions& options,
              MergeSummary* summary = nullptr);

}  // namespace libfit::prep

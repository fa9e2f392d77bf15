// Several tracker logs (one per station: contract tracker logs or the
// instrument's own exports, read by io::ReadTrackerInput) merged with one controller
// log, as `deflect fit --tracker A --tracker B --controller C` and
// `deflect check --tracker ...` do it.
//
// Stations: an export (or a tracker log without a station column) is
// station k, its index in the list; a log with a station column keeps it.
//
// Clock, per tracker (t_controller = t_tracker + offset_s):
//  - MergeOptions::offset_s given: that offset;
//  - both logs carry `# time_origin`: origin_tracker - origin_controller is
//    the start, refined by the merge's estimate within +- clock_window_s;
//  - otherwise the merge's estimate over every offset.
// A tracker whose median sample period exceeds point_period_s is a
// stop-and-measure point log: point mode of merge.hpp (its offset from the
// controller's rest intervals), never interpolated across stops.
//
// Rows: each merged log keeps the controller rows inside its tracker's time
// span; a row inside no span goes to the tracker nearest in time, so every
// controller row is in at least one log (exactly one unless spans overlap).
// With one tracker that is every row.
#pragma once

#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "libfit/io/log.hpp"
#include "libfit/prep/merge.hpp"

namespace libfit::prep {

struct StationMergeOptions {
  MergeOptions merge;              // offset_s given: used for every tracker
  double clock_window_s = 60.0;    // search half-width around the time-origin start
  // Tracker median period above this (s): a stop-and-measure point log. The
  // classifier's settle time: beyond it, interpolation would span a move.
  double point_period_s = 1.5;
  bool IsValid(std::string* error) const;
};

struct StationMergeSummary {
  std::string tracker_path;
  std::string offset_source;      // "given", "estimated", "time origins, refined", "rest intervals", ...
  double origin_offset_s = std::numeric_limits<double>::quiet_NaN();  // from the time origins (NaN: none)
  MergeSummary merge;
  std::size_t rows = 0;           // controller rows in this station's log
};

// One merged log per tracker (same order). Log::path: the controller's with
// one tracker, the tracker's with several. Throws InputError.
std::vector<io::Log> MergeStations(const std::vector<io::Log>& trackers, const io::Log& controller,
                               const StationMergeOptions& options, std::vector<StationMergeSummary>* summaries = nullptr);

}  // namespace libfit::prep

// Lagged copies of a log's sensor channels (model/lag.hpp): the structure
// follows a temperature through a first-order lag of tens of minutes, so the
// sensor reading itself is not what the sag depends on. Each continuous extra
// channel (not an axis, not integer-valued, at least kMinLevels distinct
// values) gets "COLUMN:lag<tau>s" for every tau up to the log's duration
// (beyond, the lag is a ramp in time the log cannot tell from a drift); the
// diagnosis chooses tau by hold-out, and the runtime runs the same filter on
// the controller's own sensor.
#pragma once

#include <string>
#include <vector>

#include "libfit/io/log.hpp"

namespace libfit::prep {

// Time constants offered by default, s: 5 min to 80 min.
std::vector<double> DefaultLagTimes();

// Adds (or recomputes) the lag channels into log.derived. Returns how many.
int AddLagChannels(io::Log& log, const std::vector<double>& taus_s);

// The lagged channels among names ("COLUMN:lag<tau>s", e.g. a compensation
// file's inputs) whose COLUMN the log has, whatever the log's duration (a
// check log may be shorter than the calibration). Returns how many.
int AddLagChannelsFor(io::Log& log, const std::vector<std::string>& names);

}  // namespace libfit::prep

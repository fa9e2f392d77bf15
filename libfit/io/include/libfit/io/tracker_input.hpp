// A tracker log as `deflect fit --tracker` and `check --tracker` take it:
// an instrument export (tracker_export.hpp, recognised from its header) or a
// contract tracker log (reader.hpp, LogKind::kTracker).
#pragma once

#include <string>

#include "libfit/io/log.hpp"

namespace libfit::io {

// Reads a tracker log; station = index unless the log has a station column
// (an export never has one). Throws InputError.
Log ReadTrackerInput(const std::string& path, int index);

}  // namespace libfit::io

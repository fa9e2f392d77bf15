// The one CSV writer of measurement logs (docs/formats.md): combined logs,
// and the separate tracker / controller logs of a field campaign whose clocks
// differ by a constant offset.
//
// Metadata (Log::metadata) is written as `# key: value` lines, then the header,
// then one row per sample. Missing measurements (valid == 0 or a NaN X/Y/Z)
// are written as empty X/Y/Z cells. Numbers are formatted with std::to_chars
// in fixed notation, so the bytes are identical on every platform.
#pragma once

#include <ostream>
#include <string>

#include "libfit/io/log.hpp"

namespace libfit::io {

struct WriteOptions {
  int time_decimals = 4;   // t_s: 0.1 ms
  int axis_decimals = 4;   // z_mm, theta_deg, x_mm, T_mm, comp_mm
  int xyz_decimals = 4;    // X_mm, Y_mm, Z_mm: 0.1 um
  int extra_decimals = 4;  // extra channels
  // WriteTrackerLog: also the extra channels (an imported export's u_mm,
  // air_temp_C, ...; a simulated combined log's extras are the controller's).
  bool tracker_channels = false;
  // Optional columns: written when the Log says it has them (has_T, ...).
  // Derived channels (Log::derived) are never written: readers derive them.
  bool IsValid(std::string* error) const;
};

// Combined log: t_s, z_mm, theta_deg, x_mm, [T_mm], X_mm, Y_mm, Z_mm,
// [station], [valid], [comp_mm], extra channels in order.
// Throws std::invalid_argument when a column's length differs from t_s.
void WriteLog(std::ostream& out, const Log& log, const WriteOptions& options = {});

// Tracker log: t_s (+ clock_offset_s), X_mm, Y_mm, Z_mm, [valid], [station]
// [, extra channels with WriteOptions::tracker_channels].
void WriteTrackerLog(std::ostream& out, const Log& log, double clock_offset_s,
                     const WriteOptions& options = {});

// Controller log: t_s (+ clock_offset_s), z_mm, theta_deg, x_mm, [T_mm],
// [comp_mm], extra channels.
void WriteControllerLog(std::ostream& out, const Log& log, double clock_offset_s,
                        const WriteOptions& options = {});

// File variants: written atomically (OutputSet); throw InputError on I/O failure.
void WriteLogFile(const std::string& path, const Log& log, const WriteOptions& options = {});
void WriteTrackerLogFile(const std::string& path, const Log& log, double clock_offset_s,
                         const WriteOptions& options = {});
void WriteControllerLogFile(const std::string& path, const Log& log, double clock_offset_s,
                            const WriteOptions& options = {});

}  // namespace libfit::io

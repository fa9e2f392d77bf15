// A laser tracker's own export files, read as a tracker log (t_s, X_mm,
// Y_mm, Z_mm, valid, extra channels; docs/formats.md) so that
// `deflect import`, `fit --tracker` and `check --tracker` take them as the
// instrument wrote them. Format and encoding are recognised from the text.
//
// Text: UTF-8 (with or without BOM) or, when the bytes are not UTF-8,
// Windows-1252; LF or CRLF; ',' separated (';' with decimal commas accepted).
// Error columns count characters of the decoded text (for Windows-1252 one
// per byte).
//
// kLeica (Leica tracker software CSV): header cells `Name  [unit]`.
//   X, Y, Z [mm|m|in|um]          -> X_mm, Y_mm, Z_mm (converted to mm)
//   U(95) [len], U(95) X|Y|Z      -> u_mm, u_X_mm, u_Y_mm, u_Z_mm: standard
//                                    uncertainty = U(95) / 2 (k = 2); a value
//                                    printed as 0 is taken as half its last
//                                    digit (it was rounded)
//   Tilt [deg|rad]                -> tilt_deg
//   Q0..Q3                        -> probe_q0..probe_q3 (6-DoF probe quaternion)
//   Image RMS [um|mm]             -> image_rms_um
//   Temperature [C|F], Pressure [mbar|hPa], Humidity [%]
//                                 -> air_temp_C, air_pressure_hPa, air_humidity_pct
//   Target (text)                 -> metadata target; a channel target_id
//                                    (0, 1, ... in order of appearance) when it changes
//   Time Stamp                    -> t_s, seconds from the first row; metadata
//                                    time_origin (ISO 8601, the instrument's local time)
//   OTG Applied (TRUE/FALSE)      -> metadata oriented_to_gravity: true|false
//                                    (the tracker frame's Z is up, against gravity)
//   Delete                        -> ignored when empty (a non-empty cell is refused)
//   other numeric columns         -> channels named <name>_<unit>
// kPoints (a point list as measurement software such as Spatial Analyzer
//   writes it): `name,X,Y,Z[,time]`, with or without a header (header units
//   as `X [mm]`, `X (m)` or `X_mm`; without them mm). time: seconds or a
//   stamp. Point names go to metadata point_names. Without a time column t_s
//   is the point index and metadata time is "none": such a list cannot be
//   placed on a controller's clock (the merge refuses it).
//
// Every defect is an InputError with file, line and column. Nothing is
// dropped silently: the summary lists what each source column became.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "libfit/io/log.hpp"

namespace libfit::io {

enum class ExportFormat { kAuto, kLeica, kPoints };
const char* ToString(ExportFormat f) noexcept;
// "auto", "leica", "points".
bool ExportFormatFromString(std::string_view s, ExportFormat* out) noexcept;

struct ExportOptions {
  ExportFormat format = ExportFormat::kAuto;  // kAuto: recognise from the header
};

struct ExportSummary {
  ExportFormat format = ExportFormat::kAuto;  // the one read
  std::string encoding;                       // "utf-8", "utf-8 (BOM)", "windows-1252"
  bool crlf = false;
  char separator = ',';
  std::size_t rows = 0;
  std::size_t missing_measurements = 0;       // rows with an empty X/Y/Z (valid = 0)
  // What each source column became: "X  [mm] -> X_mm", "Delete -> ignored (empty)".
  std::vector<std::string> columns;
};

// The format of an export's bytes from its first non-blank line: kLeica
// (bracketed units after two blanks, `X  [mm]`, or a Leica column such as
// `Time Stamp`, `U(95)`, `OTG Applied`), kPoints (X, Y, Z columns, or no
// header: text then three numbers), or kAuto when it is neither; a header
// with `t_s` is a contract log (kAuto).
ExportFormat DetectExportFormat(std::string_view bytes);

// Parses an export into a tracker log (Log::path = name, sha256 of the
// bytes, station 0 / has_station false: the caller numbers stations).
// Throws InputError.
Log ParseTrackerExport(std::string_view bytes, const std::string& name, const ExportOptions& options,
                       ExportSummary* summary = nullptr);
// Reads the file first (InputError when it cannot).
Log ReadTrackerExport(const std::string& path, const ExportOptions& options, ExportSummary* summary = nullptr);

}  // namespace libfit::io

// Strict, streaming reader of measurement logs (docs/formats.md).
//
// Columns are found by header name in any order; `#` comments, `# key: value`
// metadata, blank lines, CRLF and a UTF-8 BOM are accepted. Empty or `nan`
// X/Y/Z cells are missing measurements (NaN); every other cell must be a
// finite number (station a non-negative integer, valid 0 or 1). Columns of
// the other log kind (e.g. z_mm in a tracker log) are extra channels. Every
// defect is an InputError naming file, line and column (1-based; column
// counts UTF-8 characters, the BOM excluded). Nothing is skipped silently:
// what is dropped on purpose is counted in ReadSummary. Valid = 0 rows get
// NaN X/Y/Z; a row with any X/Y/Z cell missing gets all three NaN.
//
// The file is mmap'ed (or read in large blocks when it cannot be, e.g. a
// pipe) and parsed in place; only the parsed columns are kept in memory.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "libfit/io/log.hpp"

namespace libfit::io {

// Which columns are required (docs/formats.md).
enum class LogKind {
  kCombined,    // t_s, z_mm, theta_deg, x_mm, X_mm, Y_mm, Z_mm
  kTracker,     // t_s, X_mm, Y_mm, Z_mm [, valid] [, station]; axis vectors stay empty
  kController,  // t_s, z_mm, theta_deg, x_mm [, T_mm] [, ...]; X/Y/Z, valid, station stay empty
};
const char* ToString(LogKind k) noexcept;

inline constexpr std::size_t kMaxLineBytes = std::size_t{16} << 20;

struct ReadOptions {
  LogKind kind = LogKind::kCombined;
  // SHA-256 of the source bytes into Log::sha256 (provenance).
  bool compute_sha256 = true;
  // Block size of the read() fallback when the file cannot be mmap'ed.
  std::size_t block_bytes = std::size_t{1} << 22;
  // A longer line is an error (what is read stays bounded: /dev/zero, a
  // sparse file, a binary file). Default 16 MiB: a header of 10^6 columns.
  std::size_t max_line_bytes = kMaxLineBytes;

  bool IsValid(std::string* error) const;
};

// Counts of everything the reader saw; what is dropped on purpose is here.
struct ReadSummary {
  std::size_t bytes = 0;
  std::size_t lines = 0;                 // physical lines
  std::size_t rows = 0;                  // data rows (== Log::size())
  std::size_t comment_lines = 0;         // including metadata lines
  std::size_t metadata_lines = 0;        // `# key: value`
  std::size_t blank_lines = 0;
  std::size_t missing_measurements = 0;  // rows with no measurement (either reason below)
  std::size_t invalid_rows = 0;          // valid == 0 (X/Y/Z set to NaN)
  std::size_t empty_xyz_rows = 0;        // valid != 0 but an X/Y/Z cell empty or nan
  bool bom = false;
  bool crlf = false;                     // at least one CRLF line ending
};

// Reads a log file. Throws InputError on any defect (and on I/O failure).
Log ReadLog(const std::string& path, const ReadOptions& options, ReadSummary* summary = nullptr);

// Parses a log held in memory; `name` is used in error messages and Log::path.
Log ParseLog(std::string_view bytes, const std::string& name, const ReadOptions& options,
             ReadSummary* summary = nullptr);

}  // namespace libfit::io

// The compensation file (schema "deflect-comp/1"): what the field engineer
// hands to the robot controller. The schema types and the loader
// (LoadCompFile, used by the runtime Compensator and the CLI) live here; the
// one writer is offline (libfit/export/comp_file_writer.hpp
// SerializeCompFile, used by the fitter; the CLI writes its text with its
// other outputs, atomically). Layout and rules: docs/comp_file.md.
//
// The file is the pretty canonical JSON of json.hpp (WriteJson kPretty) and
// carries "checksum_sha256": the SHA-256 of the compact canonical JSON
// (WriteJson kCompact) of the document without that member. The loader
// rejects a file whose bytes differ from the canonical layout of its own
// content, so every edit, truncation or byte flip is caught.
#pragma once

#include <cstddef>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "libfit/model/model.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/runtime/json.hpp"

namespace libfit::runtime {

inline constexpr std::string_view kCompFormat = "deflect-comp/1";

// Invertibility margin: over the envelope, dz'/dz_r = 1 + d(dz)/dz must stay
// >= kMinZSlope (checked on a grid of kMonotoneGridZ points in z, with a
// bound on the dip between grid points from the grid's second differences).
// Below it a 1 um error in z' would become > 10 um in z_r.
inline constexpr double kMinZSlope = 0.1;
inline constexpr int kMonotoneGridZ = 129;

// Range of one channel seen in the fit, in the channel's unit (its name ends
// in the unit: z_mm, theta_deg, payload_kg). theta_deg: a range spanning
// >= 360 deg means every angle; otherwise angles are compared modulo 360.
struct ChannelRange {
  std::string name;
  double min = 0.0;
  double max = 0.0;
};

struct InputFile {
  std::string path;    // as given to the fitter
  std::string sha256;  // lower-case hex of the file's bytes (Sha256File)
  long rows = 0;       // data rows read
};

struct Provenance {
  std::string robot_id;                          // "" if the logs do not say
  std::string created_utc;                       // ISO 8601, e.g. "2026-12-13T09:00:00Z"
  std::string toolkit_version;                   // e.g. "deflect 0.1.0"
  std::vector<InputFile> inputs;                 // logs the fit used
  std::map<std::string, std::string> metadata;   // log "# key: value" lines (dates, operator, ...)
  Json fit_summary = Json::Object();             // free key/value summary (rms_mm, terms, ...)
};

// The paper's 12-value table (paper Eq. 5-8): least-squares projection of the
// model onto PaperModel(x_max_mm, z_max_mm, delta) over a grid filling the
// envelope (channels at their envelope grid too). rms/max_abs: the projection
// error over that grid, mm.
struct LegacyTable {
  model::Deltas delta_mm{};
  double projection_rms_mm = 0.0;
  double projection_max_abs_mm = 0.0;
  long grid_points = 0;
};

struct CompFile {
  // The fitted model. Only blocks with compensable == true are written, with
  // only the variables they use (z_mm, x_mm, theta_deg always first); a
  // loaded file's model.variables() are the inputs the controller supplies.
  model::Model model;
  double x_max_mm = 0.0;  // strokes of the normalisation (docs/formats.md)
  double z_max_mm = 0.0;
  // Every channel seen in the fit; must cover each model variable.
  std::vector<ChannelRange> envelope;
  Provenance provenance;
  // Output only: SerializeCompFile computes it from model + envelope
  // (libfit/export ProjectToPaper); LoadCompFile fills it from the file.
  LegacyTable legacy;
};

// What the file stores of a model: only blocks with compensable == true,
// only the variables they use (z_mm, x_mm, theta_deg always first).
model::Model PruneModel(const model::Model& in);

// Configuration-time validation of the content (finite numbers, min <= max,
// envelope covers the model's variables, strokes > 0, z' = z_r + dz strictly
// increasing in z_r over the envelope). Returns false with a message. The
// writer refuses what it refuses.
bool ValidateCompFile(const CompFile& file, std::string* error);

// The member holding the checksum, and the checksum of a document without
// it: lower-case hex SHA-256 of its compact canonical JSON.
inline constexpr const char* kCompChecksumKey = "checksum_sha256";
std::string CompFileChecksum(const Json& root_without_checksum);

enum class LoadStatus : int {
  kOk = 0,
  kIoError = 1,           // file cannot be read
  kParseError = 2,        // not strict JSON (truncated, bad byte, ...)
  kUnknownFormat = 3,     // "format" missing or not kCompFormat
  kNotCanonical = 4,      // bytes differ from the canonical layout (edited)
  kChecksumMismatch = 5,
  kMissingKey = 6,
  kWrongType = 7,
  kInvalidValue = 8,      // bad range, basis parameter, count, unknown name
  kNonMonotonic = 9,      // z' not strictly increasing in z_r in the envelope
};
const char* ToString(LoadStatus status) noexcept;

struct LoadError {
  LoadStatus status = LoadStatus::kOk;
  long line = 0;     // 1-based; 0 = whole file
  long column = 0;   // 1-based byte column; 0 = whole file
  std::string message;
  std::string file;  // set by LoadCompFilePath
  // "file:line:column: message" (empty parts omitted).
  std::string Format() const;
};

// Parses and validates a file's text. On failure returns the status, leaves
// *out unspecified and fills *error. Never throws (std::bad_alloc included).
LoadStatus LoadCompFile(std::string_view text, CompFile* out, LoadError* error);
LoadStatus LoadCompFile(std::string_view text, CompFile* out, std::string* error);
// Larger files are refused (kIoError) before they are parsed.
inline constexpr std::size_t kMaxCompFileBytes = std::size_t{64} << 20;

// Reads path first (a directory, or more than kMaxCompFileBytes, is
// kIoError) and sets error->file.
LoadStatus LoadCompFilePath(const std::string& path, CompFile* out, LoadError* error);

}  // namespace libfit::runtime

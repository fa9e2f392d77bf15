// A measurement log in memory (docs/formats.md): parsed columns, one
// entry per data row, plus metadata and provenance. Produced by the reader
// (reader.hpp) and by the simulator; consumed by the fitter and `check`.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace libfit::io {

// A named numeric column: an extra channel or a derived one
// ("x_mm:velocity", "x_mm:acceleration", "x_mm:direction").
struct Channel {
  std::string name;
  std::vector<double> values;
};

// Sample classes: the fitter uses kSettled.
enum class SampleClass : std::uint8_t {
  kSettled = 0,
  kNoMeasurement = 1,  // valid == 0 or X/Y/Z empty/nan
  kDynamic = 2,        // an axis moving, or within the settle time after motion
  kRelock = 3,         // first samples after a beam break
};
const char* ToString(SampleClass c) noexcept;

// Channel and metadata names with a meaning beyond "an extra channel".
// Per-sample standard uncertainty of the measured point (mm), per axis of the
// tracker frame, or of the 3-D point (u_mm, taken as u / sqrt(3) per axis):
// the fit weights dwell groups with it (problem.hpp).
inline constexpr const char* kUncertaintyChannel = "u_mm";
inline constexpr const char* kAxisUncertaintyChannels[3] = {"u_X_mm", "u_Y_mm", "u_Z_mm"};
// Absolute time of t_s = 0 (ISO 8601, time_stamp.hpp); a tracker log's and a
// controller log's give the merge its starting clock offset.
inline constexpr const char* kTimeOriginKey = "time_origin";
// "true": the tracker frame's Z axis points up, against gravity (a leveled
// station; the fit gives its rotation a level prior).
inline constexpr const char* kLeveledKey = "oriented_to_gravity";

struct Log {
  std::string path;                              // source file ("" if synthetic)
  std::string sha256;                            // of the source bytes (provenance)
  std::map<std::string, std::string> metadata;   // "# key: value" comments
  std::map<std::string, long> metadata_line;     // 1-based source line of each metadata key (0: synthetic)
  std::vector<std::string> header;               // column names in file order

  // Per row. Optional columns are filled with their defaults when absent.
  std::vector<double> t_s, z_mm, theta_deg, x_mm, T_mm;
  std::vector<double> X_mm, Y_mm, Z_mm;          // NaN where no measurement
  std::vector<int> station;                      // default 0
  std::vector<std::uint8_t> valid;               // default 1
  std::vector<double> comp_mm;                   // default 0
  std::vector<Channel> extra;                    // other numeric columns, file order
  std::vector<Channel> derived;                  // "COLUMN:velocity" etc. (derived.hpp)
  std::vector<long> line;                        // 1-based source line of each row

  bool has_T = false, has_station = false, has_valid = false, has_comp = false;

  std::size_t size() const noexcept { return t_s.size(); }
  // A column by name: required/optional/extra/derived; null if absent or not
  // filled (e.g. z_mm of a tracker-only log). `station` and `valid` are not
  // double columns: use the fields.
  const std::vector<double>* Find(const std::string& name) const noexcept;
  // Row i carries a tracker measurement: valid and X/Y/Z finite.
  bool measured(std::size_t i) const noexcept;
};

}  // namespace libfit::io

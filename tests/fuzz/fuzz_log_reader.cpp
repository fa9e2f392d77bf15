// libFuzzer target: the measurement-log reader (libfit::io::ParseLog, contract
// section 1) on arbitrary bytes, as each log kind. Any outcome but a parsed
// Log or an InputError (a crash, a sanitizer report, another exception) is a
// bug. A parsed log must be self-consistent (one value per row per column).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

#include "libfit/io/error.hpp"
#include "libfit/io/reader.hpp"

namespace {

void Check(bool ok) {
  if (!ok) std::abort();
}

void ParseAs(std::string_view bytes, libfit::io::LogKind kind) {
  libfit::io::ReadOptions options;
  options.kind = kind;
  options.compute_sha256 = kind == libfit::io::LogKind::kCombined;
  libfit::io::ReadSummary summary;
  try {
    const libfit::io::Log log = libfit::io::ParseLog(bytes, "fuzz.csv", options, &summary);
    Check(summary.rows == log.size());
    Check(summary.bytes == bytes.size());
    Check(log.line.size() == log.size());
    for (std::size_t i = 0; i < log.size(); ++i) {
      Check(std::isfinite(log.t_s[i]));  // contract: t_s finite, non-decreasing
      Check(i == 0 || log.t_s[i] >= log.t_s[i - 1]);
    }
  } catch (const libfit::io::InputError& e) {
    Check(e.file() == "fuzz.csv");
    Check(e.line() >= 0 && e.column() >= 0);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  ParseAs(bytes, libfit::io::LogKind::kCombined);
  ParseAs(bytes, libfit::io::LogKind::kTracker);
  ParseAs(bytes, libfit::io::LogKind::kController);
  return 0;
}

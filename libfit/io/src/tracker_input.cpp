#include "libfit/io/tracker_input.hpp"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>

#include "libfit/io/error.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/io/tracker_export.hpp"

namespace libfit::io {
namespace {

// The first bytes of a file (format recognition needs the header only).
std::string Head(const std::string& path, std::size_t bytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, 0, std::string("cannot open: ") + std::strerror(errno));
  std::string s(bytes, '\0');
  in.read(s.data(), static_cast<std::streamsize>(bytes));
  s.resize(static_cast<std::size_t>(in.gcount()));
  return s;
}

}  // namespace

Log ReadTrackerInput(const std::string& path, int index) {
  Log log;
  if (DetectExportFormat(Head(path, std::size_t{1} << 16)) != ExportFormat::kAuto) {
    log = ReadTrackerExport(path, ExportOptions{});
  } else {
    ReadOptions ro;
    ro.kind = LogKind::kTracker;
    log = ReadLog(path, ro);
    if (log.has_station) return log;
  }
  log.station.assign(log.size(), index);
  log.has_station = true;
  if (std::find(log.header.begin(), log.header.end(), "station") == log.header.end()) log.header.emplace_back("station");
  return log;
}

}  // namespace libfit::io

#include "libfit/io/log_consistency.hpp"

#include <charconv>
#include <fstream>
#include <map>

#include "libfit/io/error.hpp"

namespace libfit::io {
namespace {

// Line and column of the value of `# key:` in the file's comment lines (0, 0
// when it is not there, e.g. the key came from a merged tracker log).
std::pair<long, long> MetadataLocation(const std::string& path, const std::string& key) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  for (long n = 1; n <= 10000 && std::getline(in, line); ++n) {
    std::size_t p = line.find_first_not_of(" \t");
    if (p == std::string::npos) continue;
    if (line[p] != '#') break;  // the header: no more metadata
    p = line.find_first_not_of(" \t", p + 1);
    if (p == std::string::npos || line.compare(p, key.size(), key) != 0) continue;
    std::size_t q = line.find_first_not_of(" \t", p + key.size());
    if (q == std::string::npos || line[q] != ':') continue;
    q = line.find_first_not_of(" \t", q + 1);
    return {n, static_cast<long>((q == std::string::npos ? line.size() : q) + 1)};
  }
  return {0, 0};
}

bool SameValue(const std::string& key, const std::string& a, const std::string& b) {
  if (a == b) return true;
  if (key != "x_max_mm" && key != "z_max_mm") return false;
  double x = 0, y = 0;
  auto ra = std::from_chars(a.data(), a.data() + a.size(), x);
  auto rb = std::from_chars(b.data(), b.data() + b.size(), y);
  return ra.ec == std::errc() && rb.ec == std::errc() && x == y;
}

[[noreturn]] void Contradiction(const Log& later, const std::string& key, const std::string& value,
                                const std::string& other_path, const std::string& other_value, const std::string& why) {
  const auto [line, col] = MetadataLocation(later.path, key);
  throw InputError(later.path, line, col,
                   key + " '" + value + "' contradicts " + key + " '" + other_value + "' of " + other_path + ": " + why);
}

}  // namespace

void CheckSameRobot(const std::vector<const Log*>& logs) {
  std::map<std::string, const Log*> first;  // key -> first log stating it
  for (const Log* log : logs)
    for (const char* key : {"robot_id", "x_max_mm", "z_max_mm"}) {
      auto it = log->metadata.find(key);
      if (it == log->metadata.end()) continue;
      auto f = first.find(key);
      if (f == first.end()) {
        first.emplace(key, log);
        continue;
      }
      const std::string& other = f->second->metadata.at(key);
      if (!SameValue(key, it->second, other))
        Contradiction(*log, key, it->second, f->second->path, other,
                      std::string(key) == "robot_id" ? "the logs of one fit must come from one robot"
                                                     : "the logs of one fit must have the same strokes");
    }
}

void CheckLogRobot(const Log& log, const std::string& robot_id, const std::string& comp_path) {
  auto it = log.metadata.find("robot_id");
  if (robot_id.empty() || it == log.metadata.end() || it->second == robot_id) return;
  Contradiction(log, "robot_id", it->second, comp_path, robot_id, "a log of another robot than the compensation's");
}

}  // namespace libfit::io

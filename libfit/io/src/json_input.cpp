#include "libfit/io/json_input.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "libfit/io/error.hpp"

namespace libfit::io {

std::string ReadJsonInput(const std::string& path, const char* what) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, 0, 0, std::string("cannot open ") + what + ": " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  std::string text;
  constexpr std::size_t kChunk = 1 << 16;
  for (;;) {
    const std::size_t have = text.size();
    if (have > kMaxJsonInputBytes)
      throw InputError(path, 0, 0, std::string("larger than ") + std::to_string(kMaxJsonInputBytes >> 20) +
                                       " MiB: not a " + what);
    text.resize(have + kChunk);
    const ssize_t got = ::read(fd, text.data() + have, kChunk);
    if (got < 0) {
      text.resize(have);
      if (errno == EINTR) continue;
      if (errno == EISDIR) throw InputError(path, 0, 0, std::string("is a directory, not a ") + what);
      throw InputError(path, 0, 0, std::string("read error: ") + std::strerror(errno));
    }
    text.resize(have + static_cast<std::size_t>(got));
    if (got == 0) return text;
  }
}

nlohmann::json ParseJsonLocated(const std::string& text, const std::string& file, const JsonLocator& loc) {
  using nlohmann::json;
  loc.CheckDepth(file);  // before anything can recurse on it
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    long line = 0, col = 0;
    loc.LineColumn(std::min<std::size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size()), &line, &col);
    const std::string what = e.what();
    const auto k = what.find("parse error");
    throw InputError(file, line, col, "invalid JSON: " + (k == std::string::npos ? what : what.substr(k)));
  } catch (const json::exception& e) {  // out_of_range 406: a number beyond double range; no position
    long line = 0, col = 0;
    loc.LineColumn(loc.FindOverflowingNumber(), &line, &col);
    throw InputError(file, line, col, std::string("invalid JSON: ") + e.what());
  }
  std::string key;
  std::size_t first = 0;
  const std::size_t dup = loc.FindDuplicateKey(&key, &first);
  if (dup != std::string::npos) {
    long line = 0, col = 0, first_line = 0, first_col = 0;
    loc.LineColumn(dup, &line, &col);
    loc.LineColumn(first, &first_line, &first_col);
    throw InputError(file, line, col,
                     "duplicate key \"" + key + "\" (first at line " + std::to_string(first_line) +
                         "): keys must be unique in an object, the last would silently win");
  }
  return j;
}

}  // namespace libfit::io

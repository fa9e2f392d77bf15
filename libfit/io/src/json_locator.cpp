// JSON source positions, for the located errors of the nlohmann-based readers.
#include "libfit/io/json_locator.hpp"

#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fmt/format.h>

#include <nlohmann/json.hpp>
#include <unordered_map>
#include <vector>

#include "libfit/io/error.hpp"
#include "libfit/runtime/json.hpp"

namespace libfit::io {

JsonPath SplitJsonPointer(const std::string& pointer) {
  JsonPath path;
  std::size_t i = pointer.empty() || pointer[0] != '/' ? 0 : 1;
  if (i >= pointer.size()) return path;
  std::string key;
  for (; i <= pointer.size(); ++i) {
    if (i == pointer.size() || pointer[i] == '/') {
      path.push_back(key);
      key.clear();
    } else if (pointer[i] == '~' && i + 1 < pointer.size() && (pointer[i + 1] == '0' || pointer[i + 1] == '1')) {
      key += pointer[++i] == '0' ? '~' : '/';
    } else {
      key += pointer[i];
    }
  }
  return path;
}

void JsonLocator::CheckDepth(const std::string& file) const {
  int depth = 0;
  bool in_string = false;
  for (std::size_t i = 0; i < t_.size(); ++i) {
    const char c = t_[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxDepth) {
        long line = 0, col = 0;
        LineColumn(i, &line, &col);
        throw InputError(file, line, col, fmt::format("JSON nested deeper than {} levels", kMaxDepth));
      }
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
}

std::size_t JsonLocator::Find(const JsonPath& path) const {
  std::size_t i = 0, found = std::string::npos;
  Ws(i);
  Scan(i, path, 0, &found);
  return found;
}

std::size_t JsonLocator::FindNearest(JsonPath path) const {
  for (;;) {
    const std::size_t off = Find(path);
    if (off != std::string::npos || path.empty()) return off;
    path.pop_back();
  }
}

void JsonLocator::LineColumn(std::size_t offset, long* line, long* col) const {
  if (offset == std::string::npos) {
    *line = *col = 0;
    return;
  }
  runtime::LineColumn(t_, offset, line, col);
}

void JsonLocator::Ws(std::size_t& i) const {
  while (i < t_.size() && (t_[i] == ' ' || t_[i] == '\t' || t_[i] == '\n' || t_[i] == '\r')) ++i;
}

std::size_t JsonLocator::FindOverflowingNumber() const {
  std::size_t i = 0;
  while (i < t_.size()) {
    const char c = t_[i];
    if (c == '"') {
      SkipString(i, nullptr);
      continue;
    }
    if (c == '-' || (c >= '0' && c <= '9')) {
      const std::size_t start = i;
      while (i < t_.size() && (std::isdigit(static_cast<unsigned char>(t_[i])) || t_[i] == '-' || t_[i] == '+' ||
                               t_[i] == '.' || t_[i] == 'e' || t_[i] == 'E'))
        ++i;
      const std::string token = t_.substr(start, i - start);
      const double v = std::strtod(token.c_str(), nullptr);
      if (!std::isfinite(v)) return start;
      continue;
    }
    ++i;
  }
  return std::string::npos;
}

std::size_t JsonLocator::FindDuplicateKey(std::string* key, std::size_t* first) const {
  struct Level {
    bool object = false, expect_key = false;
    std::unordered_map<std::string, std::size_t> keys;  // decoded key -> offset
  };
  std::vector<Level> open;
  std::size_t i = 0;
  while (i < t_.size()) {
    const char c = t_[i];
    if (c == '"') {
      const std::size_t start = i;
      std::string raw;
      SkipString(i, &raw);
      if (!open.empty() && open.back().object && open.back().expect_key) {
        open.back().expect_key = false;
        std::string k = raw;
        if (std::memchr(t_.data() + start, '\\', i - start) != nullptr) {  // escapes: decode as the parser does
          // Past the document's end (the parser stops at a NUL) the scan can
          // meet text that is no string: keep the raw bytes there.
          try {
            k = nlohmann::json::parse(t_.substr(start, i - start)).get<std::string>();
          } catch (const nlohmann::json::exception&) {
            k = raw;
          }
        }
        const auto [it, fresh] = open.back().keys.emplace(k, start);
        if (!fresh) {
          *key = k;
          *first = it->second;
          return start;
        }
      }
      continue;
    }
    if (c == '{' || c == '[') {
      open.emplace_back();
      open.back().object = open.back().expect_key = c == '{';
    } else if ((c == '}' || c == ']') && !open.empty()) {
      open.pop_back();
    } else if (c == ',' && !open.empty() && open.back().object) {
      open.back().expect_key = true;
    }
    ++i;
  }
  return std::string::npos;
}

void JsonLocator::SkipString(std::size_t& i, std::string* out) const {  // at '"'
  ++i;
  while (i < t_.size() && t_[i] != '"') {
    if (t_[i] == '\\' && i + 1 < t_.size()) ++i;
    if (out) *out += t_[i];
    ++i;
  }
  ++i;
}

// depth: path[0..depth) matched so far (npos: not on the path).
void JsonLocator::Scan(std::size_t& i, const JsonPath& path, std::size_t depth, std::size_t* found) const {
  if (i >= t_.size()) return;
  if (depth == path.size()) *found = i;
  const bool on = depth != std::string::npos && depth < path.size();
  const char c = t_[i];
  if (c == '{' || c == '[') {
    const char close = c == '{' ? '}' : ']';
    ++i;
    long index = 0;
    for (;;) {
      Ws(i);
      if (i >= t_.size() || t_[i] == close) break;
      std::string key;
      if (c == '{') {
        SkipString(i, &key);
        Ws(i);
        ++i;  // ':'
        Ws(i);
      } else {
        key = std::to_string(index++);
      }
      const bool hit = on && key == path[depth];
      Scan(i, path, hit ? depth + 1 : std::string::npos, found);
      Ws(i);
      if (i < t_.size() && t_[i] == ',') ++i;
    }
    ++i;
  } else if (c == '"') {
    SkipString(i, nullptr);
  } else {
    while (i < t_.size() && t_[i] != ',' && t_[i] != '}' && t_[i] != ']' && t_[i] != ' ' && t_[i] != '\n' &&
           t_[i] != '\r' && t_[i] != '\t')
      ++i;
  }
}

}  // namespace libfit::io

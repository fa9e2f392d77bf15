#include "libfit/io/json_input.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <string_view>

#include "libfit/io/error.hpp"
#include "libfit/runtime/json.hpp"

namespace libfit::io {
namespace {

// The nlohmann value of a parsed runtime value. An integer literal stays an
// integer (unsigned when not negative, else a double beyond 64 bits), as
// nlohmann's own parser has it: the strict readers tell integers from numbers.
nlohmann::json ToNlohmann(const runtime::Json& v, std::string_view text) {
  using runtime::Json;
  switch (v.type()) {
    case Json::Type::kNull: return nullptr;
    case Json::Type::kBool: return v.boolean();
    case Json::Type::kString: return v.string();
    case Json::Type::kNumber: {
      const char* b = text.data() + v.offset();
      const char* e = b;
      while (e < text.data() + text.size() && (*e == '-' || (*e >= '0' && *e <= '9'))) ++e;
      const bool integer = e == text.data() + text.size() || (*e != '.' && *e != 'e' && *e != 'E');
      if (integer && *b == '-') {
        std::int64_t i = 0;
        if (auto r = std::from_chars(b, e, i); r.ec == std::errc() && r.ptr == e) return i;
      } else if (integer) {
        std::uint64_t u = 0;
        if (auto r = std::from_chars(b, e, u); r.ec == std::errc() && r.ptr == e) return u;
      }
      return v.number();
    }
    case Json::Type::kArray: {
      nlohmann::json a = nlohmann::json::array();
      for (const Json& x : v.array()) a.push_back(ToNlohmann(x, text));
      return a;
    }
    case Json::Type::kObject: {
      nlohmann::json o = nlohmann::json::object();
      for (const auto& [k, x] : v.members()) o[k] = ToNlohmann(x, text);
      return o;
    }
  }
  return nullptr;
}

}  // namespace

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

const runtime::Json* LocatedJson::Nearest(const JsonPath& path, std::size_t* depth) const {
  *depth = 0;
  if (!tree_) return nullptr;
  const runtime::Json* v = tree_.get();
  for (const std::string& k : path) {
    const runtime::Json* next = nullptr;
    if (v->is_object()) {
      next = v->Find(k);
    } else if (v->is_array()) {
      std::size_t i = 0;
      const auto r = std::from_chars(k.data(), k.data() + k.size(), i);
      if (r.ec == std::errc() && r.ptr == k.data() + k.size() && i < v->array().size()) next = &v->array()[i];
    }
    if (next == nullptr) break;
    v = next;
    ++*depth;
  }
  return v;
}

void LocatedJson::LineColumn(const JsonPath& path, long* line, long* col) const {
  std::size_t depth = 0;
  const runtime::Json* v = Nearest(path, &depth);
  if (v == nullptr) {
    *line = *col = 0;
    return;
  }
  runtime::LineColumn(text_, v->offset(), line, col);
}

bool LocatedJson::Contains(const JsonPath& path) const {
  std::size_t depth = 0;
  return Nearest(path, &depth) != nullptr && depth == path.size();
}

LocatedJson ParseJsonLocated(std::string text, const std::string& file) {
  auto tree = std::make_shared<runtime::Json>();
  runtime::JsonError err;
  if (!runtime::ParseJson(text, tree.get(), &err, kMaxJsonDepth)) {
    using Kind = runtime::JsonError::Kind;
    switch (err.kind) {
      case Kind::kDepth:
      {
        std::string m = "JSON nested deeper than ";
        m += std::to_string(kMaxJsonDepth);
        m += " levels";
        throw InputError(file, err.line, err.column, m);
      }
      case Kind::kNumberRange:
        throw InputError(file, err.line, err.column, "invalid JSON: number overflow (" + err.message + ")");
      case Kind::kDuplicateKey: {
        long first_line = 0, first_col = 0;
        runtime::LineColumn(text, err.first_offset, &first_line, &first_col);
        std::string m = "duplicate key \"";
        m += err.key;
        m += "\" (first at line ";
        m += std::to_string(first_line);
        m += "): keys must be unique in an object, the last would silently win";
        throw InputError(file, err.line, err.column, m);
      }
      case Kind::kSyntax: break;
    }
    throw InputError(file, err.line, err.column, "invalid JSON: " + err.message);
  }
  LocatedJson doc;
  doc.value_ = ToNlohmann(*tree, text);
  doc.tree_ = std::move(tree);
  doc.text_ = std::move(text);
  return doc;
}

}  // namespace libfit::io

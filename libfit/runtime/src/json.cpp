#include "libfit/runtime/json.hpp"

#include <charconv>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <cstdlib>
#include <system_error>
#include <unordered_set>

namespace libfit::runtime {

struct Json::Content {
  std::string string;
  std::vector<Json> array;
  std::vector<Member> members;
};

Json::Json(std::string s) : type_(static_cast<std::uint8_t>(Type::kString)) {
  content_ = nullptr;
  if (!s.empty()) content_ = new Content{std::move(s), {}, {}};
}

Json::Json(const Json& o) : offset_(o.offset_), type_(o.type_), bool_(o.bool_) {
  if (o.HasContent())
    content_ = o.content_ != nullptr ? new Content(*o.content_) : nullptr;
  else
    number_ = o.number_;
}

Json::Json(Json&& o) noexcept : offset_(o.offset_), type_(o.type_), bool_(o.bool_) {
  if (o.HasContent()) {
    content_ = o.content_;
    o.content_ = nullptr;
  } else {
    number_ = o.number_;
  }
}

Json& Json::operator=(const Json& o) {
  if (this != &o) *this = Json(o);
  return *this;
}

Json& Json::operator=(Json&& o) noexcept {
  if (this == &o) return *this;
  Release();
  offset_ = o.offset_;
  type_ = o.type_;
  bool_ = o.bool_;
  if (o.HasContent()) {
    content_ = o.content_;
    o.content_ = nullptr;
  } else {
    number_ = o.number_;
  }
  return *this;
}

Json::~Json() { Release(); }

void Json::Release() noexcept {
  if (HasContent()) delete content_;
  number_ = 0.0;
}

Json::Content& Json::MutableContent() {
  if (content_ == nullptr) content_ = new Content;
  return *content_;
}

const std::string& Json::string() const noexcept {
  static const std::string kEmpty;
  return is_string() && content_ != nullptr ? content_->string : kEmpty;
}
const std::vector<Json>& Json::array() const noexcept {
  static const std::vector<Json> kEmpty;
  return is_array() && content_ != nullptr ? content_->array : kEmpty;
}
const std::vector<Json::Member>& Json::members() const noexcept {
  static const std::vector<Member> kEmpty;
  return is_object() && content_ != nullptr ? content_->members : kEmpty;
}
std::vector<Json>& Json::array() {
  if (!is_array()) *this = Array();
  return MutableContent().array;
}
std::vector<Json::Member>& Json::members() {
  if (!is_object()) *this = Object();
  return MutableContent().members;
}

const Json* Json::Find(std::string_view key) const noexcept {
  for (const auto& m : members()) {
    if (m.first == key) return &m.second;
  }
  return nullptr;
}

Json& Json::Set(std::string key, Json value) {
  if (is_null()) *this = Object();
  auto& ms = members();
  for (auto& m : ms) {
    if (m.first == key) {
      m.second = std::move(value);
      return m.second;
    }
  }
  ms.emplace_back(std::move(key), std::move(value));
  return ms.back().second;
}

bool Json::Erase(std::string_view key) {
  if (!is_object() || content_ == nullptr) return false;
  auto& ms = content_->members;
  for (auto it = ms.begin(); it != ms.end(); ++it) {
    if (it->first == key) {
      ms.erase(it);
      return true;
    }
  }
  return false;
}

Json& Json::Push(Json value) {
  auto& a = array();
  a.push_back(std::move(value));
  return a.back();
}

bool operator==(const Json& a, const Json& b) noexcept {
  if (a.type_ != b.type_) return false;
  switch (a.type()) {
    case Json::Type::kNull: return true;
    case Json::Type::kBool: return a.bool_ == b.bool_;
    case Json::Type::kNumber: return a.number_ == b.number_;
    case Json::Type::kString: return a.string() == b.string();
    case Json::Type::kArray: return a.array() == b.array();
    case Json::Type::kObject: return a.members() == b.members();
  }
  return false;
}

void LineColumn(std::string_view text, std::size_t offset, long* line, long* column) noexcept {
  long l = 1, c = 1;
  const std::size_t end = offset < text.size() ? offset : text.size();
  for (std::size_t i = 0; i < end; ++i) {
    if (text[i] == '\n') {
      ++l;
      c = 1;
    } else {
      ++c;
    }
  }
  *line = l;
  *column = c;
}

// ---------------------------------------------------------------- parser

class JsonParser {
 public:
  JsonParser(std::string_view text, int max_depth) : s_(text), max_depth_(max_depth) {}

  bool Parse(Json* out, JsonError* error) {
    if (s_.size() > UINT32_MAX) {
      msg_ = "document larger than 4 GiB";
      return Fail(error);
    }
    SkipWs();
    if (!Value(out, 0)) return Fail(error);
    SkipWs();
    if (pos_ != s_.size()) {
      msg_ = "unexpected data after the JSON document";
      return Fail(error);
    }
    return true;
  }

 private:
  bool Fail(JsonError* error) {
    if (error != nullptr) {
      error->offset = pos_;
      LineColumn(s_, pos_, &error->line, &error->column);
      error->message = msg_;
      error->kind = kind_;
      error->key = dup_key_;
      error->first_offset = dup_first_;
    }
    return false;
  }
  bool Err(const char* m, JsonError::Kind kind = JsonError::Kind::kSyntax) {
    msg_ = m;
    kind_ = kind;
    return false;
  }
  bool TooDeep() {
    msg_ = "nesting deeper than " + std::to_string(max_depth_) + " levels";
    kind_ = JsonError::Kind::kDepth;
    return false;
  }
  void SkipWs() {
    while (pos_ < s_.size() && (s_[pos_] == ' ' || s_[pos_] == '\t' || s_[pos_] == '\n' || s_[pos_] == '\r')) ++pos_;
  }
  bool Literal(std::string_view word) {
    if (s_.substr(pos_, word.size()) != word) {
      // Point at the first differing byte.
      std::size_t i = 0;
      while (pos_ + i < s_.size() && i < word.size() && s_[pos_ + i] == word[i]) ++i;
      pos_ += i;
      return Err(pos_ >= s_.size() ? "unexpected end of input" : "invalid literal");
    }
    pos_ += word.size();
    return true;
  }

  bool Value(Json* out, int depth) {
    if (pos_ >= s_.size()) return Err("unexpected end of input, expected a value");
    const auto at = static_cast<std::uint32_t>(pos_);
    const char c = s_[pos_];
    bool ok = false;
    switch (c) {
      case '{': ok = Object(out, depth); break;
      case '[': ok = ArrayValue(out, depth); break;
      case '"': {
        std::string str;
        ok = String(&str);
        *out = Json(std::move(str));
        break;
      }
      case 't':
        *out = Json(true);
        ok = Literal("true");
        break;
      case 'f':
        *out = Json(false);
        ok = Literal("false");
        break;
      case 'n':
        *out = Json();
        ok = Literal("null");
        break;
      default:
        if (c == '-' || (c >= '0' && c <= '9')) {
          ok = Number(out);
          break;
        }
        return Err("unexpected character, expected a value");
    }
    out->offset_ = at;
    return ok;
  }

  bool Object(Json* out, int depth) {
    if (depth >= max_depth_) return TooDeep();
    *out = Json::Object();
    ++pos_;  // '{'
    SkipWs();
    if (pos_ < s_.size() && s_[pos_] == '}') {
      ++pos_;
      return true;
    }
    auto& members = out->members();
    std::vector<std::size_t> key_offsets;  // of members' keys, for a duplicate's first occurrence
    std::unordered_set<std::string> keys;  // beyond a few members: duplicates in linear time
    constexpr std::size_t kLinearKeys = 16;
    for (;;) {
      SkipWs();
      if (pos_ >= s_.size()) return Err("unexpected end of input, expected a key");
      if (s_[pos_] != '"') return Err("expected a string key");
      const std::size_t key_pos = pos_;
      std::string key;
      if (!String(&key)) return false;
      bool dup = false;
      if (members.size() < kLinearKeys) {
        for (const auto& m : members) dup = dup || m.first == key;
      } else {
        if (keys.empty())
          for (const auto& m : members) keys.insert(m.first);
        dup = !keys.insert(key).second;
      }
      if (dup) {
        pos_ = key_pos;
        for (std::size_t k = 0; k < members.size(); ++k)
          if (members[k].first == key) dup_first_ = key_offsets[k];
        dup_key_ = std::move(key);
        return Err("duplicate key", JsonError::Kind::kDuplicateKey);
      }
      key_offsets.push_back(key_pos);
      SkipWs();
      if (pos_ >= s_.size()) return Err("unexpected end of input, expected ':'");
      if (s_[pos_] != ':') return Err("expected ':'");
      ++pos_;
      SkipWs();
      members.emplace_back(std::move(key), Json());
      if (!Value(&members.back().second, depth + 1)) return false;
      SkipWs();
      if (pos_ >= s_.size()) return Err("unexpected end of input, expected ',' or '}'");
      if (s_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (s_[pos_] == '}') {
        ++pos_;
        return true;
      }
      return Err("expected ',' or '}'");
    }
  }

  bool ArrayValue(Json* out, int depth) {
    if (depth >= max_depth_) return TooDeep();
    *out = Json::Array();
    ++pos_;  // '['
    SkipWs();
    if (pos_ < s_.size() && s_[pos_] == ']') {
      ++pos_;
      return true;
    }
    auto& array = out->array();
    for (;;) {
      SkipWs();
      array.emplace_back();
      if (!Value(&array.back(), depth + 1)) return false;
      SkipWs();
      if (pos_ >= s_.size()) return Err("unexpected end of input, expected ',' or ']'");
      if (s_[pos_] == ',') {
        ++pos_;
        continue;
      }
      if (s_[pos_] == ']') {
        ++pos_;
        return true;
      }
      return Err("expected ',' or ']'");
    }
  }

  static void AppendUtf8(std::uint32_t cp, std::string* s) {
    if (cp < 0x80) {
      s->push_back(static_cast<char>(cp));
    } else if (cp < 0x800) {
      s->push_back(static_cast<char>(0xC0 | (cp >> 6)));
      s->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else if (cp < 0x10000) {
      s->push_back(static_cast<char>(0xE0 | (cp >> 12)));
      s->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      s->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    } else {
      s->push_back(static_cast<char>(0xF0 | (cp >> 18)));
      s->push_back(static_cast<char>(0x80 | ((cp >> 12) & 0x3F)));
      s->push_back(static_cast<char>(0x80 | ((cp >> 6) & 0x3F)));
      s->push_back(static_cast<char>(0x80 | (cp & 0x3F)));
    }
  }

  bool Hex4(std::uint32_t* v) {
    if (pos_ + 4 > s_.size()) {
      pos_ = s_.size();
      return Err("unexpected end of input in \\u escape");
    }
    std::uint32_t r = 0;
    for (int i = 0; i < 4; ++i) {
      const char c = s_[pos_];
      r <<= 4;
      if (c >= '0' && c <= '9') r |= static_cast<std::uint32_t>(c - '0');
      else if (c >= 'a' && c <= 'f') r |= static_cast<std::uint32_t>(c - 'a' + 10);
      else if (c >= 'A' && c <= 'F') r |= static_cast<std::uint32_t>(c - 'A' + 10);
      else return Err("invalid hex digit in \\u escape");
      ++pos_;
    }
    *v = r;
    return true;
  }

  // Validates one UTF-8 sequence starting at pos_ (lead byte >= 0x80).
  bool Utf8(std::string* out) {
    const auto b0 = static_cast<unsigned char>(s_[pos_]);
    int n;
    std::uint32_t cp, min;
    if (b0 >= 0xC2 && b0 <= 0xDF) { n = 1; cp = b0 & 0x1F; min = 0x80; }
    else if (b0 >= 0xE0 && b0 <= 0xEF) { n = 2; cp = b0 & 0x0F; min = 0x800; }
    else if (b0 >= 0xF0 && b0 <= 0xF4) { n = 3; cp = b0 & 0x07; min = 0x10000; }
    else return Err("invalid UTF-8 byte");
    if (pos_ + n >= s_.size()) {
      pos_ = s_.size();
      return Err("unexpected end of input in a string");
    }
    for (int i = 1; i <= n; ++i) {
      const auto b = static_cast<unsigned char>(s_[pos_ + i]);
      if ((b & 0xC0) != 0x80) {
        pos_ += i;
        return Err("invalid UTF-8 continuation byte");
      }
      cp = (cp << 6) | (b & 0x3F);
    }
    if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return Err("invalid UTF-8 sequence");
    out->append(s_.substr(pos_, n + 1));
    pos_ += n + 1;
    return true;
  }

  bool String(std::string* out) {
    ++pos_;  // opening quote
    for (;;) {
      if (pos_ >= s_.size()) return Err("unexpected end of input in a string");
      const auto c = static_cast<unsigned char>(s_[pos_]);
      if (c == '"') {
        ++pos_;
        return true;
      }
      if (c < 0x20) return Err("control character in a string");
      if (c >= 0x80) {
        if (!Utf8(out)) return false;
        continue;
      }
      if (c != '\\') {
        out->push_back(static_cast<char>(c));
        ++pos_;
        continue;
      }
      ++pos_;
      if (pos_ >= s_.size()) return Err("unexpected end of input in a string");
      const char e = s_[pos_];
      switch (e) {
        case '"': out->push_back('"'); break;
        case '\\': out->push_back('\\'); break;
        case '/': out->push_back('/'); break;
        case 'b': out->push_back('\b'); break;
        case 'f': out->push_back('\f'); break;
        case 'n': out->push_back('\n'); break;
        case 'r': out->push_back('\r'); break;
        case 't': out->push_back('\t'); break;
        case 'u': {
          ++pos_;
          std::uint32_t cp;
          if (!Hex4(&cp)) return false;
          if (cp >= 0xDC00 && cp <= 0xDFFF) {
            pos_ -= 4;
            return Err("unpaired low surrogate in \\u escape");
          }
          if (cp >= 0xD800 && cp <= 0xDBFF) {
            if (s_.substr(pos_, 2) != "\\u") return Err("unpaired high surrogate in \\u escape");
            pos_ += 2;
            std::uint32_t lo;
            if (!Hex4(&lo)) return false;
            if (lo < 0xDC00 || lo > 0xDFFF) {
              pos_ -= 4;
              return Err("invalid low surrogate in \\u escape");
            }
            cp = 0x10000 + ((cp - 0xD800) << 10) + (lo - 0xDC00);
          }
          AppendUtf8(cp, out);
          continue;  // pos_ already past the escape
        }
        default: return Err("invalid escape in a string");
      }
      ++pos_;
    }
  }

  bool Digits() {
    if (pos_ >= s_.size()) return Err("unexpected end of input in a number");
    if (s_[pos_] < '0' || s_[pos_] > '9') return Err("expected a digit");
    while (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') ++pos_;
    return true;
  }

  bool Number(Json* out) {
    const std::size_t start = pos_;
    if (s_[pos_] == '-') ++pos_;
    if (pos_ >= s_.size()) return Err("unexpected end of input in a number");
    if (s_[pos_] == '0') {
      ++pos_;
      if (pos_ < s_.size() && s_[pos_] >= '0' && s_[pos_] <= '9') return Err("leading zero in a number");
    } else if (!Digits()) {
      return false;
    }
    if (pos_ < s_.size() && s_[pos_] == '.') {
      ++pos_;
      if (!Digits()) return false;
    }
    if (pos_ < s_.size() && (s_[pos_] == 'e' || s_[pos_] == 'E')) {
      ++pos_;
      if (pos_ < s_.size() && (s_[pos_] == '+' || s_[pos_] == '-')) ++pos_;
      if (!Digits()) return false;
    }
    double v = 0.0;
    const char* first = s_.data() + start;
    const char* last = s_.data() + pos_;
    const auto r = std::from_chars(first, last, v);
    if (r.ec == std::errc::result_out_of_range) {
      // Below the smallest double (1e-400) reads as 0 or a subnormal; beyond the largest is an error.
      const std::string token(first, last);
      v = std::strtod(token.c_str(), nullptr);
      if (!std::isfinite(v)) {
        pos_ = start;
        return Err("number out of range of a double", JsonError::Kind::kNumberRange);
      }
    } else if (r.ec != std::errc() || r.ptr != last) {
      pos_ = start;
      return Err("invalid number");
    }
    *out = Json(v);
    return true;
  }

  std::string_view s_;
  int max_depth_ = kJsonMaxDepth;
  std::size_t pos_ = 0;
  std::string msg_;
  JsonError::Kind kind_ = JsonError::Kind::kSyntax;
  std::string dup_key_;
  std::size_t dup_first_ = 0;
};

bool ParseJson(std::string_view text, Json* out, JsonError* error, int max_depth) {
  Json result;
  JsonParser p(text, max_depth);
  if (!p.Parse(&result, error)) return false;
  *out = std::move(result);
  return true;
}

// ---------------------------------------------------------------- writer

namespace {

void WriteString(const std::string& s, std::string* out) {
  out->push_back('"');
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out->append("\\\""); break;
      case '\\': out->append("\\\\"); break;
      case '\b': out->append("\\b"); break;
      case '\f': out->append("\\f"); break;
      case '\n': out->append("\\n"); break;
      case '\r': out->append("\\r"); break;
      case '\t': out->append("\\t"); break;
      default:
        if (c < 0x20) {
          static const char* kHex = "0123456789abcdef";
          out->append("\\u00");
          out->push_back(kHex[c >> 4]);
          out->push_back(kHex[c & 15]);
        } else {
          out->push_back(ch);
        }
    }
  }
  out->push_back('"');
}

void WriteNumber(double v, std::string* out) {
  if (!std::isfinite(v)) throw std::invalid_argument("JSON cannot hold a non-finite number");
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out->append(buf, r.ptr);
}

bool IsScalar(const Json& v) noexcept { return !v.is_array() && !v.is_object(); }

bool AllScalar(const Json& v) noexcept {
  if (v.is_array()) {
    for (const auto& e : v.array())
      if (!IsScalar(e)) return false;
  } else {
    for (const auto& m : v.members())
      if (!IsScalar(m.second)) return false;
  }
  return true;
}

void Write(const Json& v, JsonStyle style, int indent, std::string* out) {
  switch (v.type()) {
    case Json::Type::kNull: out->append("null"); return;
    case Json::Type::kBool: out->append(v.boolean() ? "true" : "false"); return;
    case Json::Type::kNumber: WriteNumber(v.number(), out); return;
    case Json::Type::kString: WriteString(v.string(), out); return;
    case Json::Type::kArray:
    case Json::Type::kObject: break;
  }
  const bool is_array = v.is_array();
  const std::size_t n = is_array ? v.array().size() : v.members().size();
  out->push_back(is_array ? '[' : '{');
  const bool pretty = style == JsonStyle::kPretty;
  const bool inline_layout = !pretty || n == 0 || AllScalar(v);
  const std::string sep = !pretty ? "," : (inline_layout ? ", " : ",");
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) out->append(sep);
    if (!inline_layout) {
      out->push_back('\n');
      out->append(static_cast<std::size_t>(2 * (indent + 1)), ' ');
    }
    if (is_array) {
      Write(v.array()[i], style, indent + 1, out);
    } else {
      WriteString(v.members()[i].first, out);
      out->append(pretty ? ": " : ":");
      Write(v.members()[i].second, style, indent + 1, out);
    }
  }
  if (!inline_layout) {
    out->push_back('\n');
    out->append(static_cast<std::size_t>(2 * indent), ' ');
  }
  out->push_back(is_array ? ']' : '}');
}

}  // namespace

std::string WriteJson(const Json& value, JsonStyle style) {
  std::string out;
  Write(value, style, 0, &out);
  if (style == JsonStyle::kPretty) out.push_back('\n');
  return out;
}

}  // namespace libfit::runtime

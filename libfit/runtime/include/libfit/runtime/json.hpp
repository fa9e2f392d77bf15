// A small strict JSON value, parser and canonical writer (RFC 8259), standard
// library only: the compensation-file loader must not need nlohmann. Used at
// configuration time only (it allocates).
//
// Strictness: UTF-8 validated, no comments, no trailing commas, no duplicate
// keys, no NaN/Infinity, numbers must fit a double, nesting depth <= 64.
// Object members keep document order.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace libfit::runtime {

class Json {
 public:
  enum class Type : int { kNull = 0, kBool, kNumber, kString, kArray, kObject };
  using Member = std::pair<std::string, Json>;

  Json() = default;  // null
  Json(std::nullptr_t) {}
  Json(bool b) : type_(Type::kBool), bool_(b) {}
  Json(double v) : type_(Type::kNumber), number_(v) {}
  Json(int v) : type_(Type::kNumber), number_(v) {}
  Json(long v) : type_(Type::kNumber), number_(static_cast<double>(v)) {}
  Json(long long v) : type_(Type::kNumber), number_(static_cast<double>(v)) {}
  Json(const char* s) : type_(Type::kString), string_(s) {}
  Json(std::string s) : type_(Type::kString), string_(std::move(s)) {}
  Json(std::string_view s) : type_(Type::kString), string_(s) {}
  static Json Array() { Json j; j.type_ = Type::kArray; return j; }
  static Json Object() { Json j; j.type_ = Type::kObject; return j; }
  template <typename It>
  static Json NumberArray(It first, It last) {
    Json j = Array();
    for (; first != last; ++first) j.array_.emplace_back(static_cast<double>(*first));
    return j;
  }

  Type type() const noexcept { return type_; }
  bool is_null() const noexcept { return type_ == Type::kNull; }
  bool is_bool() const noexcept { return type_ == Type::kBool; }
  bool is_number() const noexcept { return type_ == Type::kNumber; }
  bool is_string() const noexcept { return type_ == Type::kString; }
  bool is_array() const noexcept { return type_ == Type::kArray; }
  bool is_object() const noexcept { return type_ == Type::kObject; }

  // Accessors return the stored value; calling the wrong one returns a default.
  bool boolean() const noexcept { return bool_; }
  double number() const noexcept { return number_; }
  const std::string& string() const noexcept { return string_; }
  const std::vector<Json>& array() const noexcept { return array_; }
  std::vector<Json>& array() noexcept { return array_; }
  const std::vector<Member>& members() const noexcept { return members_; }
  std::vector<Member>& members() noexcept { return members_; }

  // Object member by key, or null if absent (or not an object).
  const Json* Find(std::string_view key) const noexcept;
  // Object: replaces the member's value or appends it (turns null into an object).
  Json& Set(std::string key, Json value);
  // Object: removes a member; returns whether it was present.
  bool Erase(std::string_view key);
  // Array: appends (turns null into an array).
  Json& Push(Json value);

  // Byte offset of this value in the text it was parsed from (0 if built).
  std::size_t offset() const noexcept { return offset_; }

  friend bool operator==(const Json& a, const Json& b) noexcept;

 private:
  friend class JsonParser;
  Type type_ = Type::kNull;
  bool bool_ = false;
  double number_ = 0.0;
  std::string string_;
  std::vector<Json> array_;
  std::vector<Member> members_;
  std::size_t offset_ = 0;
};

struct JsonError {
  std::size_t offset = 0;  // byte offset of the error
  long line = 0;           // 1-based
  long column = 0;         // 1-based, in bytes
  std::string message;     // without location
};

// 1-based line and byte column of a byte offset (LF ends a line).
void LineColumn(std::string_view text, std::size_t offset, long* line, long* column) noexcept;

// Parses one JSON document (whitespace around it allowed). On failure returns
// false and fills *error (if given); never throws except std::bad_alloc.
bool ParseJson(std::string_view text, Json* out, JsonError* error);

enum class JsonStyle : int {
  kCompact = 0,  // no whitespace at all: the form the checksum covers
  kPretty = 1,   // 2-space indent; arrays/objects of scalars on one line; final newline
};

// Canonical text of a value: members in stored order, strings escaped
// minimally ("\"", "\\", \b \f \n \r \t, other control bytes as \u00xx,
// UTF-8 passed through), numbers as the shortest text that reads back to the
// same double (std::to_chars). Throws std::invalid_argument on a non-finite
// number (JSON cannot hold one).
std::string WriteJson(const Json& value, JsonStyle style);

}  // namespace libfit::runtime

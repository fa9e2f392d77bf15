// A small strict JSON value, parser and canonical writer (RFC 8259), standard
// library only: the compensation-file loader must not need nlohmann. Used at
// configuration time only (it allocates).
//
// Strictness: UTF-8 validated, no comments, no trailing commas, no duplicate
// keys, no NaN/Infinity, numbers must fit a double, nesting depth <= 64
// (kJsonMaxDepth; a caller may allow more).
// Object members keep document order.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace libfit::runtime {

class Json {
 public:
  enum class Type : int { kNull = 0, kBool, kNumber, kString, kArray, kObject };
  using Member = std::pair<std::string, Json>;

  // 16 bytes a value: a number holds its double, a string/array/object a
  // pointer to its content (none while empty). A 9 MB file of numbers is
  // then about 50 MB in memory, not 300.
  Json() noexcept {}
  Json(std::nullptr_t) noexcept {}
  Json(bool b) noexcept : type_(static_cast<std::uint8_t>(Type::kBool)), bool_(b) {}
  Json(double v) noexcept : number_(v), type_(static_cast<std::uint8_t>(Type::kNumber)) {}
  Json(int v) noexcept : Json(static_cast<double>(v)) {}
  Json(long v) noexcept : Json(static_cast<double>(v)) {}
  Json(long long v) noexcept : Json(static_cast<double>(v)) {}
  Json(const char* s) : Json(std::string(s)) {}
  Json(std::string_view s) : Json(std::string(s)) {}
  Json(std::string s);
  Json(const Json& other);
  Json(Json&& other) noexcept;
  Json& operator=(const Json& other);
  Json& operator=(Json&& other) noexcept;
  ~Json();
  static Json Array() { Json j; j.type_ = static_cast<std::uint8_t>(Type::kArray); return j; }
  static Json Object() { Json j; j.type_ = static_cast<std::uint8_t>(Type::kObject); return j; }
  template <typename It>
  static Json NumberArray(It first, It last) {
    Json j = Array();
    for (; first != last; ++first) j.Push(Json(static_cast<double>(*first)));
    return j;
  }

  Type type() const noexcept { return static_cast<Type>(type_); }
  bool is_null() const noexcept { return type() == Type::kNull; }
  bool is_bool() const noexcept { return type() == Type::kBool; }
  bool is_number() const noexcept { return type() == Type::kNumber; }
  bool is_string() const noexcept { return type() == Type::kString; }
  bool is_array() const noexcept { return type() == Type::kArray; }
  bool is_object() const noexcept { return type() == Type::kObject; }

  // Accessors return the stored value; calling the wrong one returns a default.
  bool boolean() const noexcept { return bool_; }
  double number() const noexcept { return is_number() ? number_ : 0.0; }
  const std::string& string() const noexcept;
  const std::vector<Json>& array() const noexcept;
  const std::vector<Member>& members() const noexcept;
  // Mutable content of an array / object (the value becomes one if null).
  std::vector<Json>& array();
  std::vector<Member>& members();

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
  struct Content;  // string, array elements or object members
  bool HasContent() const noexcept { return type_ >= static_cast<std::uint8_t>(Type::kString); }
  Content& MutableContent();
  void Release() noexcept;
  union {
    double number_ = 0.0;
    Content* content_;  // when HasContent(); null while empty
  };
  std::uint32_t offset_ = 0;  // documents are at most 4 GiB (ParseJson)
  std::uint8_t type_ = 0;
  bool bool_ = false;
};

// Nesting depth ParseJson allows by default (the compensation file).
inline constexpr int kJsonMaxDepth = 64;

struct JsonError {
  enum class Kind : int { kSyntax = 0, kDepth, kNumberRange, kDuplicateKey };
  Kind kind = Kind::kSyntax;
  std::size_t offset = 0;  // byte offset of the error (a repeated key: its second occurrence)
  long line = 0;           // 1-based
  long column = 0;         // 1-based, in bytes
  std::string message;     // without location
  std::string key;         // kDuplicateKey: the key (decoded)
  std::size_t first_offset = 0;  // kDuplicateKey: byte offset of its first occurrence
};

// 1-based line and byte column of a byte offset (LF ends a line).
void LineColumn(std::string_view text, std::size_t offset, long* line, long* column) noexcept;

// Parses one JSON document (whitespace around it allowed, at most 4 GiB). On
// failure returns false and fills *error (if given); never throws except
// std::bad_alloc. Duplicate keys are refused at the second one, in linear time.
// Nesting deeper than max_depth is refused (the parser recurses per level).
bool ParseJson(std::string_view text, Json* out, JsonError* error, int max_depth = kJsonMaxDepth);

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

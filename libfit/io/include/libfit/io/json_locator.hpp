// Source positions in JSON text (nlohmann::json keeps none), for bad-input
// errors that name line and column: a value is addressed by its path of object
// keys / array indices, e.g. {"segments", "0", "to"} or SplitJsonPointer("/segments/0/to").
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace libfit::io {

using JsonPath = std::vector<std::string>;

// "/a/0/b" -> {"a", "0", "b"} (RFC 6901: ~1 -> '/', ~0 -> '~'); "" and "/" -> {}.
JsonPath SplitJsonPointer(const std::string& pointer);

class JsonLocator {
 public:
  // Find() recurses once per nesting level; CheckDepth() refuses more first.
  static constexpr int kMaxDepth = 256;

  // text: valid JSON (parse it first); must outlive the locator.
  explicit JsonLocator(const std::string& text) : t_(text) {}

  // Throws InputError(file, line, col) at the first bracket nested deeper than
  // kMaxDepth. Iterative: safe on any text. Call before Find() on untrusted input.
  void CheckDepth(const std::string& file) const;

  // Byte offset of the value at path, std::string::npos if absent.
  std::size_t Find(const JsonPath& path) const;
  // Byte offset of the value at the deepest existing prefix of path.
  std::size_t FindNearest(JsonPath path) const;

  // 1-based line and byte column of a byte offset (0, 0 for npos).
  void LineColumn(std::size_t offset, long* line, long* col) const;

  // Byte offset of the first number literal (outside strings) whose value is
  // not a finite double (e.g. 1e99999: nlohmann's out_of_range 406, which
  // carries no position), npos if none. Any text.
  std::size_t FindOverflowingNumber() const;

  // Byte offset of the first object key that repeats an earlier key of the
  // same object (compared decoded: "a" and "\u0061" are one key), npos if
  // none; *key gets it, *first the offset of its first occurrence. text must
  // be valid JSON. Linear: a set of keys per open object.
  std::size_t FindDuplicateKey(std::string* key, std::size_t* first) const;

 private:
  void Ws(std::size_t& i) const;
  void SkipString(std::size_t& i, std::string* out) const;
  void Scan(std::size_t& i, const JsonPath& path, std::size_t depth, std::size_t* found) const;

  const std::string& t_;
};

}  // namespace libfit::io

// JSON inputs (path files, scenarios, plan requests,
// events): one bounded read and one located parse, so every defect names
// file:line:column. The parse is the runtime's strict one (runtime/json.hpp:
// UTF-8, no duplicate keys, numbers within a double, bounded depth); its
// values keep their byte offsets, which locate the readers' errors.
#pragma once

#include <cstddef>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace libfit::runtime {
class Json;
}

namespace libfit::io {

// A JSON input larger than this is refused before it is parsed.
inline constexpr std::size_t kMaxJsonInputBytes = std::size_t{64} << 20;
// Nesting deeper than this is refused (located) before anything recurses further.
inline constexpr int kMaxJsonDepth = 256;

// The whole file (read in chunks up to kMaxJsonInputBytes); InputError if it
// cannot be read, is a directory or is larger. `what` names it in messages.
std::string ReadJsonInput(const std::string& path, const char* what);

// A value addressed by its object keys / array indices, e.g.
// {"segments", "0", "to"} or SplitJsonPointer("/segments/0/to").
using JsonPath = std::vector<std::string>;

// "/a/0/b" -> {"a", "0", "b"} (RFC 6901: ~1 -> '/', ~0 -> '~'); "" and "/" -> {}.
JsonPath SplitJsonPointer(const std::string& pointer);

// A parsed JSON input: its values and where each is in the text.
class LocatedJson {
 public:
  LocatedJson() = default;  // no document: every value at line 0, column 0

  const nlohmann::json& value() const noexcept { return value_; }
  // 1-based line and byte column of the value at path, else of its deepest
  // existing parent (0, 0 without a document).
  void LineColumn(const JsonPath& path, long* line, long* col) const;
  // Whether the document has a value at path.
  bool Contains(const JsonPath& path) const;

 private:
  friend LocatedJson ParseJsonLocated(std::string text, const std::string& file);
  // The value at path's deepest existing prefix (null without a document); *depth its length.
  const runtime::Json* Nearest(const JsonPath& path, std::size_t* depth) const;
  std::string text_;
  std::shared_ptr<const runtime::Json> tree_;  // values with their byte offsets
  nlohmann::json value_;
};

// The one located parse of every JSON input. Refused as InputError(file,
// line, column): invalid JSON, nesting deeper than kMaxJsonDepth, a number
// beyond the double range, a key repeated in one object (the last would win).
LocatedJson ParseJsonLocated(std::string text, const std::string& file);

}  // namespace libfit::io

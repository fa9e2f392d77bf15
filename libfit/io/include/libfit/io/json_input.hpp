// JSON inputs read with nlohmann-json (path files, scenarios): one bounded
// read and one located parse, so every defect names file:line:column.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "libfit/io/json_locator.hpp"

namespace libfit::io {

// A JSON input larger than this is refused before it is parsed.
inline constexpr std::size_t kMaxJsonInputBytes = std::size_t{64} << 20;

// The whole file (read in chunks up to kMaxJsonInputBytes); InputError if it
// cannot be read, is a directory or is larger. `what` names it in messages.
std::string ReadJsonInput(const std::string& path, const char* what);

// Parses text (loc must be a locator over text). Refused, located: nesting
// deeper than JsonLocator::kMaxDepth, invalid JSON, a number beyond the
// double range, and a key repeated in one object (the last would win).
nlohmann::json ParseJsonLocated(const std::string& text, const std::string& file, const JsonLocator& loc);

}  // namespace libfit::io

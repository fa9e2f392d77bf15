#include "libfit/io/error.hpp"

namespace libfit::io {

std::string FormatLocation(const std::string& file, long line, long column) {
  std::string s = file.empty() ? std::string("<input>") : file;
  if (line > 0) {
    (s += ':') += std::to_string(line);  // not ":" + ...: GCC 12 -Wrestrict false positive
    if (column > 0) (s += ':') += std::to_string(column);
  }
  return s;
}

InputError::InputError(std::string file, long line, long column, const std::string& message)
    : std::runtime_error(FormatLocation(file, line, column) + ": " + message),
      file_(std::move(file)), line_(line), column_(column), detail_(message) {}

}  // namespace libfit::io

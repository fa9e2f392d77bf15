// Bad-input errors of the toolkit: they name file, line and column and make
// the CLI exit with status 2 (docs/cli.md).
#pragma once

#include <stdexcept>
#include <string>

namespace libfit::io {

class InputError : public std::runtime_error {
 public:
  // line, column: 1-based; 0 = not applicable (whole file, or a JSON path in message).
  InputError(std::string file, long line, long column, const std::string& message);
  const std::string& file() const noexcept { return file_; }
  long line() const noexcept { return line_; }
  long column() const noexcept { return column_; }
  const std::string& detail() const noexcept { return detail_; }

 private:
  std::string file_;
  long line_, column_;
  std::string detail_;
};

// "file:line:column: message" (omitting zero parts).
std::string FormatLocation(const std::string& file, long line, long column);

}  // namespace libfit::io

// A small strict CSV table reader for pose files (`deflect compensate`):
// a header of column names, then rows of cells. Same lexical conventions as
// measurement logs (contract section 1): '#' comment lines, blank lines, CRLF
// and a UTF-8 BOM accepted; no quoting. Cells are kept as text (the CLI
// copies input columns verbatim) and parsed as numbers on request. Every
// defect is an InputError naming file, line and column (1-based, columns
// count UTF-8 characters, the BOM excluded).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace libfit::io {

class Table {
 public:
  // Parses bytes; `name` is the file name used in errors ("<stdin>" for a pipe).
  static Table Parse(std::string bytes, std::string name);
  // Reads a file ("-" = standard input).
  static Table Read(const std::string& path);

  const std::string& name() const noexcept { return name_; }
  const std::vector<std::string>& header() const noexcept { return header_; }
  std::size_t rows() const noexcept { return rows_.size(); }
  long header_line() const noexcept { return header_line_; }

  int Find(std::string_view column) const noexcept;  // -1 if absent
  // Index of a column that must exist; InputError at the header line otherwise
  // ("missing column \"payload_kg\" (needed by <why>)").
  int Require(std::string_view column, const std::string& why) const;

  std::string_view Cell(std::size_t row, int column) const noexcept;
  long Line(std::size_t row) const noexcept { return rows_[row].line; }
  long Column(std::size_t row, int column) const noexcept;  // 1-based character column of the cell
  // The cell as a finite double; InputError at its line:column otherwise.
  double Number(std::size_t row, int column) const;

 private:
  struct Row {
    long line = 0;
    std::vector<std::size_t> begin, end;  // byte offsets into bytes_
    std::vector<long> col;                // 1-based character column of each cell
  };
  std::string bytes_;
  std::string name_;
  std::vector<std::string> header_;
  long header_line_ = 0;
  std::vector<Row> rows_;
};

}  // namespace libfit::io

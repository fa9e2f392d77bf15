// A small strict CSV table reader for pose files (`deflect compensate`):
// a header of column names, then rows of cells. Same lexical conventions as
// measurement logs (docs/formats.md): '#' comment lines, blank lines, CRLF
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
  // Reads a file ("-" = standard input). A line longer than kMaxLineBytes
  // (reader.hpp) is an error, found while reading: /dev/zero fails fast.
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
  // Flat storage, linear in the input: a cell is its start offset; it ends
  // one byte before the next cell's start (the comma) or at its line's end.
  struct Row {
    long line = 0;
    std::size_t first_cell = 0;        // index into cell_begin_
    std::size_t line_begin = 0, line_end = 0;  // byte offsets (BOM and CR/LF excluded)
  };
  std::size_t CellEnd(std::size_t row, std::size_t column) const noexcept;
  std::string bytes_;
  std::string name_;
  std::vector<std::string> header_;
  long header_line_ = 0;
  std::vector<Row> rows_;
  std::vector<std::size_t> cell_begin_;
};

}  // namespace libfit::io

#include "libfit/io/table.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>
#include <system_error>

#include "libfit/io/error.hpp"

namespace libfit::io {
namespace {

long Chars(std::string_view s) noexcept {
  long n = 0;
  for (const char c : s) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return n;
}

std::string_view Trim(std::string_view s) noexcept {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

Table Table::Parse(std::string bytes, std::string name) {
  Table t;
  t.bytes_ = std::move(bytes);
  t.name_ = std::move(name);
  const std::string& b = t.bytes_;
  std::size_t pos = 0;
  if (b.compare(0, 3, "\xEF\xBB\xBF") == 0) pos = 3;
  long line = 0;
  bool have_header = false;
  while (pos < b.size()) {
    ++line;
    std::size_t eol = b.find('\n', pos);
    const std::size_t next = eol == std::string::npos ? b.size() : eol + 1;
    if (eol == std::string::npos) eol = b.size();
    std::size_t end = eol;
    if (end > pos && b[end - 1] == '\r') --end;
    const std::size_t line_start = (line == 1 && pos == 3) ? 3 : pos;
    const std::string_view text(b.data() + pos, end - pos);
    if (Trim(text).empty() || Trim(text).front() == '#') {
      pos = next;
      continue;
    }
    if (text.find('"') != std::string_view::npos)
      throw InputError(t.name_, line, Chars(text.substr(0, text.find('"'))) + 1, "quoted cells are not supported");
    Row row;
    row.line = line;
    std::size_t cell = pos;
    for (;;) {
      std::size_t comma = b.find(',', cell);
      if (comma == std::string::npos || comma > end) comma = end;
      row.begin.push_back(cell);
      row.end.push_back(comma);
      row.col.push_back(Chars(std::string_view(b.data() + line_start, cell - line_start)) + 1);
      if (comma == end) break;
      cell = comma + 1;
    }
    if (!have_header) {
      for (std::size_t k = 0; k < row.begin.size(); ++k) {
        const std::string name(Trim(std::string_view(b.data() + row.begin[k], row.end[k] - row.begin[k])));
        if (name.empty()) throw InputError(t.name_, line, row.col[k], "empty column name in the header");
        for (const auto& h : t.header_)
          if (h == name) throw InputError(t.name_, line, row.col[k], "duplicate column \"" + name + "\"");
        t.header_.push_back(name);
      }
      t.header_line_ = line;
      have_header = true;
    } else {
      if (row.begin.size() != t.header_.size()) {
        const long col = row.begin.size() > t.header_.size() ? row.col[t.header_.size()]
                                                              : Chars(std::string_view(b.data() + line_start, end - line_start)) + 1;
        throw InputError(t.name_, line, col,
                         "row has " + std::to_string(row.begin.size()) + " cells, the header has " +
                             std::to_string(t.header_.size()));
      }
      t.rows_.push_back(std::move(row));
    }
    pos = next;
  }
  if (!have_header) throw InputError(t.name_, 0, 0, "no header line (empty input)");
  return t;
}

Table Table::Read(const std::string& path) {
  std::string bytes;
  if (path == "-") {
    bytes.assign(std::istreambuf_iterator<char>(std::cin), std::istreambuf_iterator<char>());
    if (std::cin.bad()) throw InputError("<stdin>", 0, 0, "read error");
    return Parse(std::move(bytes), "<stdin>");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, 0, std::string("cannot open: ") + std::strerror(errno));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, 0, 0, "read error");
  return Parse(ss.str(), path);
}

int Table::Find(std::string_view column) const noexcept {
  for (std::size_t k = 0; k < header_.size(); ++k)
    if (header_[k] == column) return static_cast<int>(k);
  return -1;
}

int Table::Require(std::string_view column, const std::string& why) const {
  const int k = Find(column);
  if (k < 0)
    throw InputError(name_, header_line_, 0, "missing column \"" + std::string(column) + "\" (needed by " + why + ")");
  return k;
}

std::string_view Table::Cell(std::size_t row, int column) const noexcept {
  const Row& r = rows_[row];
  const auto k = static_cast<std::size_t>(column);
  return std::string_view(bytes_.data() + r.begin[k], r.end[k] - r.begin[k]);
}

long Table::Column(std::size_t row, int column) const noexcept { return rows_[row].col[static_cast<std::size_t>(column)]; }

double Table::Number(std::size_t row, int column) const {
  const std::string_view cell = Trim(Cell(row, column));
  const auto k = static_cast<std::size_t>(column);
  if (cell.empty())
    throw InputError(name_, Line(row), Column(row, column), "empty cell in column \"" + header_[k] + "\"");
  double v = 0.0;
  const auto r = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (r.ec != std::errc() || r.ptr != cell.data() + cell.size() || !std::isfinite(v))
    throw InputError(name_, Line(row), Column(row, column),
                     "column \"" + header_[k] + "\": \"" + std::string(cell) + "\" is not a finite number");
  return v;
}

}  // namespace libfit::io

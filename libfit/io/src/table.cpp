#include "libfit/io/table.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <string.h>  // memrchr

#include <cerrno>
#include <cmath>
#include <cstring>
#include <unordered_set>

#include "libfit/io/error.hpp"
#include "libfit/io/number.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/io/reading.hpp"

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

[[noreturn]] void LineTooLong(const std::string& name, long line) {
  throw InputError(name, line, 1,
                   "line longer than " + std::to_string(kMaxLineBytes) + " bytes (the longest a CSV line may be)");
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
  std::vector<std::size_t> cells;  // cell starts of the current line
  while (pos < b.size()) {
    ++line;
    std::size_t eol = b.find('\n', pos);
    const std::size_t next = eol == std::string::npos ? b.size() : eol + 1;
    if (eol == std::string::npos) eol = b.size();
    if (eol - pos > kMaxLineBytes) LineTooLong(t.name_, line);
    std::size_t end = eol;
    if (end > pos && b[end - 1] == '\r') --end;
    const std::string_view text(b.data() + pos, end - pos);
    auto col_of = [&](std::size_t at) { return Chars(std::string_view(b.data() + pos, at - pos)) + 1; };
    if (Trim(text).empty() || Trim(text).front() == '#') {
      pos = next;
      continue;
    }
    if (const auto q = text.find('"'); q != std::string_view::npos)
      throw InputError(t.name_, line, col_of(pos + q), "quoted cells are not supported");
    if (const auto cr = text.find('\r'); cr != std::string_view::npos)
      throw InputError(t.name_, line, col_of(pos + cr),
                       "carriage return inside a line: the file's line breaks are CR only (classic Mac); "
                       "convert it to LF or CRLF line endings");
    cells.clear();
    for (std::size_t cell = pos;;) {
      std::size_t comma = b.find(',', cell);
      if (comma == std::string::npos || comma > end) comma = end;
      cells.push_back(cell);
      if (comma == end) break;
      cell = comma + 1;
    }
    auto cell_end = [&](std::size_t k) { return k + 1 < cells.size() ? cells[k + 1] - 1 : end; };
    if (!have_header) {
      std::unordered_set<std::string_view> seen;
      for (std::size_t k = 0; k < cells.size(); ++k) {
        const std::string_view nm = Trim(std::string_view(b.data() + cells[k], cell_end(k) - cells[k]));
        if (nm.empty()) throw InputError(t.name_, line, col_of(cells[k]), "empty column name in the header");
        if (!seen.insert(nm).second)
          throw InputError(t.name_, line, col_of(cells[k]), "duplicate column \"" + std::string(nm) + "\"");
        t.header_.emplace_back(nm);
      }
      t.header_line_ = line;
      have_header = true;
    } else {
      if (cells.size() != t.header_.size()) {
        const long col = cells.size() > t.header_.size() ? col_of(cells[t.header_.size()]) : col_of(end);
        throw InputError(t.name_, line, col,
                         "row has " + std::to_string(cells.size()) + " cells, the header has " +
                             std::to_string(t.header_.size()));
      }
      t.rows_.push_back(Row{line, t.cell_begin_.size(), pos, end});
      t.cell_begin_.insert(t.cell_begin_.end(), cells.begin(), cells.end());
    }
    pos = next;
  }
  if (!have_header) throw InputError(t.name_, 0, 0, "no header line (empty input)");
  return t;
}

Table Table::Read(const std::string& path) {
  const bool in = path == "-";
  const std::string name = in ? "<stdin>" : path;
  const ReadingScope reading(name);
  const int fd = in ? STDIN_FILENO : ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw InputError(path, 0, 0, std::string("cannot open: ") + std::strerror(errno));
  struct Closer {
    int fd;
    bool own;
    ~Closer() {
      if (own) ::close(fd);
    }
  } closer{fd, !in};
  std::string bytes;
  std::size_t line_start = 0;  // of the line being read
  constexpr std::size_t kChunk = 1 << 16;
  for (;;) {
    const std::size_t have = bytes.size();
    bytes.resize(have + kChunk);
    const ssize_t got = ::read(fd, bytes.data() + have, kChunk);
    if (got < 0) {
      bytes.resize(have);
      if (errno == EINTR) continue;
      if (errno == EISDIR) throw InputError(name, 0, 0, "is a directory");
      throw InputError(name, 0, 0, std::string("read error: ") + std::strerror(errno));
    }
    bytes.resize(have + static_cast<std::size_t>(got));
    if (got == 0) break;
    const void* nl = ::memrchr(bytes.data() + have, '\n', static_cast<std::size_t>(got));
    if (nl != nullptr) line_start = static_cast<std::size_t>(static_cast<const char*>(nl) - bytes.data()) + 1;
    if (bytes.size() - line_start > kMaxLineBytes)
      LineTooLong(name, 1 + static_cast<long>(std::count(bytes.begin(), bytes.begin() + static_cast<long>(line_start), '\n')));
  }
  return Parse(std::move(bytes), name);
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

std::size_t Table::CellEnd(std::size_t row, std::size_t column) const noexcept {
  const Row& r = rows_[row];
  return column + 1 < header_.size() ? cell_begin_[r.first_cell + column + 1] - 1 : r.line_end;
}

std::string_view Table::Cell(std::size_t row, int column) const noexcept {
  const auto k = static_cast<std::size_t>(column);
  const std::size_t b = cell_begin_[rows_[row].first_cell + k];
  return std::string_view(bytes_.data() + b, CellEnd(row, k) - b);
}

long Table::Column(std::size_t row, int column) const noexcept {
  const Row& r = rows_[row];
  const std::size_t b = cell_begin_[r.first_cell + static_cast<std::size_t>(column)];
  return Chars(std::string_view(bytes_.data() + r.line_begin, b - r.line_begin)) + 1;
}

double Table::Number(std::size_t row, int column) const {
  const std::string_view cell = Trim(Cell(row, column));
  const auto k = static_cast<std::size_t>(column);
  if (cell.empty())
    throw InputError(name_, Line(row), Column(row, column), "empty cell in column \"" + header_[k] + "\"");
  double v = 0.0;
  const char* end = cell.data();
  const NumberStatus st = ParseNumber(cell.data(), cell.data() + cell.size(), &v, &end);
  if (st != NumberStatus::kOk || end != cell.data() + cell.size() || !std::isfinite(v))
    throw InputError(name_, Line(row), Column(row, column),
                     "column \"" + header_[k] + "\": \"" + std::string(cell) + "\" is " +
                         (st == NumberStatus::kOverflow ? "beyond the range of a double" : "not a finite number"));
  return v;
}

}  // namespace libfit::io

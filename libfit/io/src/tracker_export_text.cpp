// Tracker exports (tracker_export.hpp): the bytes decoded to UTF-8 (or from
// Windows-1252), split into lines and cells, number cells.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>

#include "libfit/io/error.hpp"
#include "tracker_export_internal.hpp"
#include "utf8.hpp"

namespace libfit::io::export_text {
namespace {

// Windows-1252 0x80..0x9F as Unicode; 0 = undefined in the code page.
constexpr char16_t kCp1252High[32] = {0x20AC, 0,      0x201A, 0x0192, 0x201E, 0x2026, 0x2020, 0x2021,
                                      0x02C6, 0x2030, 0x0160, 0x2039, 0x0152, 0,      0x017D, 0,
                                      0,      0x2018, 0x2019, 0x201C, 0x201D, 0x2022, 0x2013, 0x2014,
                                      0x02DC, 0x2122, 0x0161, 0x203A, 0x0153, 0,      0x017E, 0x0178};

void AppendUtf8(std::string& s, char32_t c) {
  if (c < 0x80) {
    s += static_cast<char>(c);
  } else if (c < 0x800) {
    s += static_cast<char>(0xC0 | (c >> 6));
    s += static_cast<char>(0x80 | (c & 0x3F));
  } else {
    s += static_cast<char>(0xE0 | (c >> 12));
    s += static_cast<char>(0x80 | ((c >> 6) & 0x3F));
    s += static_cast<char>(0x80 | (c & 0x3F));
  }
}

bool IsUtf8(std::string_view b) {
  const auto* p = reinterpret_cast<const unsigned char*>(b.data());
  const auto* e = p + b.size();
  while (p < e) {
    const int n = internal::Utf8SequenceLength(p, e);
    if (n == 0) return false;
    p += n;
  }
  return true;
}

}  // namespace

long Chars(std::string_view s) {
  long n = 0;
  for (char c : s) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  return n;
}


// Decodes the bytes to UTF-8 (a NUL byte or a byte Windows-1252 leaves
// undefined is an error at its line and column).
Text Decode(std::string_view b, const std::string& name) {
  Text t;
  if (b.size() >= 3 && b.compare(0, 3, "\xEF\xBB\xBF") == 0) {
    b.remove_prefix(3);
    t.encoding = "utf-8 (BOM)";
  } else {
    t.encoding = IsUtf8(b) ? "utf-8" : "windows-1252";
  }
  const bool cp1252 = t.encoding == "windows-1252";
  t.utf8.reserve(b.size() + (cp1252 ? b.size() / 8 : 0));
  long line = 1, col = 1;
  const auto* p = reinterpret_cast<const unsigned char*>(b.data());
  const auto* e = p + b.size();
  while (p < e) {
    const unsigned c = *p;
    if (c == 0) throw InputError(name, line, col, "NUL byte: not a text file");
    if (c == '\n') {
      ++line, col = 1;
      t.utf8 += '\n';
      ++p;
      continue;
    }
    if (!cp1252) {
      const int n = internal::Utf8SequenceLength(p, e);
      if (n == 0) throw InputError(name, line, col, "invalid UTF-8 after a UTF-8 byte-order mark");
      t.utf8.append(reinterpret_cast<const char*>(p), static_cast<std::size_t>(n));
      p += n;
    } else {
      if (c < 0x80) t.utf8 += static_cast<char>(c);
      else if (c < 0xA0) {
        const char16_t u = kCp1252High[c - 0x80];
        if (u == 0) {
          static const char* hex = "0123456789ABCDEF";
          throw InputError(name, line, col,
                           std::string("byte 0x") + hex[c >> 4] + hex[c & 15] +
                               " is neither UTF-8 nor a Windows-1252 character");
        }
        AppendUtf8(t.utf8, u);
      } else {
        AppendUtf8(t.utf8, c);
      }
      ++p;
    }
    ++col;
  }
  return t;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

namespace {

// Splits a line at sep; a cell starting with '"' runs to the closing quote
// ("" is a quote inside).
std::vector<Cell> SplitCells(std::string_view s, char sep, const std::string& name, long line) {
  std::vector<Cell> out;
  std::size_t i = 0;
  for (;;) {
    Cell c;
    c.col = Chars(s.substr(0, i)) + 1;
    std::size_t j = i;
    while (j < s.size() && (s[j] == ' ' || s[j] == '\t')) ++j;
    if (j < s.size() && s[j] == '"') {
      ++j;
      for (;;) {
        if (j >= s.size()) throw InputError(name, line, c.col, "unterminated quoted cell");
        if (s[j] == '"') {
          if (j + 1 < s.size() && s[j + 1] == '"') {
            c.text += '"';
            j += 2;
            continue;
          }
          ++j;
          break;
        }
        c.text += s[j++];
      }
      while (j < s.size() && (s[j] == ' ' || s[j] == '\t')) ++j;
      if (j < s.size() && s[j] != sep)
        throw InputError(name, line, Chars(s.substr(0, j)) + 1, "text after a quoted cell");
    } else {
      j = i;
      while (j < s.size() && s[j] != sep) ++j;
      c.text = std::string(s.substr(i, j - i));
    }
    out.push_back(std::move(c));
    if (j >= s.size()) break;
    i = j + 1;
  }
  return out;
}

}  // namespace

Table Tabulate(const std::string& utf8, const std::string& name, bool* crlf) {
  Table t;
  t.name = name;
  std::vector<std::pair<long, std::string_view>> raw;
  std::string_view all(utf8);
  long n = 0;
  std::size_t pos = 0;
  while (pos < all.size()) {
    std::size_t eol = all.find('\n', pos);
    if (eol == std::string_view::npos) eol = all.size();
    std::string_view l = all.substr(pos, eol - pos);
    if (!l.empty() && l.back() == '\r') {
      l.remove_suffix(1);
      *crlf = true;
    }
    ++n;
    pos = eol + 1;
    const std::string_view tr = Trim(l);
    if (tr.empty() || tr.front() == '#') continue;
    raw.emplace_back(n, l);
  }
  if (raw.empty()) throw InputError(name, 1, 1, "empty export: no header line");
  const std::string_view first = raw.front().second;
  // Separator from the first line: ',' unless it has none and has ';' or a tab.
  if (first.find(',') == std::string_view::npos) {
    if (first.find(';') != std::string_view::npos) t.sep = ';';
    else if (first.find('\t') != std::string_view::npos) t.sep = '\t';
  }
  for (const auto& [num, text] : raw) {
    Line l;
    l.number = num;
    l.text = text;
    l.cells = SplitCells(text, t.sep, name, num);
    t.lines.push_back(std::move(l));
  }
  return t;
}

// A number cell (decimal comma accepted with ';' separators). False if not a finite number.
bool ParseNumber(std::string_view cell, char sep, double* v, int* decimals) {
  std::string_view s = Trim(cell);
  if (s.empty()) return false;
  std::string tmp;
  if (sep != ',' && s.find(',') != std::string_view::npos) {
    tmp.assign(s);
    std::replace(tmp.begin(), tmp.end(), ',', '.');
    s = tmp;
  }
  const char* b = s.data();
  const char* e = b + s.size();
  if (*b == '+' && e - b > 1 && b[1] != '-' && b[1] != '+') ++b;
  auto r = std::from_chars(b, e, *v);
  if (r.ec != std::errc() || r.ptr != e || !std::isfinite(*v)) return false;
  if (decimals) {
    const auto dot = s.find('.');
    const auto exp = s.find_first_of("eE");
    *decimals = dot == std::string_view::npos ? 0 : static_cast<int>((exp == std::string_view::npos ? s.size() : exp) - dot - 1);
  }
  return true;
}

}  // namespace libfit::io::export_text

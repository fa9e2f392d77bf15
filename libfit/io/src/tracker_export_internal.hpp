// Internals of the tracker-export reader (tracker_export.hpp), shared by
// its files: text decoding and tabulation (tracker_export_text.cpp), header
// names and units (tracker_export_units.cpp), format recognition
// (tracker_export_format.cpp); the row readers are tracker_export.cpp.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "libfit/io/tracker_export.hpp"

namespace libfit::io::export_text {

struct Text {
  std::string utf8;
  std::string encoding;
  bool crlf = false;
};

// Decodes the bytes to UTF-8 (a NUL byte or a byte Windows-1252 leaves
// undefined is an error at its line and column).
Text Decode(std::string_view b, const std::string& name);

std::string_view Trim(std::string_view s);

// Characters (UTF-8 code points) in s: error columns count them.
long Chars(std::string_view s);

struct Cell {
  std::string text;  // unquoted, not trimmed
  long col = 1;      // 1-based character column of the cell's first character
};

struct Line {
  long number = 0;
  std::string_view text;
  std::vector<Cell> cells;
};

struct Table {
  std::string name;
  char sep = ',';
  std::vector<Line> lines;  // non-blank, non-comment lines; [0] = first (header or data)
};

// The non-blank, non-comment lines of the decoded text split into cells
// (separator from the first line); *crlf set when a line ends in CR LF.
Table Tabulate(const std::string& utf8, const std::string& name, bool* crlf);

// A number cell (decimal comma accepted with ';' separators). False if not a finite number.
bool ParseNumber(std::string_view cell, char sep, double* v, int* decimals = nullptr);

std::string Lower(std::string_view s);
// "Image  RMS" -> "Image RMS" (internal blanks collapsed).
std::string Collapse(std::string_view s);
// Splits "X  [mm]" into ("X", "mm"); no brackets: ("X", "").
std::pair<std::string, std::string> NameUnit(std::string_view cell);
// mm per unit of length; 0 when unknown.
double LengthScale(const std::string& unit);
// A channel-name-safe token: letters, digits and '_' kept, others '_',
// units spelled out (% -> pct, degree sign dropped, micro -> u).
std::string Token(std::string_view s);
// X/Y/Z header name with an optional unit: "X", "X [mm]", "X (m)", "X_mm".
bool AxisName(std::string_view cell, char* axis, double* scale);

// The format of a tabulated export from its first line (DetectExportFormat).
ExportFormat DetectFromTable(const Table& t);

}  // namespace libfit::io::export_text

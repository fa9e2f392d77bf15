// Tracker exports (tracker_export.hpp): header names, units and their
// conversion to the toolkit's (mm), channel-name tokens.
#include <cctype>
#include <string>

#include "tracker_export_internal.hpp"

namespace libfit::io::export_text {

std::string Lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

// "Image  RMS" -> "Image RMS" (internal blanks collapsed).
std::string Collapse(std::string_view s) {
  std::string o;
  for (char c : Trim(s)) {
    if (c == ' ' || c == '\t') {
      if (!o.empty() && o.back() != ' ') o += ' ';
    } else {
      o += c;
    }
  }
  return o;
}

// Splits "X  [mm]" into ("X", "mm"); no brackets: ("X", "").
std::pair<std::string, std::string> NameUnit(std::string_view cell) {
  std::string_view s = Trim(cell);
  if (!s.empty() && s.back() == ']') {
    const auto open = s.rfind('[');
    if (open != std::string_view::npos)
      return {Collapse(s.substr(0, open)), std::string(Trim(s.substr(open + 1, s.size() - open - 2)))};
  }
  return {Collapse(s), ""};
}

// mm per unit of length; 0 when unknown.
double LengthScale(const std::string& unit) {
  const std::string u = Lower(unit);
  if (u == "mm") return 1.0;
  if (u == "m") return 1000.0;
  if (u == "cm") return 10.0;
  if (u == "in" || u == "inch" || u == "\"") return 25.4;
  if (u == "ft") return 304.8;
  if (u == "um" || u == "\xC2\xB5m" || u == "\xCE\xBCm") return 1e-3;  // micro sign or Greek mu
  return 0.0;
}

// A channel-name-safe token: letters, digits and '_' kept, others '_',
// units spelled out (% -> pct, degree sign dropped, micro -> u).
std::string Token(std::string_view s) {
  std::string o;
  std::string_view t = Trim(s);
  for (std::size_t i = 0; i < t.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(t[i]);
    if (std::isalnum(c)) {
      o += static_cast<char>(c);
    } else if (c == '%') {
      o += "pct";
    } else if (c == 0xC2 && i + 1 < t.size() && static_cast<unsigned char>(t[i + 1]) == 0xB0) {
      ++i;  // degree sign
    } else if ((c == 0xC2 && i + 1 < t.size() && static_cast<unsigned char>(t[i + 1]) == 0xB5) ||
               (c == 0xCE && i + 1 < t.size() && static_cast<unsigned char>(t[i + 1]) == 0xBC)) {
      ++i;
      o += 'u';
    } else if (c >= 0x80) {
      // other non-ASCII: dropped
    } else if (!o.empty() && o.back() != '_') {
      o += '_';
    }
  }
  while (!o.empty() && o.back() == '_') o.pop_back();
  return o;
}

// X/Y/Z header name with an optional unit: "X", "X [mm]", "X (m)", "X_mm".
bool AxisName(std::string_view cell, char* axis, double* scale) {
  auto [nm, unit] = NameUnit(cell);
  std::string n = nm;
  if (unit.empty() && n.size() > 2 && n.back() == ')') {
    const auto open = n.rfind('(');
    if (open != std::string::npos) {
      unit = std::string(Trim(std::string_view(n).substr(open + 1, n.size() - open - 2)));
      n = std::string(Trim(std::string_view(n).substr(0, open)));
    }
  }
  if (unit.empty() && n.size() > 2 && n[1] == '_') {
    unit = n.substr(2);
    n = n.substr(0, 1);
  }
  const std::string k = Lower(n);
  if (k != "x" && k != "y" && k != "z") return false;
  *axis = k[0];
  *scale = unit.empty() ? 1.0 : LengthScale(unit);
  return true;
}

}  // namespace libfit::io::export_text

#include "libfit/plot/number_format.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <regex>

namespace libfit::plot::fmt {
namespace {

constexpr const char* kNa = "n/a";

std::string Printf(const char* f, int prec, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, prec, v);
  std::string s = b;
  // "-0.000" is zero.
  if (s.front() == '-' && s.find_first_not_of("-0.") == std::string::npos) s.erase(0, 1);
  return s;
}

bool EndsWith(std::string_view s, std::string_view t) { return s.size() >= t.size() && s.substr(s.size() - t.size()) == t; }

bool IsUncertaintyKey(std::string_view k) {
  return k.find("std_error") != std::string_view::npos || k.find("_se_") != std::string_view::npos ||
         EndsWith(k, "_se") || k.find("sigma") != std::string_view::npos || k.find("_std_") != std::string_view::npos;
}

}  // namespace

std::string Fixed(double v, int decimals) {
  if (!std::isfinite(v)) return kNa;
  return Printf("%.*f", decimals < 0 ? 0 : decimals, v);
}

std::string Mm(double v) { return Fixed(v, 3); }

std::string MmUnit(double v) { return std::isfinite(v) ? Mm(v) + " mm" : kNa; }

int SeDecimals(double se) {
  if (!std::isfinite(se) || se <= 0.0) return 0;
  int e = static_cast<int>(std::floor(std::log10(se)));
  // Rounding to two digits may carry into a new decade (0.0996 -> 0.10).
  const double r = std::round(se / std::pow(10.0, e - 1)) * std::pow(10.0, e - 1);
  e = static_cast<int>(std::floor(std::log10(r)));
  return 1 - e;
}

std::string Se(double se) {
  if (!std::isfinite(se) || se < 0.0) return kNa;
  if (se == 0.0) return "0";
  const int d = SeDecimals(se);
  if (d >= 0) return Printf("%.*f", d, se);
  const double unit = std::pow(10.0, -d);
  return Printf("%.*f", 0, std::round(se / unit) * unit);
}

std::string ValueAtSe(double value, double se, int max_decimals) {
  if (!std::isfinite(value)) return kNa;
  if (!std::isfinite(se) || se <= 0.0) return General(value);
  const int d = std::min(SeDecimals(se), std::clamp(max_decimals, 0, 15));
  if (d >= 0) return Printf("%.*f", d, value);
  const double unit = std::pow(10.0, -d);
  return Printf("%.*f", 0, std::round(value / unit) * unit);
}

std::string Ratio(double v) {
  if (!std::isfinite(v)) return kNa;
  if (v >= 0) return Se(v);
  std::string s = Se(-v);  // insert, not "-" + std::string&& (a GCC 12 -Wrestrict false positive)
  s.insert(s.begin(), '-');
  return s;
}

std::string Count(long long n) {
  const std::string digits = std::to_string(n < 0 ? -n : n);
  std::string out = n < 0 ? "-" : "";
  if (digits.size() < 5) return out + digits;
  for (std::size_t i = 0; i < digits.size(); ++i) {
    if (i > 0 && (digits.size() - i) % 3 == 0) out += "\u202f";
    out += digits[i];
  }
  return out;
}

std::string General(double v) {
  if (!std::isfinite(v)) return kNa;
  if (v == 0.0) return "0";
  const double a = std::abs(v);
  if (a >= 1e4 && a < 1e6) return Printf("%.*f", 0, v);
  if (a >= 1e-4 && a < 1e4) return Printf("%.*g", 4, v);
  return Printf("%.*g", 3, v);
}

std::string Percent(double fraction) {
  if (!std::isfinite(fraction)) return kNa;
  const double p = 100.0 * fraction;
  return Printf("%.*f", std::abs(p) < 1.0 && p != 0.0 ? 1 : 0, p) + " %";
}

std::string MmInText(const std::string& text) {
  static const std::regex kLength(R"((-?[0-9]+\.[0-9]{4,})(?= ?mm\b))");
  std::string out;
  std::size_t last = 0;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), kLength); it != std::sregex_iterator(); ++it) {
    out += text.substr(last, static_cast<std::size_t>(it->position()) - last);
    out += Mm(std::stod(it->str()));
    last = static_cast<std::size_t>(it->position() + it->length());
  }
  return out + text.substr(last);
}

std::string Json(const nlohmann::json& v, std::string_view key) {
  if (v.is_null()) return kNa;
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer()) return Count(v.get<long long>());
  if (v.is_number_unsigned()) return Count(static_cast<long long>(v.get<unsigned long long>()));
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (IsUncertaintyKey(key)) return Se(d);
    if (EndsWith(key, "_mm")) return Mm(d);
    return General(d);
  }
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    std::string s;
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + Json(v[i], key);
    return s;
  }
  // An object has no cell text; callers render it as a table.
  return std::to_string(v.size()) + " values";
}

}  // namespace libfit::plot::fmt

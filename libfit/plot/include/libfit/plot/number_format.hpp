// How the HTML report prints numbers (issue 20), in one place: the digits the
// measurement supports, not the digits a double holds.
//   lengths (mm)        3 decimals (0.001 mm; the tracker noise is micrometres)
//   standard errors     2 significant digits; the value beside one is rounded
//                       to the same decimal place (a length to 0.001 mm at most)
//   ratios              2 significant digits
//   counts              integers, thousands grouped ("14 478")
//   anything else       4 significant digits
// Non-finite values print as "n/a".
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <string_view>

namespace libfit::plot::fmt {

std::string Mm(double v);        // "0.030"
std::string MmUnit(double v);    // "0.030 mm"
std::string Se(double se);       // "0.0031", "12", "1200"
// Decimal places Se(se) prints (negative: rounded to tens, hundreds, ...).
int SeDecimals(double se);
// value at the decimals of its standard error, at most max_decimals (3 for a
// length: 0.001 mm), e.g. ValueAtSe(412.51234, 0.0031) = "412.5123".
std::string ValueAtSe(double value, double se, int max_decimals = 15);
std::string Count(long long n);  // "14 478" (U+202F narrow no-break space between groups)
std::string General(double v);   // 4 significant digits, no exponent for 1e-4 .. 1e6
std::string Fixed(double v, int decimals);
std::string Percent(double fraction);  // 0.123 -> "12 %"
std::string Ratio(double v);           // 2 significant digits: 0.91, 1.3, 1100
// A sentence of the fit (verdict, notes) with every length "0.01234 mm"
// printed as Mm: "0.012 mm". Other numbers are left as they are.
std::string MmInText(const std::string& text);

// A JSON value of REPORT.json key `key` as cell text, by the rules above:
// *_se_mm / std_error -> Se, *_mm -> Mm, integers -> Count, other reals ->
// General, booleans yes/no, null "n/a", arrays of scalars comma-separated.
// Objects and arrays of objects are not cell text: the caller makes a table.
std::string Json(const nlohmann::json& v, std::string_view key = {});

}  // namespace libfit::plot::fmt

#include "libfit/io/time_stamp.hpp"

#include <cstdio>

namespace libfit::io {
namespace {

// Days since 1970-01-01 of a proleptic Gregorian date (H. Hinnant's algorithm).
std::int64_t DaysFromCivil(std::int64_t y, int m, int d) {
  y -= m <= 2;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const std::int64_t yoe = y - era * 400;
  const std::int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const std::int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

void CivilFromDays(std::int64_t z, std::int64_t* y, int* m, int* d) {
  z += 719468;
  const std::int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const std::int64_t doe = z - era * 146097;
  const std::int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  const std::int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const std::int64_t mp = (5 * doy + 2) / 153;
  *d = static_cast<int>(doy - (153 * mp + 2) / 5 + 1);
  *m = static_cast<int>(mp < 10 ? mp + 3 : mp - 9);
  *y = yoe + era * 400 + (*m <= 2);
}

int DaysInMonth(std::int64_t y, int m) {
  static const int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  const bool leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
  return m == 2 && leap ? 29 : kDays[m - 1];
}

// A cursor over the text with small fixed-width readers.
struct Cursor {
  std::string_view s;
  std::size_t i = 0;
  bool Done() const { return i >= s.size(); }
  bool Take(char c) {
    if (i < s.size() && s[i] == c) {
      ++i;
      return true;
    }
    return false;
  }
  // Exactly `min..max` digits.
  bool Digits(int min, int max, int* value, int* count = nullptr) {
    int v = 0, n = 0;
    while (n < max && i < s.size() && s[i] >= '0' && s[i] <= '9') {
      v = v * 10 + (s[i] - '0');
      ++i, ++n;
    }
    if (count) *count = n;
    *value = v;
    return n >= min;
  }
};

bool Fail(std::string* error, const std::string& m) {
  if (error) *error = m;
  return false;
}

}  // namespace

bool ParseTimeStamp(std::string_view text, TimeStamp* out, std::string* error) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  if (!text.empty() && text.front() == '\'') text.remove_prefix(1);  // spreadsheet text marker
  const std::string expect =
      "expected a time stamp 'dd.mm.yyyy hh:mm:ss.fff' or ISO 8601 'yyyy-mm-ddThh:mm:ss.fff'";
  if (text.empty()) return Fail(error, "empty time stamp; " + expect);
  Cursor c{text};
  int a = 0, b = 0, y = 0, n = 0;
  int year = 0, month = 0, day = 0;
  if (!c.Digits(1, 4, &a, &n)) return Fail(error, expect);
  if (n == 4 && c.Take('-')) {  // ISO
    year = a;
    if (!c.Digits(2, 2, &month) || !c.Take('-') || !c.Digits(2, 2, &day)) return Fail(error, expect);
    if (!c.Take('T') && !c.Take(' ')) return Fail(error, expect);
  } else if (n <= 2 && c.Take('.')) {  // Leica: day.month.year
    day = a;
    if (!c.Digits(1, 2, &b) || !c.Take('.') || !c.Digits(4, 4, &y)) return Fail(error, expect);
    month = b, year = y;
    if (!c.Take(' ')) return Fail(error, expect);
    while (c.Take(' ')) {
    }
  } else {
    return Fail(error, expect);
  }
  int hh = 0, mm = 0, ss = 0;
  if (!c.Digits(1, 2, &hh) || !c.Take(':') || !c.Digits(2, 2, &mm) || !c.Take(':') || !c.Digits(2, 2, &ss))
    return Fail(error, expect);
  int frac_us = 0, decimals = 0;
  if (c.Take('.') || c.Take(',')) {
    int v = 0;
    if (!c.Digits(1, 6, &v, &decimals)) return Fail(error, "no digits after the seconds' decimal point");
    frac_us = v;
    for (int k = decimals; k < 6; ++k) frac_us *= 10;
    if (!c.Done() && c.s[c.i] >= '0' && c.s[c.i] <= '9') return Fail(error, "more than 6 decimals of a second");
  }
  bool zone = false;
  int zone_min = 0;
  if (c.Take('Z')) {
    zone = true;
  } else if (!c.Done() && (c.s[c.i] == '+' || c.s[c.i] == '-')) {
    const int sign = c.s[c.i] == '-' ? -1 : 1;
    ++c.i;
    int zh = 0, zm = 0;
    if (!c.Digits(2, 2, &zh)) return Fail(error, "bad zone offset (expected +hh:mm)");
    c.Take(':');
    if (!c.Digits(2, 2, &zm)) return Fail(error, "bad zone offset (expected +hh:mm)");
    if (zh > 23 || zm > 59) return Fail(error, "zone offset out of range");
    zone = true;
    zone_min = sign * (zh * 60 + zm);
  }
  if (!c.Done()) return Fail(error, "unexpected text after the time stamp; " + expect);
  if (month < 1 || month > 12) return Fail(error, "month " + std::to_string(month) + " out of range");
  if (day < 1 || day > DaysInMonth(year, month))
    return Fail(error, "day " + std::to_string(day) + " out of range for month " + std::to_string(month));
  if (hh > 23 || mm > 59 || ss > 59) return Fail(error, "time of day out of range");
  const std::int64_t days = DaysFromCivil(year, month, day);
  std::int64_t secs = days * 86400 + hh * 3600 + mm * 60 + ss - static_cast<std::int64_t>(zone_min) * 60;
  out->us = secs * 1000000 + frac_us;
  out->has_zone = zone;
  out->decimals = decimals;
  return true;
}

std::string FormatIsoTime(const TimeStamp& t, int decimals) {
  if (decimals < 0) decimals = t.decimals;
  if (decimals > 6) decimals = 6;
  std::int64_t us = t.us;
  std::int64_t secs = us >= 0 ? us / 1000000 : -((-us + 999999) / 1000000);
  std::int64_t frac = us - secs * 1000000;
  std::int64_t days = secs >= 0 ? secs / 86400 : -((-secs + 86399) / 86400);
  std::int64_t sod = secs - days * 86400;
  std::int64_t y = 0;
  int m = 0, d = 0;
  CivilFromDays(days, &y, &m, &d);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04lld-%02d-%02dT%02d:%02d:%02d", static_cast<long long>(y), m, d,
                static_cast<int>(sod / 3600), static_cast<int>(sod / 60 % 60), static_cast<int>(sod % 60));
  std::string s = buf;
  if (decimals > 0) {
    char f[32];
    std::snprintf(f, sizeof f, "%06lld", static_cast<long long>(frac));
    s += '.';
    s.append(f, static_cast<std::size_t>(decimals));
  }
  if (t.has_zone) s += 'Z';
  return s;
}

bool SecondsBetween(const TimeStamp& a, const TimeStamp& b, double* seconds) {
  if (a.has_zone != b.has_zone) return false;
  *seconds = static_cast<double>(b.us - a.us) * 1e-6;
  return true;
}

}  // namespace libfit::io

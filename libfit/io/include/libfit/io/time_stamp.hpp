// Absolute time stamps of instrument exports and of log metadata
// (`# time_origin: 2022-10-11T15:06:48.043`): parsing, formatting and
// differences in seconds, exact to the microsecond (integer arithmetic on the
// proleptic Gregorian calendar; no time-zone database, no leap seconds).
//
// Accepted forms:
//   ISO 8601   2022-10-11T15:06:48.043  (also a space instead of 'T';
//              optional zone suffix Z, +hh:mm, -hh:mm, +hhmm)
//   Leica      '11.10.2022 15:06:48.043 (day.month.year, optional leading
//              apostrophe, the spreadsheet's text marker)
// Seconds may carry 0 to 6 decimals. A stamp without a zone is local time of
// the instrument; stamps are compared only when both have a zone or neither.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace libfit::io {

struct TimeStamp {
  std::int64_t us = 0;          // microseconds since 1970-01-01T00:00:00 of the stamp's clock (local or UTC)
  bool has_zone = false;        // a zone suffix was given (then `us` is UTC)
  int decimals = 0;             // digits of the seconds' fraction as written (for formatting back)
};

// The whole of `text` (blanks around it ignored) as an ISO 8601 or a Leica
// stamp. False (with *error: what is wrong) when it is neither or a field is
// out of range (month 13, 31 February, hour 24, ...).
bool ParseTimeStamp(std::string_view text, TimeStamp* out, std::string* error);

// ISO 8601 text: "2022-10-11T15:06:48.043" with `decimals` fraction digits
// (the stamp's own when < 0); "Z" appended for a zoned stamp.
std::string FormatIsoTime(const TimeStamp& t, int decimals = -1);

// b - a in seconds. False when one has a zone and the other not.
bool SecondsBetween(const TimeStamp& a, const TimeStamp& b, double* seconds);

}  // namespace libfit::io

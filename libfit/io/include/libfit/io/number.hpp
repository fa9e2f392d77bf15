// Numeric cells of the CSV readers (logs, pose tables): std::from_chars plus
// what it refuses but a user may write: a leading '+' ("+1200") and values
// below the smallest double, which read as 0 or a subnormal ("1e-400").
#pragma once

namespace libfit::io {

enum class NumberStatus : int {
  kOk = 0,
  kInvalid = 1,   // no number at b
  kOverflow = 2,  // beyond the double range (|v| > 1.8e308)
};

// Parses the number at the start of [b, e) (no leading blanks); *end
// receives the first byte after it. "nan" and "inf" parse (kOk, non-finite):
// the callers decide. A sign after '+' ("+-1") is kInvalid.
NumberStatus ParseNumber(const char* b, const char* e, double* value, const char** end) noexcept;

}  // namespace libfit::io

#include "libfit/io/number.hpp"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <system_error>

namespace libfit::io {

NumberStatus ParseNumber(const char* b, const char* e, double* value, const char** end) noexcept {
  const char* s = b;
  if (s < e && *s == '+') {
    ++s;
    if (s < e && (*s == '+' || *s == '-')) {
      *end = b;
      return NumberStatus::kInvalid;
    }
  }
  const auto r = std::from_chars(s, e, *value);
  *end = r.ptr;
  if (r.ec == std::errc()) return NumberStatus::kOk;
  if (r.ec != std::errc::result_out_of_range) {
    *end = b;
    return NumberStatus::kInvalid;
  }
  // Out of range: overflow, or underflow that strtod rounds to 0 / a subnormal.
  char buf[128];
  const auto n = static_cast<std::size_t>(r.ptr - s);
  if (n >= sizeof buf) {
    // Only an absurdly long mantissa gets here; its exponent sign decides.
    const char* x = s;
    while (x < r.ptr && *x != 'e' && *x != 'E') ++x;
    const bool tiny = x + 1 < r.ptr && x[1] == '-';
    if (!tiny) return NumberStatus::kOverflow;
    *value = (*s == '-') ? -0.0 : 0.0;
    return NumberStatus::kOk;
  }
  std::memcpy(buf, s, n);
  buf[n] = '\0';
  const double v = std::strtod(buf, nullptr);
  if (!std::isfinite(v)) return NumberStatus::kOverflow;
  *value = v;
  return NumberStatus::kOk;
}

}  // namespace libfit::io

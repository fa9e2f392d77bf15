// UTF-8 well-formedness (RFC 3629: no overlong forms, no surrogates, nothing
// above U+10FFFF), shared by the log reader and the tracker-export decoder.
// (The runtime's JSON parser decodes code points itself: the runtime does not
// depend on io.)
#pragma once

namespace libfit::io::internal {

// Length in bytes of the well-formed sequence at p (p < e), 0 if none.
inline int Utf8SequenceLength(const unsigned char* p, const unsigned char* e) noexcept {
  const unsigned c = *p;
  if (c < 0x80) return 1;
  int n;
  unsigned lo = 0x80, hi = 0xBF;  // allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 1;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 2;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 3;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (e - p <= n || p[1] < lo || p[1] > hi) return 0;
  for (int k = 2; k <= n; ++k)
    if ((p[k] & 0xC0) != 0x80) return 0;
  return n + 1;
}

}  // namespace libfit::io::internal

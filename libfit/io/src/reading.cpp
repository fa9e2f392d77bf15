#include "libfit/io/reading.hpp"

namespace libfit::io {
namespace {
// Main-thread bookkeeping: the readers run on the thread that handles errors.
std::string& Current() {
  static std::string s;
  return s;
}
std::string& Last() {
  static std::string s;
  return s;
}
}  // namespace

ReadingScope::ReadingScope(const std::string& path) : previous_(Current()) {
  Current() = path;
  Last() = path;
}

ReadingScope::~ReadingScope() { Current().swap(previous_); }

const char* CurrentInput() noexcept { return Current().c_str(); }
const char* LastInput() noexcept { return Last().c_str(); }

}  // namespace libfit::io

#include "libfit/io/reading.hpp"

#include <exception>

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
std::string& Failed() {
  static std::string s;
  return s;
}
}  // namespace

ReadingScope::ReadingScope(const std::string& path) : previous_(Current()), unwinding_(std::uncaught_exceptions()) {
  Current() = path;
  Last() = path;
}

ReadingScope::~ReadingScope() {
  // Left by an exception: remember the file (swaps only: no allocation while unwinding).
  if (std::uncaught_exceptions() > unwinding_ && Failed().empty()) Failed().swap(Current());
  Current().swap(previous_);
}

const char* CurrentInput() noexcept { return !Current().empty() ? Current().c_str() : Failed().c_str(); }
const char* LastInput() noexcept { return Last().c_str(); }

}  // namespace libfit::io

// Which input the process is reading, so that running out of memory anywhere
// (std::bad_alloc caught at the top of the CLI) names the file that caused it.
#pragma once

#include <string>

namespace libfit::io {

// Marks path as being read (and parsed) for the scope's lifetime; scopes nest.
// A scope left by an exception keeps its path as the input being read.
class ReadingScope {
 public:
  explicit ReadingScope(const std::string& path);
  ~ReadingScope();
  ReadingScope(const ReadingScope&) = delete;
  ReadingScope& operator=(const ReadingScope&) = delete;

 private:
  std::string previous_;
  int unwinding_;
};

// The input being read now, or whose reading an exception left ("" if none);
// the one read last. Allocation-free: safe in a std::bad_alloc handler.
const char* CurrentInput() noexcept;
const char* LastInput() noexcept;

}  // namespace libfit::io

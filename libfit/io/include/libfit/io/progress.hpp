// Progress on stderr, only when stderr is a terminal (long work: reading,
// solver iterations, folds). Rate-limited; silent in CI and pipes.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace libfit::io {

class Progress {
 public:
  Progress(std::string label, std::size_t total);  // total 0: unknown
  ~Progress();                                     // finishes the line
  void Update(std::size_t done);
  void Message(const std::string& text);           // replaces the status text
  static bool Enabled() noexcept;                  // isatty(stderr)

 private:
  std::string label_;
  std::size_t total_;
  bool enabled_;
  std::chrono::steady_clock::time_point last_;
};

}  // namespace libfit::io

#include "libfit/io/progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace libfit::io {

bool Progress::Enabled() noexcept { return ::isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::string label, std::size_t total)
    : label_(std::move(label)), total_(total), enabled_(Enabled()), last_() {}

Progress::~Progress() {
  if (enabled_) std::fprintf(stderr, "\r\033[K%s: done\n", label_.c_str());
}

void Progress::Update(std::size_t done) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (now - last_ < std::chrono::milliseconds(100)) return;
  last_ = now;
  if (total_ > 0)
    std::fprintf(stderr, "\r\033[K%s: %zu/%zu (%.0f%%)", label_.c_str(), done, total_,
                 100.0 * static_cast<double>(done) / static_cast<double>(total_));
  else
    std::fprintf(stderr, "\r\033[K%s: %zu", label_.c_str(), done);
}

void Progress::Message(const std::string& text) {
  if (!enabled_) return;
  std::fprintf(stderr, "\r\033[K%s: %s", label_.c_str(), text.c_str());
}

}  // namespace libfit::io

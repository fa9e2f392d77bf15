// Output files are written to a temporary name beside the target and renamed
// on Commit(), so a failed run never leaves a partial file or clobbers an
// existing one (contract section 3).
#pragma once

#include <fstream>
#include <string>

namespace libfit::io {

class AtomicFile {
 public:
  // Opens "<path>.tmp.<pid>.<n>" for writing; throws InputError if it cannot.
  explicit AtomicFile(std::string path);
  ~AtomicFile();  // removes the temporary file unless committed
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  std::ostream& stream() { return out_; }
  const std::string& path() const noexcept { return path_; }
  // Flushes, checks the stream, renames over path. Throws InputError on failure.
  void Commit();

 private:
  std::string path_, tmp_;
  std::ofstream out_;
  bool committed_ = false;
};

// Convenience: writes content atomically.
void WriteFileAtomic(const std::string& path, const std::string& content);

}  // namespace libfit::io

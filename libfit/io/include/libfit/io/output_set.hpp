// Every output of one command run, written as one transaction: a failed run
// leaves no output behind and never clobbers an existing file.
//
//   OutputSet out;
//   out.AddInput(log_path);       // no output may be the same file as an input
//   out.Reserve(comp_path);       // checks the target now, before the long work
//   ...
//   out.Add(comp_path) << text;   // to a temporary beside the target
//   out.Stdout() << summary;      // standard output, written by Commit()
//   out.Commit();                 // every output complete, then all renamed
//
// Regular targets are written to ".NAME.deflect-tmp.PID.N" in the target's
// directory (a symlink is followed: the file it names is replaced, the link
// stays). Commit() flushes and fsyncs every temporary, writes the direct
// targets and standard output, and only then renames the temporaries and
// fsyncs their directories. Before the first rename nothing visible has
// changed: an exception, a full disk or SIGINT/SIGTERM/SIGHUP/SIGPIPE removes
// the temporaries and the directories AddDirectory() created. Temporaries of
// a killed process (SIGKILL, power loss) are removed by the next OutputSet
// that writes into their directory once that process is gone.
//
// Special targets (a character device, a FIFO, or a link through /proc such
// as /dev/stdout or /proc/self/fd/1) are written directly, never replaced,
// and their write errors are reported (/dev/full fails). Directories, block
// devices and sockets are refused.
//
// Same file: an output that is the same file as an input or as another
// output (device and inode after resolving links; for a file not there yet,
// its resolved directory and name) is refused, naming both. Special targets
// are exempt (--out /dev/null --report /dev/null is fine).
//
// Every error is an InputError naming the path as given (CLI exit status 2).
#pragma once

#include <iosfwd>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace libfit::io {

// Marks temporaries: ".NAME" + kTempTag + "PID.N".
inline constexpr std::string_view kTempTag = ".deflect-tmp.";

class OutputSet {
 public:
  OutputSet();
  ~OutputSet();  // not committed: removes the temporaries and created directories
  OutputSet(const OutputSet&) = delete;
  OutputSet& operator=(const OutputSet&) = delete;

  // A file the run reads ("-" and missing files are ignored).
  void AddInput(const std::string& path);
  // Checks an output target without staging it: not a directory, its
  // directory exists, not the same file as an input or another output.
  void Reserve(const std::string& path);
  // Stages an output (Reserve() first if not reserved) and returns the
  // stream for its content. The reference lives as long as the set.
  std::ostream& Add(const std::string& path);
  // Creates dir and its missing parents now; removed again (if still empty)
  // when the set is not committed.
  void AddDirectory(const std::string& dir);
  // Content for standard output, written by Commit() before any rename.
  std::ostream& Stdout() { return stdout_; }

  void Commit();
  bool committed() const noexcept { return committed_; }

 private:
  struct Entry;
  Entry& Check(const std::string& path);
  std::vector<std::unique_ptr<Entry>> entries_;
  struct Input;
  std::vector<std::unique_ptr<Input>> inputs_;
  std::vector<int> dir_slots_;  // created directories (signal table slots), creation order
  std::ostringstream stdout_;
  bool committed_ = false;
};

// One-output convenience: writes content to path through an OutputSet.
void WriteFileAtomic(const std::string& path, std::string_view content);

// Temporary name for a target (exposed for tests): ".NAME.deflect-tmp.PID.N"
// in dir, NAME shortened with a hash so the name fits NAME_MAX.
std::string TempNameFor(const std::string& dir, const std::string& base, long pid, long n);

}  // namespace libfit::io

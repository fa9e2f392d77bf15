#include "libfit/io/output_set.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <mutex>
#include <set>
#include <streambuf>

#include "libfit/io/error.hpp"

namespace libfit::io {
namespace {

std::string Errno(int e) { return std::strerror(e); }

// ------------------------------------------------ signal-safe cleanup table
// The handler may only touch this fixed table: unlink()/rmdir() the paths whose
// state is kFile/kDir, then re-raise with the default action.
constexpr int kSlots = 256;
constexpr std::size_t kSlotBytes = PATH_MAX;
enum : int { kFree = 0, kFile = 1, kDir = 2, kWriting = 3 };
char g_slot_path[kSlots][kSlotBytes];
std::atomic<int> g_slot_state[kSlots];
static_assert(std::atomic<int>::is_always_lock_free, "the signal handler needs lock-free atomics");

extern "C" void RemoveTemporariesAndDie(int sig) {
  for (int i = 0; i < kSlots; ++i)
    if (g_slot_state[i].load() == kFile) ::unlink(g_slot_path[i]);
  for (int i = kSlots - 1; i >= 0; --i)
    if (g_slot_state[i].load() == kDir) ::rmdir(g_slot_path[i]);
  ::raise(sig);  // SA_RESETHAND restored the default action
}

void InstallHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    for (const int sig : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) {
      struct sigaction old {};
      if (::sigaction(sig, nullptr, &old) != 0) continue;
      // Keep an ignored signal ignored (nohup) and someone else's handler.
      if ((old.sa_flags & SA_SIGINFO) != 0 || old.sa_handler != SIG_DFL) continue;
      struct sigaction sa {};
      sa.sa_handler = RemoveTemporariesAndDie;
      sigemptyset(&sa.sa_mask);
      sa.sa_flags = SA_RESETHAND;
      ::sigaction(sig, &sa, nullptr);
    }
    // Past RLIMIT_FSIZE a write then fails with EFBIG (reported) instead of
    // the default SIGXFSZ killing the process with the temporaries left.
    struct sigaction old {};
    if (::sigaction(SIGXFSZ, nullptr, &old) == 0 && (old.sa_flags & SA_SIGINFO) == 0 && old.sa_handler == SIG_DFL)
      ::signal(SIGXFSZ, SIG_IGN);
  });
}

int Register(const std::string& path, int kind) {
  InstallHandlers();
  if (path.size() >= kSlotBytes) throw InputError(path, 0, 0, "path too long");
  for (int i = 0; i < kSlots; ++i) {
    int expected = kFree;
    if (g_slot_state[i].compare_exchange_strong(expected, kWriting)) {
      std::memcpy(g_slot_path[i], path.c_str(), path.size() + 1);
      g_slot_state[i].store(kind);
      return i;
    }
  }
  throw InputError(path, 0, 0, "too many outputs at once (at most " + std::to_string(kSlots) + ")");
}

void Release(int& slot) noexcept {
  if (slot >= 0) g_slot_state[slot].store(kFree);
  slot = -1;
}

// ------------------------------------------------ paths

std::string Dirname(const std::string& p) {
  const auto k = p.find_last_of('/');
  if (k == std::string::npos) return ".";
  if (k == 0) return "/";
  return p.substr(0, k);
}
std::string Basename(const std::string& p) {
  const auto k = p.find_last_of('/');
  return k == std::string::npos ? p : p.substr(k + 1);
}
std::string Join(const std::string& dir, const std::string& name) {
  return dir == "." ? name : (dir.back() == '/' ? dir + name : dir + "/" + name);
}
bool Realpath(const std::string& p, std::string* out) {
  char* r = ::realpath(p.c_str(), nullptr);
  if (r == nullptr) return false;
  *out = r;
  std::free(r);
  return true;
}
bool StartsWithProc(const std::string& p) { return p == "/proc" || p.rfind("/proc/", 0) == 0; }

// A symlink hop is "magic" when it lives in /proc (/proc/self/fd/1, and
// /dev/stdout, /dev/fd/N through it): its text is not a path to replace.
bool UnderProc(const std::string& p) {
  std::string dir;
  return Realpath(Dirname(p), &dir) && StartsWithProc(dir);
}

struct Target {
  std::string final_path;  // what a rename replaces (links resolved)
  bool exists = false;
  bool direct = false;     // written in place: device, FIFO, link through /proc
  bool regular = false;    // the object is (or will be) a regular file
  struct stat st {};       // of the object, when exists
};

Target Resolve(const std::string& path) {
  Target t;
  std::string cur = path;
  for (int hop = 0; hop < 40; ++hop) {
    struct stat st {};
    if (::lstat(cur.c_str(), &st) != 0) {
      const int e = errno;
      if (e != ENOENT) throw InputError(path, 0, 0, "cannot write output: " + Errno(e));
      t.final_path = cur;  // not there yet: created by the rename
      t.regular = true;
      return t;
    }
    if (S_ISLNK(st.st_mode)) {
      if (UnderProc(cur)) {
        t.direct = true;
        t.final_path = path;
        if (::stat(path.c_str(), &t.st) != 0) throw InputError(path, 0, 0, "cannot write output: " + Errno(errno));
        t.exists = true;
        t.regular = S_ISREG(t.st.st_mode);
        return t;
      }
      char buf[PATH_MAX];
      const ssize_t n = ::readlink(cur.c_str(), buf, sizeof buf - 1);
      if (n < 0) throw InputError(path, 0, 0, "cannot read symbolic link " + cur + ": " + Errno(errno));
      const std::string to(buf, static_cast<std::size_t>(n));
      cur = !to.empty() && to[0] == '/' ? to : Join(Dirname(cur), to);
      continue;
    }
    t.final_path = cur;
    t.exists = true;
    t.st = st;
    if (S_ISDIR(st.st_mode)) throw InputError(path, 0, 0, "is a directory, not a file to write");
    if (S_ISBLK(st.st_mode)) throw InputError(path, 0, 0, "is a block device: refusing to write it");
    if (S_ISSOCK(st.st_mode)) throw InputError(path, 0, 0, "is a socket: cannot write it");
    t.regular = S_ISREG(st.st_mode);
    t.direct = S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode);
    return t;
  }
  throw InputError(path, 0, 0, "too many levels of symbolic links");
}

// ------------------------------------------------ temporaries

// 64-bit FNV-1a, for shortening long names.
std::uint64_t Fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

// Stale temporaries of processes that are gone, once per directory per process.
void RemoveStaleTemporaries(const std::string& dir) {
  static std::mutex mu;
  static std::set<std::string> done;
  std::string key;
  if (!Realpath(dir, &key)) return;
  {
    std::lock_guard<std::mutex> lock(mu);
    if (!done.insert(key).second) return;
  }
  DIR* d = ::opendir(dir.c_str());
  if (d == nullptr) return;
  const long self = static_cast<long>(::getpid());
  while (const dirent* e = ::readdir(d)) {
    const std::string name = e->d_name;
    if (name.size() < 2 || name[0] != '.') continue;
    const auto tag = name.rfind(kTempTag);
    if (tag == std::string::npos || tag == 0) continue;
    // "PID.N" after the tag, digits only.
    const std::string rest = name.substr(tag + kTempTag.size());
    const auto dot = rest.find('.');
    if (dot == std::string::npos || dot == 0 || dot + 1 == rest.size()) continue;
    if (rest.find_first_not_of("0123456789.") != std::string::npos || rest.find('.', dot + 1) != std::string::npos)
      continue;
    const long pid = std::strtol(rest.substr(0, dot).c_str(), nullptr, 10);
    if (pid <= 0 || pid == self) continue;
    if (::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH) continue;  // alive (or not ours to judge)
    const std::string p = Join(dir, name);
    struct stat st {};
    if (::lstat(p.c_str(), &st) == 0 && S_ISREG(st.st_mode)) ::unlink(p.c_str());
  }
  ::closedir(d);
}

// An output stream over a file descriptor that remembers the first errno.
class FdBuf : public std::streambuf {
 public:
  explicit FdBuf(int fd) : fd_(fd), buf_(1 << 16) { setp(buf_.data(), buf_.data() + buf_.size()); }
  int error() const noexcept { return err_; }
  bool Drain() {
    const char* p = pbase();
    std::size_t n = static_cast<std::size_t>(pptr() - pbase());
    setp(buf_.data(), buf_.data() + buf_.size());
    while (n > 0 && err_ == 0) {
      const ssize_t w = ::write(fd_, p, n);
      if (w < 0) {
        if (errno == EINTR) continue;
        err_ = errno;
        break;
      }
      p += w;
      n -= static_cast<std::size_t>(w);
    }
    return err_ == 0;
  }

 protected:
  int_type overflow(int_type ch) override {
    if (!Drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }
  int sync() override { return Drain() ? 0 : -1; }

 private:
  int fd_;
  std::vector<char> buf_;
  int err_ = 0;
};

std::string WriteFailed(int e) {
  std::string m = "write failed: " + Errno(e);
  if (e == EFBIG) m += " (the file size limit, ulimit -f)";
  return m;
}

}  // namespace

std::string TempNameFor(const std::string& dir, const std::string& base, long pid, long n) {
  const std::string suffix = std::string(kTempTag) + std::to_string(pid) + "." + std::to_string(n);
  std::string name = base;
  const std::size_t room = NAME_MAX - 1 - suffix.size();  // 1: the leading dot
  if (name.size() > room) {
    char h[24];
    std::snprintf(h, sizeof h, "~%016llx", static_cast<unsigned long long>(Fnv1a(base)));
    std::size_t keep = room - std::strlen(h);
    while (keep > 0 && (static_cast<unsigned char>(name[keep]) & 0xC0) == 0x80) --keep;  // whole UTF-8 characters
    name = name.substr(0, keep) + h;
  }
  return Join(dir, "." + name + suffix);
}

struct OutputSet::Input {
  std::string path;
  dev_t dev;
  ino_t ino;
};

struct OutputSet::Entry {
  std::string path;        // as given (messages)
  Target target;
  std::string dir;         // directory of target.final_path
  std::string identity;    // resolved directory + name, for a target not there yet
  std::string tmp;         // temporary ("" for a direct target)
  int fd = -1;
  int slot = -1;
  bool staged = false;
  std::unique_ptr<FdBuf> buf;
  std::unique_ptr<std::ostream> os;
};

OutputSet::OutputSet() = default;

OutputSet::~OutputSet() {
  for (auto& e : entries_) {
    if (e->fd >= 0) ::close(e->fd);
    if (!committed_ && !e->tmp.empty() && e->slot >= 0) ::unlink(e->tmp.c_str());
    Release(e->slot);
  }
  for (auto it = dir_slots_.rbegin(); it != dir_slots_.rend(); ++it) {
    if (!committed_) ::rmdir(g_slot_path[*it]);
    Release(*it);
  }
}

void OutputSet::AddInput(const std::string& path) {
  if (path.empty() || path == "-") return;
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0 || S_ISCHR(st.st_mode)) return;
  inputs_.push_back(std::make_unique<Input>(Input{path, st.st_dev, st.st_ino}));
}

OutputSet::Entry& OutputSet::Check(const std::string& path) {
  if (committed_) throw std::logic_error("OutputSet: already committed");
  if (path.empty()) throw InputError("", 0, 0, "empty output file name");
  auto e = std::make_unique<Entry>();
  e->path = path;
  e->target = Resolve(path);
  const Target& t = e->target;
  if (!t.direct) {
    e->dir = Dirname(t.final_path);
    struct stat ds {};
    if (::stat(e->dir.c_str(), &ds) != 0 || !S_ISDIR(ds.st_mode))
      throw InputError(path, 0, 0, "cannot write output: directory " + e->dir + " does not exist");
    if (!t.exists) {
      std::string rd;
      if (!Realpath(e->dir, &rd)) throw InputError(path, 0, 0, "cannot write output: " + Errno(errno));
      e->identity = Join(rd, Basename(t.final_path));
    }
    for (const auto& in : inputs_)
      if (t.exists && in->dev == t.st.st_dev && in->ino == t.st.st_ino)
        throw InputError(path, 0, 0, "is the same file as the input " + in->path + ": refusing to overwrite it");
    for (const auto& o : entries_) {
      if (o->target.direct) continue;
      const bool same = t.exists ? (o->target.exists && o->target.st.st_dev == t.st.st_dev && o->target.st.st_ino == t.st.st_ino)
                                 : (!o->target.exists && o->identity == e->identity);
      if (same) throw InputError(path, 0, 0, "is the same file as the output " + o->path + ": each output needs its own file");
    }
  }
  entries_.push_back(std::move(e));
  return *entries_.back();
}

void OutputSet::Reserve(const std::string& path) { Check(path); }

std::ostream& OutputSet::Add(const std::string& path) {
  Entry* found = nullptr;
  for (auto& e : entries_)
    if (e->path == path && !e->staged) found = e.get();
  Entry& e = found ? *found : Check(path);
  const Target& t = e.target;
  if (t.direct) {
    InstallHandlers();  // SIGXFSZ, SIGPIPE as for files
    // O_APPEND: a regular file behind /dev/stdout keeps what the shell's >> had.
    e.fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY | (t.regular ? O_APPEND : 0));
    if (e.fd < 0) throw InputError(path, 0, 0, "cannot write output: " + Errno(errno));
  } else {
    RemoveStaleTemporaries(e.dir);
    static std::atomic<long> counter{0};
    e.tmp = TempNameFor(e.dir, Basename(t.final_path), static_cast<long>(::getpid()), counter++);
    e.slot = Register(e.tmp, kFile);
    e.fd = ::open(e.tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (e.fd < 0) {
      const int err = errno;
      Release(e.slot);
      throw InputError(path, 0, 0, "cannot create a temporary file in " + e.dir + ": " + Errno(err));
    }
    if (t.exists) (void)::fchmod(e.fd, t.st.st_mode & 07777);  // the replacement keeps the old mode
  }
  e.buf = std::make_unique<FdBuf>(e.fd);
  e.os = std::make_unique<std::ostream>(e.buf.get());
  e.staged = true;
  return *e.os;
}

void OutputSet::AddDirectory(const std::string& dir) {
  if (dir.empty()) throw InputError("", 0, 0, "empty directory name");
  std::vector<std::string> missing;
  for (std::string p = dir;; p = Dirname(p)) {
    struct stat st {};
    if (::stat(p.c_str(), &st) == 0) {
      if (!S_ISDIR(st.st_mode)) throw InputError(dir, 0, 0, p + " exists and is not a directory");
      break;
    }
    if (errno != ENOENT) throw InputError(dir, 0, 0, "cannot create directory: " + Errno(errno));
    missing.push_back(p);
    if (p == "." || p == "/") break;
  }
  for (auto it = missing.rbegin(); it != missing.rend(); ++it) {
    const int slot = Register(*it, kDir);
    if (::mkdir(it->c_str(), 0777) != 0) {
      const int err = errno;
      int s = slot;
      Release(s);
      throw InputError(dir, 0, 0, "cannot create directory " + *it + ": " + Errno(err));
    }
    dir_slots_.push_back(slot);
  }
}

void OutputSet::Commit() {
  if (committed_) throw std::logic_error("OutputSet: already committed");
  // 1. Every output complete and on disk.
  for (auto& e : entries_) {
    if (!e->staged) continue;
    e->os->flush();
    e->buf->Drain();
    if (e->buf->error() != 0) throw InputError(e->path, 0, 0, WriteFailed(e->buf->error()));
    if (e->target.regular && ::fsync(e->fd) != 0 && errno != EINVAL && errno != EROFS)
      throw InputError(e->path, 0, 0, WriteFailed(errno));
    const int fd = e->fd;
    e->fd = -1;
    if (::close(fd) != 0 && errno != EINTR) throw InputError(e->path, 0, 0, WriteFailed(errno));
  }
  // 2. Standard output.
  const std::string text = stdout_.str();
  if (!text.empty()) {
    errno = 0;
    std::cout.write(text.data(), static_cast<std::streamsize>(text.size()));
    std::cout.flush();
    if (!std::cout || std::fflush(stdout) != 0 || std::ferror(stdout))
      throw InputError("<stdout>", 0, 0, WriteFailed(errno != 0 ? errno : EIO));
  }
  // 3. Rename into place, then make the renames durable.
  std::set<std::string> dirs;
  for (auto& e : entries_) {
    if (!e->staged || e->target.direct) continue;
    if (::rename(e->tmp.c_str(), e->target.final_path.c_str()) != 0)
      throw InputError(e->path, 0, 0, "cannot rename the output into place: " + Errno(errno));
    Release(e->slot);
    dirs.insert(e->dir);
  }
  committed_ = true;
  for (const auto& d : dirs) {
    const int fd = ::open(d.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0) continue;
    (void)::fsync(fd);  // best effort: the outputs are already in place
    ::close(fd);
  }
}

void WriteFileAtomic(const std::string& path, std::string_view content) {
  OutputSet out;
  out.Add(path).write(content.data(), static_cast<std::streamsize>(content.size()));
  out.Commit();
}

}  // namespace libfit::io

#include "libfit/io/reader.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdint>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <memory>
#include <stdexcept>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "libfit/io/error.hpp"
#include "libfit/io/number.hpp"
#include "libfit/io/reading.hpp"
#include "libfit/io/sha256.hpp"
#include "utf8.hpp"

namespace libfit::io {

const char* ToString(LogKind k) noexcept {
  switch (k) {
    case LogKind::kCombined: return "combined";
    case LogKind::kTracker: return "tracker";
    case LogKind::kController: return "controller";
  }
  return "unknown";
}

bool ReadOptions::IsValid(std::string* error) const {
  if (block_bytes < 4096) {
    if (error) *error = "ReadOptions::block_bytes must be >= 4096";
    return false;
  }
  if (max_line_bytes < 1) {
    if (error) *error = "ReadOptions::max_line_bytes must be >= 1";
    return false;
  }
  return true;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

enum class Role : std::uint8_t { kT, kZ, kTheta, kX, kTT, kXm, kYm, kZm, kStation, kValid, kComp, kExtra };

struct Column {
  Role role;
  std::vector<double>* dst = nullptr;  // numeric destination (not station/valid)
};

// Large columns: ask for transparent huge pages (advisory; the kernel may
// refuse). Faulting in fresh column memory 4 KiB at a time costs as much as
// parsing on a busy VM.
void HugePages(const void* p, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = std::uintptr_t{1} << 21;
  if (bytes < 4 * kHuge) return;
  const auto a = (reinterpret_cast<std::uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1);
  const auto b = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(kHuge - 1);
  if (b > a) ::madvise(reinterpret_cast<void*>(a), b - a, MADV_HUGEPAGE);
}

inline bool IsSpace(char c) { return c == ' ' || c == '\t'; }

// First byte of [p, e) that does not start a well-formed UTF-8 sequence
// (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF), or
// nullptr if the whole range is valid. Used on text the reader keeps (header,
// comments/metadata), not on numeric cells.
const char* InvalidUtf8(const char* p, const char* e) {
  const auto* s = reinterpret_cast<const unsigned char*>(p);
  const auto* end = reinterpret_cast<const unsigned char*>(e);
  while (s < end) {
    const int n = internal::Utf8SequenceLength(s, end);
    if (n == 0) return reinterpret_cast<const char*>(s);
    s += n;
  }
  return nullptr;
}

std::string Hex(unsigned char c) {
  const char* d = "0123456789ABCDEF";
  return std::string("0x") + d[c >> 4] + d[c & 15];
}

std::string Shortest(double v) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

class Parser {
 public:
  Parser(const std::string& name, const ReadOptions& options) : name_(name), opt_(options) {
    log_.path = name;
  }

  void SetSizeHint(std::size_t bytes) { size_hint_ = bytes; }

  // Parses the complete lines in [p, end) (and the last, unterminated one if
  // final); returns the first byte not consumed.
  const char* Consume(const char* p, const char* end, bool final) {
    const std::size_t max = opt_.max_line_bytes;
    while (p < end) {
      // Search at most one line's worth: a file without line breaks is refused
      // after max_line_bytes, not read whole.
      const std::size_t span = std::min(static_cast<std::size_t>(end - p), max + 1);
      const char* nl = static_cast<const char*>(std::memchr(p, '\n', span));
      if (nl == nullptr) {
        if (span > max) LineTooLong(p);
        if (!final) return p;
        consumed_ += static_cast<std::size_t>(end - p);
        Line(p, end);
        return end;
      }
      consumed_ += static_cast<std::size_t>(nl + 1 - p);
      Line(p, nl);
      p = nl + 1;
    }
    return p;
  }

  Log Finish(ReadSummary* summary) {
    if (!header_done_) Fail(1, 1, "empty log: no header line");
    if (log_.t_s.empty()) Fail(header_line_, 1, "header only: no data rows");
    sum_.lines = static_cast<std::size_t>(line_no_);
    sum_.rows = log_.t_s.size();
    sum_.missing_measurements = sum_.invalid_rows + sum_.empty_xyz_rows;
    if (summary != nullptr) *summary = sum_;
    return std::move(log_);
  }

  ReadSummary& summary() { return sum_; }
  Log& log() { return log_; }

 private:
  [[noreturn]] void Fail(long line, long col, const std::string& msg) const {
    throw InputError(name_, line, col, msg);
  }
  // 1-based character column of `at` in the line starting at `b` (UTF-8 aware).
  static long CharColumn(const char* b, const char* at) {
    long col = 1;
    for (const char* p = b; p < at; ++p)
      if ((static_cast<unsigned char>(*p) & 0xC0) != 0x80) ++col;
    return col;
  }
  [[noreturn]] void FailAt(const char* b, const char* at, const std::string& msg) const {
    Fail(line_no_, CharColumn(b, at), msg);
  }
  [[noreturn]] void LineTooLong(const char* b) const {
    const bool binary = std::memchr(b, '\0', std::min<std::size_t>(opt_.max_line_bytes, 4096)) != nullptr;
    Fail(line_no_ + 1, 1,
         "line longer than " + std::to_string(opt_.max_line_bytes) + " bytes (the longest a log line may be)" +
             (binary ? "; NUL bytes: not a text file" : ""));
  }
  // The text of the field starting at f (up to the next comma), for messages.
  static std::string FieldText(const char* f, const char* e) {
    const char* q = f;
    while (q < e && *q != ',') ++q;
    std::string s(f, q);
    if (s.size() > 40) s = s.substr(0, 40) + "...";
    return s;
  }

  void Line(const char* b, const char* e) {
    ++line_no_;
    if (e > b && e[-1] == '\r') {
      --e;
      sum_.crlf = true;
    }
    if (const char* cr = static_cast<const char*>(std::memchr(b, '\r', static_cast<std::size_t>(e - b))))
      FailAt(b, cr,
             "carriage return inside a line: the file's line breaks are CR only (classic Mac); "
             "convert it to LF or CRLF line endings");
    if (line_no_ == 1 && e - b >= 3 && static_cast<unsigned char>(b[0]) == 0xEF &&
        static_cast<unsigned char>(b[1]) == 0xBB && static_cast<unsigned char>(b[2]) == 0xBF) {
      b += 3;
      sum_.bom = true;
    }
    const char* q = b;
    while (q < e && IsSpace(*q)) ++q;
    if (q == e) {
      ++sum_.blank_lines;
      return;
    }
    if (*q == '#') {
      Comment(b, q + 1, e);
      return;
    }
    if (!header_done_) {
      Header(b, e);
      return;
    }
    Row(b, e);
  }

  // Rejects invalid UTF-8 in [b, e) (a whole header or comment line).
  void CheckUtf8(const char* b, const char* e, const char* what) const {
    if (const char* bad = InvalidUtf8(b, e))
      FailAt(b, bad, std::string("invalid UTF-8 (byte ") + Hex(static_cast<unsigned char>(*bad)) + ") in " + what +
                         "; the log must be UTF-8");
  }

  void Comment(const char* b, const char* p, const char* e) {
    ++sum_.comment_lines;
    CheckUtf8(b, e, "a comment line");
    while (p < e && IsSpace(*p)) ++p;
    const char* k = p;
    while (p < e && (std::isalnum(static_cast<unsigned char>(*p)) || *p == '_' || *p == '-' || *p == '.')) ++p;
    if (p == k || p == e || *p != ':') return;  // plain comment
    std::string key(k, p);
    ++p;
    while (p < e && IsSpace(*p)) ++p;
    const char* v = p;
    const char* ve = e;
    while (ve > v && IsSpace(ve[-1])) --ve;
    std::string value(v, ve);
    ++sum_.metadata_lines;
    if (key == "x_max_mm" || key == "z_max_mm") {
      double d = 0;
      const char* end = v;
      if (ParseNumber(v, ve, &d, &end) != NumberStatus::kOk || end != ve || !std::isfinite(d) || d <= 0)
        FailAt(b, v, "metadata " + key + " must be a positive number, got '" + value + "'");
    }
    auto it = log_.metadata.find(key);
    if (it != log_.metadata.end()) {
      if (it->second != value)
        FailAt(b, k,
               "metadata key '" + key + "' repeated with a different value (first at line " +
                   std::to_string(log_.metadata_line[key]) + ")");
      return;
    }
    log_.metadata.emplace(key, value);
    log_.metadata_line[key] = line_no_;
  }

  bool Known(Role r) const {
    switch (opt_.kind) {
      case LogKind::kCombined: return true;
      case LogKind::kTracker:
        return r == Role::kT || r == Role::kXm || r == Role::kYm || r == Role::kZm || r == Role::kValid ||
               r == Role::kStation;
      case LogKind::kController:
        return r == Role::kT || r == Role::kZ || r == Role::kTheta || r == Role::kX || r == Role::kTT ||
               r == Role::kComp;
    }
    return false;
  }

  static Role RoleOf(const std::string& n) {
    if (n == "t_s") return Role::kT;
    if (n == "z_mm") return Role::kZ;
    if (n == "theta_deg") return Role::kTheta;
    if (n == "x_mm") return Role::kX;
    if (n == "T_mm") return Role::kTT;
    if (n == "X_mm") return Role::kXm;
    if (n == "Y_mm") return Role::kYm;
    if (n == "Z_mm") return Role::kZm;
    if (n == "station") return Role::kStation;
    if (n == "valid") return Role::kValid;
    if (n == "comp_mm") return Role::kComp;
    return Role::kExtra;
  }

  void Header(const char* b, const char* e) {
    CheckUtf8(b, e, "the header line");
    header_done_ = true;
    header_line_ = line_no_;
    std::vector<long> first_col;
    std::unordered_map<std::string_view, std::size_t> index;  // name -> column (views into the line)
    long col = 1;                                              // character column of col_at
    const char* col_at = b;
    const char* p = b;
    std::size_t n_extra = 0;
    std::vector<Role> roles;
    for (;;) {
      const char* f = p;
      const char* q = p;
      while (q < e && *q != ',') ++q;
      const char* s = f;
      const char* t = q;
      while (s < t && IsSpace(*s)) ++s;
      while (t > s && IsSpace(t[-1])) --t;
      std::string nm(s, t);
      if (nm.empty()) FailAt(b, f, "empty column name");
      const auto [it, fresh] = index.emplace(std::string_view(s, static_cast<std::size_t>(t - s)), log_.header.size());
      if (!fresh)
        FailAt(b, f, "duplicate column '" + nm + "' (first at column " + std::to_string(first_col[it->second]) + ")");
      log_.header.push_back(nm);
      col += CharColumn(col_at, f) - 1;  // incremental: a wide header stays linear
      col_at = f;
      first_col.push_back(col);
      Role r = RoleOf(nm);
      if (!Known(r)) r = Role::kExtra;
      if (r == Role::kExtra) ++n_extra;
      roles.push_back(r);
      if (q == e) break;
      p = q + 1;
    }
    auto has = [&](Role r) {
      for (Role x : roles)
        if (x == r) return true;
      return false;
    };
    const bool tracker = opt_.kind != LogKind::kController;
    const bool controller = opt_.kind != LogKind::kTracker;
    std::vector<std::pair<Role, const char*>> required = {{Role::kT, "t_s"}};
    if (controller) {
      required.push_back({Role::kZ, "z_mm"});
      required.push_back({Role::kTheta, "theta_deg"});
      required.push_back({Role::kX, "x_mm"});
    }
    if (tracker) {
      required.push_back({Role::kXm, "X_mm"});
      required.push_back({Role::kYm, "Y_mm"});
      required.push_back({Role::kZm, "Z_mm"});
    }
    for (const auto& [r, nm] : required) {
      if (has(r)) continue;
      // A log written with another separator reads as one odd column: say so.
      const auto commas = std::count(b, e, ','), tabs = std::count(b, e, '\t'), semis = std::count(b, e, ';');
      if (std::max(tabs, semis) > commas) {
        const char sep = semis >= tabs ? ';' : '\t';
        FailAt(b, static_cast<const char*>(std::memchr(b, sep, static_cast<std::size_t>(e - b))),
               std::string("the header is separated by ") + (sep == ';' ? "';'" : "tabs") + " (" +
                   std::to_string(sep == ';' ? semis : tabs) + ", against " + std::to_string(commas) +
                   " commas): the log must be comma-separated; missing required column '" + nm + "'");
      }
      Fail(line_no_, 1, std::string("missing required column '") + nm + "'");
    }
    log_.has_T = has(Role::kTT);
    log_.has_station = has(Role::kStation);
    log_.has_valid = has(Role::kValid);
    log_.has_comp = has(Role::kComp);
    tracker_ = tracker;
    controller_ = controller;
    log_.extra.reserve(n_extra);
    for (std::size_t i = 0; i < roles.size(); ++i) {
      Column c{roles[i], nullptr};
      switch (roles[i]) {
        case Role::kT: c.dst = &log_.t_s; break;
        case Role::kZ: c.dst = &log_.z_mm; break;
        case Role::kTheta: c.dst = &log_.theta_deg; break;
        case Role::kX: c.dst = &log_.x_mm; break;
        case Role::kTT: c.dst = &log_.T_mm; break;
        case Role::kXm: c.dst = &log_.X_mm; break;
        case Role::kYm: c.dst = &log_.Y_mm; break;
        case Role::kZm: c.dst = &log_.Z_mm; break;
        case Role::kComp: c.dst = &log_.comp_mm; break;
        case Role::kExtra:
          log_.extra.push_back(Channel{log_.header[i], {}});
          c.dst = &log_.extra.back().values;
          break;
        case Role::kStation:
        case Role::kValid: break;
      }
      cols_.push_back(c);
    }
  }

  void Reserve(std::size_t row_bytes) {
    if (size_hint_ == 0 || row_bytes == 0) return;
    const std::size_t left = size_hint_ > consumed_ ? size_hint_ - consumed_ : 0;
    const std::size_t n = left / row_bytes + left / row_bytes / 8 + 16;
    auto res = [n](auto& v) {
      v.reserve(n);
      HugePages(v.data(), v.capacity() * sizeof(v[0]));
    };
    res(log_.t_s);
    res(log_.line);
    if (controller_) {
      res(log_.z_mm), res(log_.theta_deg), res(log_.x_mm), res(log_.T_mm), res(log_.comp_mm);
    }
    if (tracker_) {
      res(log_.X_mm), res(log_.Y_mm), res(log_.Z_mm), res(log_.station), res(log_.valid);
    }
    for (Channel& c : log_.extra) res(c.values);
  }

  void Row(const char* b, const char* e) {
    const std::size_t ncol = cols_.size();
    const char* p = b;
    const char* t_field = nullptr;
    double t = 0;
    int station = 0;
    std::uint8_t valid = 1;
    double xyz[3] = {kNaN, kNaN, kNaN};
    for (std::size_t c = 0; c < ncol; ++c) {
      const Column& col = cols_[c];
      const char* f = p;
      while (p < e && IsSpace(*p)) ++p;
      const bool empty = (p == e || *p == ',');
      const char* q;
      if (col.role == Role::kValid) {
        q = p;
        if (p < e && (*p == '0' || *p == '1')) {
          valid = static_cast<std::uint8_t>(*p - '0');
          ++q;
        }
        const char* r = q;
        while (r < e && IsSpace(*r)) ++r;
        if (q == p || (r < e && *r != ','))
          FailAt(b, f, "valid must be 0 or 1, got '" + FieldText(f, e) + "'");
        q = r;
      } else if (col.role == Role::kStation) {
        auto r = std::from_chars(p, e, station);
        q = r.ptr;
        while (q < e && IsSpace(*q)) ++q;
        if (empty || r.ec != std::errc() || station < 0 || (q < e && *q != ','))
          FailAt(b, f, "station must be a non-negative integer, got '" + FieldText(f, e) + "'");
      } else {
        const bool is_xyz = col.role == Role::kXm || col.role == Role::kYm || col.role == Role::kZm;
        double v = kNaN;
        if (empty) {
          if (!is_xyz) FailAt(b, f, "empty value in column '" + log_.header[c] + "'");
          q = p;
        } else {
          const NumberStatus ns = ParseNumber(p, e, &v, &q);
          while (q < e && IsSpace(*q)) ++q;
          if (ns == NumberStatus::kOverflow)
            FailAt(b, f, "value out of range '" + FieldText(f, e) + "' in column '" + log_.header[c] + "'");
          if (ns != NumberStatus::kOk || (q < e && *q != ','))
            FailAt(b, f, "non-numeric value '" + FieldText(f, e) + "' in column '" + log_.header[c] + "'");
          if (!std::isfinite(v) && !(is_xyz && std::isnan(v)))
            FailAt(b, f, "non-finite value '" + FieldText(f, e) + "' in column '" + log_.header[c] + "'");
        }
        switch (col.role) {
          case Role::kT: t = v, t_field = f; break;
          case Role::kXm: xyz[0] = v; break;
          case Role::kYm: xyz[1] = v; break;
          case Role::kZm: xyz[2] = v; break;
          default: col.dst->push_back(v); break;
        }
      }
      if (c + 1 < ncol) {
        if (q == e) {
          std::size_t got = c + 1;
          Fail(line_no_, CharColumn(b, e), "row has " + std::to_string(got) + " fields, header has " +
                                                std::to_string(ncol));
        }
        p = q + 1;  // *q == ','
      } else if (q != e) {
        std::size_t got = ncol;
        for (const char* r = q; r < e; ++r)
          if (*r == ',') ++got;
        FailAt(b, q + 1, "row has " + std::to_string(got) + " fields, header has " + std::to_string(ncol));
      }
    }
    if (!log_.t_s.empty() && t < log_.t_s.back())
      FailAt(b, t_field,
             "t_s goes backwards: " + Shortest(t) + " < " + Shortest(log_.t_s.back()) + " (line " +
                 std::to_string(log_.line.back()) + ")");
    if (log_.t_s.empty()) Reserve(static_cast<std::size_t>(e - b) + 1);
    log_.t_s.push_back(t);
    log_.line.push_back(line_no_);
    if (controller_) {
      if (!log_.has_T) log_.T_mm.push_back(0.0);
      if (!log_.has_comp) log_.comp_mm.push_back(0.0);
    }
    if (tracker_) {
      if (valid == 0) {
        ++sum_.invalid_rows;
        xyz[0] = xyz[1] = xyz[2] = kNaN;
      } else if (std::isnan(xyz[0]) || std::isnan(xyz[1]) || std::isnan(xyz[2])) {
        ++sum_.empty_xyz_rows;
        xyz[0] = xyz[1] = xyz[2] = kNaN;
      }
      log_.X_mm.push_back(xyz[0]);
      log_.Y_mm.push_back(xyz[1]);
      log_.Z_mm.push_back(xyz[2]);
      log_.station.push_back(station);
      log_.valid.push_back(valid);
    }
  }

  std::string name_;
  ReadOptions opt_;
  Log log_;
  ReadSummary sum_;
  std::vector<Column> cols_;
  long line_no_ = 0;
  long header_line_ = 0;
  bool header_done_ = false;
  bool tracker_ = true, controller_ = true;
  std::size_t size_hint_ = 0, consumed_ = 0;
};

void CheckOptions(const ReadOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
}

// Closes a file descriptor / unmaps on scope exit.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};
struct Map {
  void* p;
  std::size_t n;
  ~Map() {
    if (p != MAP_FAILED) ::munmap(p, n);
  }
};

// One pass in blocks: hash a block, parse it, and for a mapped file give the
// parsed pages back, so the input adds about a block to the peak memory, not
// its size; a line longer than max_line_bytes stops the pass where it starts.
Log ParseInBlocks(std::string_view bytes, const std::string& name, const ReadOptions& options, ReadSummary* summary,
                  bool release_pages) {
  CheckOptions(options);
  Parser parser(name, options);
  parser.SetSizeHint(bytes.size());
  std::unique_ptr<Sha256> sha;  // provenance hash (libcrypto)
  if (options.compute_sha256) sha = std::make_unique<Sha256>();
  const char* const base = bytes.data();
  const std::size_t n = bytes.size();
  const std::size_t page = static_cast<std::size_t>(::sysconf(_SC_PAGESIZE));
  std::size_t done = 0, released = 0;  // bytes parsed / given back
  const char* p = base;
  while (done < n) {
    const std::size_t next = n - done > options.block_bytes ? done + options.block_bytes : n;
    if (sha) sha->Update(base + done, next - done);
    done = next;
    p = parser.Consume(p, base + done, done == n);
    const std::size_t parsed = (static_cast<std::size_t>(p - base) / page) * page;
    if (release_pages && parsed > released) {
      ::madvise(const_cast<char*>(base) + released, parsed - released, MADV_DONTNEED);
      released = parsed;
    }
  }
  if (sha) parser.log().sha256 = sha->FinalHex();
  parser.summary().bytes = n;
  return parser.Finish(summary);
}

}  // namespace

Log ParseLog(std::string_view bytes, const std::string& name, const ReadOptions& options, ReadSummary* summary) {
  return ParseInBlocks(bytes, name, options, summary, false);
}

Log ReadLog(const std::string& path, const ReadOptions& options, ReadSummary* summary) {
  CheckOptions(options);
  const ReadingScope reading(path);
  Fd fd{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (fd.fd < 0) throw InputError(path, 0, 0, std::string("cannot open: ") + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd.fd, &st) != 0) throw InputError(path, 0, 0, std::string("cannot stat: ") + std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw InputError(path, 0, 0, "is a directory");
  if (S_ISREG(st.st_mode) && st.st_size > 0) {
    const auto n = static_cast<std::size_t>(st.st_size);
    Map m{::mmap(nullptr, n, PROT_READ, MAP_PRIVATE, fd.fd, 0), n};
    if (m.p != MAP_FAILED) {
      ::madvise(m.p, n, MADV_SEQUENTIAL);
      return ParseInBlocks(std::string_view(static_cast<const char*>(m.p), n), path, options, summary, true);
    }
  }
  // Fallback (pipes, special files, mmap failure): large blocks, carrying the
  // partial last line over to the next block.
  Parser parser(path, options);
  if (S_ISREG(st.st_mode)) parser.SetSizeHint(static_cast<std::size_t>(st.st_size));
  std::unique_ptr<Sha256> sha;  // provenance hash (libcrypto)
  if (options.compute_sha256) sha = std::make_unique<Sha256>();
  std::vector<char> buf(options.block_bytes);
  std::size_t have = 0, total = 0;
  for (;;) {
    if (have == buf.size()) buf.resize(buf.size() * 2);  // a line longer than the block
    const ssize_t got = ::read(fd.fd, buf.data() + have, buf.size() - have);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw InputError(path, 0, 0, std::string("read error: ") + std::strerror(errno));
    }
    if (got == 0) {
      parser.Consume(buf.data(), buf.data() + have, true);
      break;
    }
    if (sha) sha->Update(buf.data() + have, static_cast<std::size_t>(got));
    have += static_cast<std::size_t>(got);
    total += static_cast<std::size_t>(got);
    const char* rest = parser.Consume(buf.data(), buf.data() + have, false);
    const std::size_t left = static_cast<std::size_t>(buf.data() + have - rest);
    std::memmove(buf.data(), rest, left);
    have = left;
  }
  if (sha) parser.log().sha256 = sha->FinalHex();
  parser.summary().bytes = total;
  return parser.Finish(summary);
}

}  // namespace libfit::io

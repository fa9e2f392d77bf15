// deflect as a user (or a hostile one) runs it, judged by the files it leaves:
// every output of a run is committed together or not at all, an existing file
// is never clobbered by a failed run, special targets are written in place,
// an output never replaces an input, stdout errors and signals are handled,
// and unbounded inputs fail fast in bounded memory.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "libfit/runtime/json.hpp"
#include "libfit/runtime/sha256.hpp"

namespace {

namespace fs = std::filesystem;

const std::string kDeflect = LIBFIT_BINARY_DIR "/apps/deflect";
const std::string kLog = LIBFIT_SOURCE_DIR "/data/clean/log.csv";
const std::string kScenario = LIBFIT_SOURCE_DIR "/data/clean/scenario.json";
const std::string kPath = LIBFIT_SOURCE_DIR "/data/paths/paper_lp_cp.json";
const std::string kComp = LIBFIT_SOURCE_DIR "/tests/fuzz/corpus/comp_file/fit_paper_like.json";
const std::string kOld = "OLD content: must survive a failed run\n";

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void Spit(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

struct Limits {
  rlim_t fsize = RLIM_INFINITY;  // RLIMIT_FSIZE bytes (ulimit -f)
  rlim_t as = RLIM_INFINITY;     // RLIMIT_AS bytes (ulimit -v)
};

struct Result {
  int status = -1;  // exit status; -1 when killed by a signal
  int signal = 0;
  std::string err;
  long maxrss_kb = 0;
};

class Outputs : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("deflect_outputs_" + std::to_string(::getpid()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    work_ = root_ / "work";
    fs::create_directories(work_);
  }
  void TearDown() override { fs::remove_all(root_); }

  // Starts deflect in work_ with stdout to `out` and stderr to a file outside work_.
  pid_t Start(const std::vector<std::string>& args, const std::string& out = "/dev/null", Limits lim = {}) {
    std::vector<std::string> argv_s{kDeflect};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& a : argv_s) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string err = (root_ / "stderr.txt").string(), dir = work_.string();
    const std::string out_path = out.empty() || out[0] == '/' ? out : (root_ / out).string();
    const pid_t pid = ::fork();
    if (pid == 0) {  // async-signal-safe calls only
      if (::chdir(dir.c_str()) != 0) ::_exit(120);
      const int o = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (o < 0 || e < 0 || ::dup2(o, 1) < 0 || ::dup2(e, 2) < 0) ::_exit(121);
      const struct rlimit fl {lim.fsize, lim.fsize}, al{lim.as, lim.as};
      if (lim.fsize != RLIM_INFINITY) ::setrlimit(RLIMIT_FSIZE, &fl);
      if (lim.as != RLIM_INFINITY) ::setrlimit(RLIMIT_AS, &al);
      ::execv(argv[0], argv.data());
      ::_exit(122);
    }
    return pid;
  }
  Result Wait(pid_t pid) {
    Result r;
    int ws = 0;
    struct rusage ru {};
    ::wait4(pid, &ws, 0, &ru);
    if (WIFEXITED(ws)) r.status = WEXITSTATUS(ws);
    if (WIFSIGNALED(ws)) r.signal = WTERMSIG(ws);
    r.maxrss_kb = ru.ru_maxrss;
    r.err = Slurp(root_ / "stderr.txt");
    return r;
  }
  Result Run(const std::vector<std::string>& args, const std::string& out = "/dev/null", Limits lim = {}) {
    return Wait(Start(args, out, lim));
  }
  std::vector<std::string> Listing(const fs::path& dir) const {
    std::vector<std::string> names;
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
    std::sort(names.begin(), names.end());
    return names;
  }
  std::vector<std::string> Listing() const { return Listing(work_); }
  fs::path W(const std::string& name) const { return work_ / name; }

  fs::path root_, work_;
};

bool Has(const std::string& haystack, const std::string& needle) { return haystack.find(needle) != std::string::npos; }

// --- a failing run leaves every old file as it was ---------------------------

// The reproducer: the report target is a directory.
TEST_F(Outputs, FitWithReportOnADirectoryKeepsTheOldComp) {
  Spit(W("c.json"), kOld);
  fs::create_directory(W("d"));
  const auto before = Listing();
  const Result r = Run({"fit", kLog, "--out", "c.json", "--report", "d", "--quiet"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Has(r.err, "d: is a directory")) << r.err;
  EXPECT_EQ(Slurp(W("c.json")), kOld);
  EXPECT_EQ(Listing(), before);
}

// The reproducer under `ulimit -f 40`: COMP (2 kB) fits, REPORT (70 kB)
// does not; neither replaces its old file, no temporary remains.
TEST_F(Outputs, FitPastTheFileSizeLimitKeepsBothOldFiles) {
  Spit(W("c.json"), kOld);
  Spit(W("r.json"), kOld);
  const auto before = Listing();
  Limits lim;
  lim.fsize = 40 * 1024;
  const Result r = Run({"fit", kLog, "--out", "c.json", "--report", "r.json", "--quiet"}, "/dev/null", lim);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(r.signal, 0) << "killed by SIGXFSZ instead of reporting EFBIG";
  EXPECT_TRUE(Has(r.err, "r.json: write failed: File too large")) << r.err;
  EXPECT_EQ(Slurp(W("c.json")), kOld);
  EXPECT_EQ(Slurp(W("r.json")), kOld);
  EXPECT_EQ(Listing(), before);
}

// A later output failing at the end (a full device) stops every rename.
TEST_F(Outputs, EveryCommandWithTwoOutputsKeepsTheFirstWhenTheSecondFails) {
  const std::vector<std::vector<std::string>> runs = {
      {"fit", kLog, "--out", "first", "--report", "/dev/full", "--quiet"},
      {"interp", kPath, "--out", "first", "--report", "/dev/full"},
      {"simulate", kScenario, "--out", "first", "--truth", "/dev/full"},
      {"simulate", kScenario, "--out", "first", "--truth-rows", "/dev/full"},
      {"simulate", kScenario, "--split", "first", "/dev/full"},
      {"check", kComp, kLog, "--json", "/dev/full"},
  };
  for (const auto& args : runs) {
    SCOPED_TRACE(args[0] + " " + args[args.size() - 2] + " " + args.back());
    Spit(W("first"), kOld);
    const auto before = Listing();
    const Result r = Run(args);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(Has(r.err, "/dev/full: write failed: No space left on device")) << r.err;
    EXPECT_EQ(Slurp(W("first")), kOld);
    EXPECT_EQ(Listing(), before);
  }
}

// Plots into a directory are outputs too: a failed run leaves no directory.
TEST_F(Outputs, PlotDirectoryAndHtmlOfAFailedRunAreNotLeft) {
  const auto before = Listing();
  const Result r = Run({"fit", kLog, "--out", "c.json", "--report", "/dev/full", "--plots", "plots/new", "--html",
                        "r.html", "--quiet"});
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_EQ(Listing(), before);
  // And a successful one leaves exactly them.
  const Result ok = Run({"fit", kLog, "--out", "c.json", "--report", "r.json", "--plots", "plots/new", "--html",
                         "r.html", "--quiet"});
  ASSERT_EQ(ok.status, 0) << ok.err;
  EXPECT_EQ(Listing(), (std::vector<std::string>{"c.json", "plots", "r.html", "r.json"}));
  EXPECT_FALSE(Listing(W("plots") / "new").empty());
  for (const auto& name : Listing(W("plots") / "new")) EXPECT_FALSE(Has(name, "deflect-tmp")) << name;
}

// --- special targets -----------------------------------------------------------

TEST_F(Outputs, DevicesAreWrittenInPlaceAndTheirErrorsReported) {
  const Result null = Run({"fit", kLog, "--out", "/dev/null", "--report", "/dev/null", "--quiet"});
  EXPECT_EQ(null.status, 0) << null.err;
  struct stat st {};
  ASSERT_EQ(::stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode));
  const Result full = Run({"export", kComp, "--format", "legacy-csv", "--out", "/dev/full"});
  EXPECT_EQ(full.status, 2);
  EXPECT_TRUE(Has(full.err, "/dev/full: write failed: No space left on device")) << full.err;
  EXPECT_TRUE(Listing().empty());
}

TEST_F(Outputs, LinksThroughProcAndFifosAreWrittenNotReplaced) {
  const Result ref = Run({"export", kComp, "--format", "legacy-csv"}, "expected.csv");
  ASSERT_EQ(ref.status, 0) << ref.err;
  const std::string expected = Slurp(root_ / "expected.csv");
  ASSERT_FALSE(expected.empty());
  // A link to /proc/self/fd/1 (what /dev/stdout is) and /dev/fd/1: the content
  // reaches stdout, the link stays a link.
  fs::create_symlink("/proc/self/fd/1", W("so"));
  for (const std::string target : {"so", "/dev/fd/1"}) {
    SCOPED_TRACE(target);
    const Result r = Run({"export", kComp, "--format", "legacy-csv", "--out", target}, "captured.txt");
    EXPECT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(Slurp(root_ / "captured.txt"), expected);
  }
  EXPECT_TRUE(fs::is_symlink(W("so")));
  EXPECT_EQ(fs::read_symlink(W("so")), "/proc/self/fd/1");
  // A FIFO with a reader.
  ASSERT_EQ(::mkfifo(W("fifo").c_str(), 0644), 0);
  std::string got;
  std::thread reader([&] { got = Slurp(W("fifo")); });
  const Result f = Run({"export", kComp, "--format", "legacy-csv", "--out", "fifo"});
  reader.join();
  EXPECT_EQ(f.status, 0) << f.err;
  EXPECT_EQ(got, expected);
  EXPECT_TRUE(fs::is_fifo(W("fifo")));
  // A link to a regular file: the file is replaced, the link kept.
  Spit(W("real.csv"), kOld);
  fs::create_symlink("real.csv", W("link.csv"));
  const Result l = Run({"export", kComp, "--format", "legacy-csv", "--out", "link.csv"});
  EXPECT_EQ(l.status, 0) << l.err;
  EXPECT_TRUE(fs::is_symlink(W("link.csv")));
  EXPECT_EQ(Slurp(W("real.csv")), expected);
  EXPECT_EQ(Listing(), (std::vector<std::string>{"fifo", "link.csv", "real.csv", "so"}));
}

// --- an output is never an input or another output -----------------------------

TEST_F(Outputs, OutputThatIsAnInputOrAnotherOutputIsRefused) {
  fs::copy_file(kLog, W("log.csv"));
  const std::string log = Slurp(W("log.csv"));
  ASSERT_EQ(::link(W("log.csv").c_str(), W("hard.csv").c_str()), 0);
  fs::create_symlink("log.csv", W("alias.csv"));
  fs::create_directory(W("sub"));
  fs::copy_file(kComp, W("comp.json"));
  Spit(W("poses.csv"), "z_mm,x_mm,theta_deg\n100,200,0\n");
  fs::copy_file(kPath, W("path.json"));
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"fit", "log.csv", "--out", "log.csv", "--report", "r.json"}, "log.csv: is the same file as the input log.csv"},
      {{"fit", "log.csv", "--out", "c.json", "--report", "hard.csv"}, "hard.csv: is the same file as the input log.csv"},
      {{"fit", "log.csv", "--out", "alias.csv", "--report", "r.json"}, "alias.csv: is the same file as the input log.csv"},
      {{"fit", "log.csv", "--out", "x.json", "--report", "x.json"}, "x.json: is the same file as the output x.json"},
      {{"fit", "log.csv", "--out", "x.json", "--report", "sub/../x.json"}, "sub/../x.json: is the same file as the output x.json"},
      {{"fit", "log.csv", "--out", "c.json", "--report", "r.json", "--html", "c.json"}, "c.json: is the same file as the output c.json"},
      {{"simulate", kScenario, "--out", "x.csv", "--truth", "x.csv"}, "x.csv: is the same file as the output x.csv"},
      {{"interp", "path.json", "--out", "path.json"}, "path.json: is the same file as the input path.json"},
      {{"compensate", "comp.json", "--in", "poses.csv", "--out", "poses.csv"}, "poses.csv: is the same file as the input poses.csv"},
      {{"export", "comp.json", "--format", "legacy-csv", "--out", "comp.json"}, "comp.json: is the same file as the input comp.json"},
  };
  const auto before = Listing();
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args[0] + " ... " + c.message);
    const Result r = Run(c.args);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(Has(r.err, c.message)) << r.err;
    EXPECT_EQ(Listing(), before);
    EXPECT_EQ(Slurp(W("log.csv")), log);
  }
}

// --- standard output -------------------------------------------------------------

TEST_F(Outputs, StdoutWriteErrorsExit2AndFitCommitsNothing) {
  for (const std::vector<std::string>& args : std::vector<std::vector<std::string>>{
           {"export", kComp, "--format", "legacy-csv"},
           {"export", kComp, "--format", "c-header"},
           {"validate"},
           {"compensate", kComp, "--in", kLog},
           {"check", kComp, kLog},
           {"--help"}}) {
    SCOPED_TRACE(args[0]);
    const Result r = Run(args, "/dev/full");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(Has(r.err, "<stdout>: write failed: No space left on device")) << r.err;
  }
  // fit's text report goes out before the renames: a full stdout keeps the old files.
  Spit(W("c.json"), kOld);
  const auto before = Listing();
  const Result r = Run({"fit", kLog, "--out", "c.json", "--report", "r.json"}, "/dev/full");
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Has(r.err, "<stdout>: write failed")) << r.err;
  EXPECT_EQ(Slurp(W("c.json")), kOld);
  EXPECT_EQ(Listing(), before);
}

// --- temporaries ------------------------------------------------------------------

// A path of n short back-and-forth moves: a long run that writes as it goes.
void WriteLongPath(const fs::path& p, int n) {
  nlohmann::json segs = nlohmann::json::array();
  for (int i = 0; i < n; ++i)
    segs.push_back({{"type", "LP"},
                    {"to", {{"x_mm", 540 - 10 * ((i + 1) % 2)}, {"y_mm", 1110}, {"phi_deg", 90}}},
                    {"speed_mm_s", 1000},
                    {"acc_s", 0.005}});
  const nlohmann::json j = {
      {"robot", {{"type", "scara"}, {"link_mm", {700, 700, 450}}, {"joint_max_deg_s", {210, 210, 250}}}},
      {"start", {{"x_mm", 540}, {"y_mm", 1110}, {"phi_deg", 90}}},
      {"segments", segs}};
  Spit(p, j.dump());
}

// Waits until a temporary appears in dir (true) or the process ends (false).
bool WaitForTemporary(const fs::path& dir, pid_t pid) {
  const auto t0 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t0 < std::chrono::seconds(120)) {
    for (const auto& e : fs::directory_iterator(dir))
      if (Has(e.path().filename().string(), ".deflect-tmp.")) return true;
    siginfo_t info{};
    if (::waitid(P_PID, static_cast<id_t>(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid)
      return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST_F(Outputs, SigtermAndSigintRemoveTheTemporaries) {
  WriteLongPath(root_ / "long.json", 6000);
  Spit(W("t.csv"), kOld);
  const auto before = Listing();
  for (const int sig : {SIGTERM, SIGINT}) {
    SCOPED_TRACE(strsignal(sig));
    const pid_t pid = Start({"interp", (root_ / "long.json").string(), "--out", "t.csv", "--report", "r.json"});
    ASSERT_TRUE(WaitForTemporary(work_, pid)) << "the run ended before writing";
    ::kill(pid, sig);
    const Result r = Wait(pid);
    EXPECT_EQ(r.signal, sig) << "the signal's default action (exit status) is kept";
    EXPECT_EQ(Listing(), before);
    EXPECT_EQ(Slurp(W("t.csv")), kOld);
  }
}

TEST_F(Outputs, TemporaryOfAKilledRunIsRemovedByTheNextRunInItsDirectory) {
  WriteLongPath(root_ / "long.json", 6000);
  const pid_t pid = Start({"interp", (root_ / "long.json").string(), "--out", "t.csv"});
  ASSERT_TRUE(WaitForTemporary(work_, pid));
  ::kill(pid, SIGKILL);
  EXPECT_EQ(Wait(pid).signal, SIGKILL);  // reaped: its PID is gone
  const std::string stale = ".t.csv.deflect-tmp." + std::to_string(pid) + ".0";
  ASSERT_EQ(Listing(), (std::vector<std::string>{stale}));
  // A temporary of a live process (this test) is someone's work in progress.
  const std::string live = ".x.csv.deflect-tmp." + std::to_string(::getpid()) + ".3";
  Spit(W(live), "in progress");
  fs::create_directory(root_ / "elsewhere");
  const Result r = Run({"export", kComp, "--format", "legacy-csv", "--out", "e.csv"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Listing(), (std::vector<std::string>{live, "e.csv"}));
}

TEST_F(Outputs, OutputNameOf250CharactersFitsNameMax) {
  const std::string name = std::string(246, 'a') + ".csv";
  const Result r = Run({"export", kComp, "--format", "legacy-csv", "--out", name});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(Listing(), (std::vector<std::string>{name}));
  const std::string multibyte = "\xc3\xa9" + std::string(240, 'b') + "\xc3\xa9.csv";  // UTF-8 kept whole
  const Result m = Run({"export", kComp, "--format", "legacy-csv", "--out", multibyte});
  ASSERT_EQ(m.status, 0) << m.err;
  EXPECT_EQ(Listing().size(), 2u);
}

// --- bounded resources --------------------------------------------------------------

constexpr long kFewHundredMb = 300 * 1024;  // kB

// ASan reserves terabytes of shadow address space and keeps freed memory in
// quarantine: resident-set and address-space limits measure the sanitizer,
// not the toolkit. The messages and the listing are still checked under it.
#ifdef __SANITIZE_ADDRESS__
constexpr bool kMemoryIsMeasurable = false;
#else
constexpr bool kMemoryIsMeasurable = true;
#endif

TEST_F(Outputs, UnboundedInputsFailFastInBoundedMemory) {
  // A 2 GB hole, and a log followed by one: no line break for 2 GB.
  fs::resize_file((Spit(W("hole.csv"), ""), W("hole.csv")), std::uintmax_t{2} << 30);
  fs::copy_file(kLog, W("log_hole.csv"));
  const std::string log = Slurp(kLog);
  const long log_lines = static_cast<long>(std::count(log.begin(), log.end(), '\n'));
  fs::resize_file(W("log_hole.csv"), std::uintmax_t{2} << 30);
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"fit", "/dev/zero", "--out", "c.json", "--report", "r.json"}, "/dev/zero:1:1: line longer than 16777216 bytes"},
      {{"fit", "hole.csv", "--out", "c.json", "--report", "r.json"}, "hole.csv:1:1: line longer than 16777216 bytes"},
      {{"fit", "log_hole.csv", "--out", "c.json", "--report", "r.json"},
       "log_hole.csv:" + std::to_string(log_lines + 1) + ":1: line longer than"},
      {{"compensate", kComp, "--in", "/dev/zero"}, "/dev/zero:1:1: line longer than"},
      {{"compensate", kComp, "--in", "hole.csv"}, "hole.csv:1:1: line longer than"},
      {{"export", "/dev/zero", "--format", "legacy-csv"}, "/dev/zero: larger than 64 MiB"},
      {{"interp", "/dev/zero", "--out", "t.csv"}, "/dev/zero: larger than 64 MiB"},
      {{"simulate", "/dev/zero", "--out", "l.csv"}, "/dev/zero: larger than 64 MiB"},
  };
  const auto before = Listing();
  for (const auto& c : cases) {
    SCOPED_TRACE(c.args[0] + " " + c.args[1]);
    const Result r = Run(c.args);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_TRUE(Has(r.err, c.message)) << r.err;
    if (kMemoryIsMeasurable) {
      EXPECT_LT(r.maxrss_kb, kFewHundredMb);
    }
    EXPECT_EQ(Listing(), before);
  }
}

// A compensation file grown to 9 MB by an array of 3 million numbers (the
// checksum recomputed): it loads in memory linear in its size, not 700 MB.
TEST_F(Outputs, LargeCompensationFileLoadsInModestMemory) {
  if (!kMemoryIsMeasurable) GTEST_SKIP() << "resident memory is not the toolkit's under ASan";
  using libfit::runtime::Json;
  Json root;
  ASSERT_TRUE(libfit::runtime::ParseJson(Slurp(kComp), &root, nullptr));
  root.Erase("checksum_sha256");
  Json big = Json::Array();
  for (int i = 0; i < 3000000; ++i) big.Push(Json(0.0));
  for (auto& m : root.members())
    if (m.first == "provenance")
      for (auto& p : m.second.members())
        if (p.first == "fit_summary") p.second.Set("big", std::move(big));
  root.Set("checksum_sha256", libfit::runtime::Sha256Hex(libfit::runtime::WriteJson(root, libfit::runtime::JsonStyle::kCompact)));
  Spit(root_ / "big.json", libfit::runtime::WriteJson(root, libfit::runtime::JsonStyle::kPretty));
  const long bytes_kb = static_cast<long>(fs::file_size(root_ / "big.json") / 1024);
  ASSERT_GT(bytes_kb, 8 * 1024);
  const Result small = Run({"export", kComp, "--format", "legacy-csv"});
  const Result large = Run({"export", (root_ / "big.json").string(), "--format", "legacy-csv"});
  ASSERT_EQ(small.status, 0) << small.err;
  ASSERT_EQ(large.status, 0) << large.err;
  // 3 bytes of text ("0, ") per 16-byte value: the DOM alone is 5x the file,
  // 10x while its array grows (measured 9x; it was 77x).
  EXPECT_LT(large.maxrss_kb - small.maxrss_kb, 12 * bytes_kb)
      << "file " << bytes_kb << " kB, extra memory " << large.maxrss_kb - small.maxrss_kb << " kB";
}

// std::bad_alloc anywhere names the input.
TEST_F(Outputs, OutOfMemoryNamesTheFileBeingRead) {
  if (!kMemoryIsMeasurable) GTEST_SKIP() << "ASan cannot start under an address-space limit";
  // A large log: 2.2 million narrow rows (31 MB) need ~200 MB of columns.
  {
    std::ofstream f(W("wide.csv"), std::ios::binary);
    f << "t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm\n";
    const std::string row = "0,0,0,0,0,0,0\n";
    std::string block;
    for (int i = 0; i < 10000; ++i) block += row;
    for (int i = 0; i < 220; ++i) f << block;
  }
  // Find the address-space limit the toolkit needs to start: the smallest
  // one that still reads the small clean log.
  Limits lim;
  rlim_t lo = 64u << 20, hi = 4096ull << 20;
  while (hi - lo > (8u << 20)) {
    lim.as = (lo + hi) / 2;
    const Result r = Run({"export", kComp, "--format", "legacy-csv"}, "/dev/null", lim);
    (r.status == 0 ? hi : lo) = lim.as;
  }
  lim.as = hi + (16u << 20);  // starts, cannot hold the columns
  const Result r = Run({"fit", "wide.csv", "--out", "c.json", "--report", "r.json"}, "/dev/null", lim);
  EXPECT_EQ(r.status, 2) << r.err;
  EXPECT_TRUE(Has(r.err, "deflect: error: out of memory while reading wide.csv")) << r.err;
  EXPECT_FALSE(Has(r.err, "std::bad_alloc")) << r.err;
  EXPECT_EQ(Listing(), (std::vector<std::string>{"wide.csv"}));
}

// --- what is valid is accepted; what looks wrong is said ----------------------------

TEST_F(Outputs, PlusSignAndUnderflowInPosesAreNumbers) {
  Spit(W("a.csv"), "z_mm,x_mm,theta_deg\n+1200,1e-400,+0\n1200,2e-320,-45\n");
  Spit(W("b.csv"), "z_mm,x_mm,theta_deg\n1200,0,0\n1200,2e-320,-45\n");
  const Result a = Run({"compensate", kComp, "--in", "a.csv"}, "a.out");
  const Result b = Run({"compensate", kComp, "--in", "b.csv"}, "b.out");
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(b.status, 0) << b.err;
  // The input cells are copied verbatim; the computed columns agree.
  auto computed = [](const std::string& text) {
    std::string out;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);) out += line.substr(line.find(',', line.find(',', line.find(',') + 1) + 1)) + "\n";
    return out;
  };
  EXPECT_EQ(computed(Slurp(root_ / "a.out")), computed(Slurp(root_ / "b.out")));
}

TEST_F(Outputs, MetadataStrokeSmallerThanTheDataIsWarned) {
  std::string log = Slurp(kLog);
  const std::string from = "# x_max_mm: 3697\n";
  ASSERT_NE(log.find(from), std::string::npos);
  log.replace(log.find(from), from.size(), "# x_max_mm: 1000\n");
  Spit(W("log.csv"), log);
  const Result r = Run({"fit", "log.csv", "--out", "c.json", "--report", "r.json", "--no-diagnose"}, "text.txt");
  ASSERT_EQ(r.status, 0) << r.err;
  const std::string what = "log.csv:4: metadata x_max_mm 1000 mm is smaller than the data";
  EXPECT_TRUE(Has(r.err, "deflect: warning: " + what)) << r.err;
  const auto report = nlohmann::json::parse(Slurp(W("r.json")));
  ASSERT_EQ(report["warnings"].size(), 1u);
  EXPECT_TRUE(Has(report["warnings"][0].get<std::string>(), what));
  EXPECT_TRUE(Has(Slurp(root_ / "text.txt"), "warning: " + what));
  // The stroke given on the command line wins, and nothing is said.
  const Result g = Run({"fit", "log.csv", "--out", "c.json", "--report", "r.json", "--no-diagnose", "--x-max", "1000"});
  ASSERT_EQ(g.status, 0) << g.err;
  EXPECT_FALSE(Has(g.err, "warning")) << g.err;
}

}  // namespace

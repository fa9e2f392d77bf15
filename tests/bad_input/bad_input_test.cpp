// Bad-input corpus: every case of cases.json runs the built deflect
// on a malformed file and must exit with status 2, name the problem and its
// location (file:line:col) on stderr, create no output file, and leave an
// output file that already exists byte-identical (docs/cli.md).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace {

namespace fs = std::filesystem;

struct Case {
  std::string name, message, location, note;
  std::vector<std::string> args;
  int exit = 2;
};

void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<Case> LoadCases() {
  const auto j = nlohmann::json::parse(Slurp(LIBFIT_SOURCE_DIR "/tests/bad_input/cases.json"));
  std::vector<Case> out;
  for (const auto& c : j.at("cases")) {
    Case k;
    k.name = c.at("name");
    k.message = c.at("message");
    k.location = c.value("location", "");
    k.note = c.value("note", "");
    k.exit = c.value("exit", 2);
    for (const auto& a : c.at("args")) k.args.push_back(a);
    out.push_back(std::move(k));
  }
  return out;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

struct Result {
  int status = -1;  // exit status; -1: killed (timeout) or signal
  bool timed_out = false;
  std::string err;
};

// Runs deflect with stdin from /dev/null, stdout/stderr to files; kills it after timeout_s.
Result RunDeflect(const std::vector<std::string>& args, const fs::path& scratch, double timeout_s) {
  std::vector<std::string> argv_s{LIBFIT_BINARY_DIR "/apps/deflect"};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out_log = (scratch / "stdout.log").string(), err_log = (scratch / "stderr.log").string();
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, out_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, err_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Result r;
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    r.err = "posix_spawn failed";
    return r;
  }
  const auto t0 = std::chrono::steady_clock::now();
  int ws = 0;
  for (;;) {
    const pid_t w = waitpid(pid, &ws, WNOHANG);
    if (w == pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > timeout_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &ws, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!r.timed_out && WIFEXITED(ws)) r.status = WEXITSTATUS(ws);
  r.err = Slurp(err_log);
  fs::remove(out_log);
  fs::remove(err_log);
  return r;
}

// Files in dir (the run's own stdout/stderr logs excluded).
std::vector<std::string> Listing(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

class BadInput : public ::testing::TestWithParam<Case> {};

constexpr double kTimeoutS = 20.0;  // a bad file must be refused quickly, never hang

TEST_P(BadInput, RefusedWithLocationAndNoOutput) {
  const Case& c = GetParam();
  if (!c.note.empty()) RecordProperty("note", c.note);
  const fs::path scratch = fs::temp_directory_path() / ("deflect_bad_input_" + std::to_string(getpid()) + "_" + c.name);
  fs::remove_all(scratch);
  const fs::path fresh = scratch / "fresh", existing = scratch / "existing";
  fs::create_directories(fresh);
  fs::create_directories(existing);
  const std::string dir = LIBFIT_SOURCE_DIR "/tests/bad_input/files";
  const std::string kKeep = "pre-existing output: must stay byte-identical\n";

  for (const fs::path& outdir : {fresh, existing}) {
    const bool pre = outdir == existing;
    SCOPED_TRACE(c.name + (pre ? " (outputs pre-exist)" : " (no outputs before)"));
    const fs::path out = outdir / "out.dat", out2 = outdir / "out2.dat";
    if (pre) {
      std::ofstream(out, std::ios::binary) << kKeep;
      std::ofstream(out2, std::ios::binary) << kKeep;
    }
    const auto before = Listing(outdir);
    std::vector<std::string> args;
    for (const auto& a : c.args)
      args.push_back(Replace(Replace(Replace(a, "{dir}", dir), "{out}", out.string()), "{out2}", out2.string()));
    const Result r = RunDeflect(args, scratch, kTimeoutS);
    ASSERT_FALSE(r.timed_out) << "deflect did not finish within " << kTimeoutS << " s";
    EXPECT_EQ(r.status, c.exit) << "stderr: " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << "expected message \"" << c.message << "\"; stderr: " << r.err;
    if (!c.location.empty()) {
      EXPECT_NE(r.err.find(c.location), std::string::npos)
          << "expected location \"" << c.location << "\"; stderr: " << r.err;
    }
    EXPECT_EQ(r.err.find("terminate called"), std::string::npos) << r.err;
    // No output created, no temporary left behind, existing outputs untouched.
    EXPECT_EQ(Listing(outdir), before);
    if (pre) {
      EXPECT_EQ(Slurp(out), kKeep);
      EXPECT_EQ(Slurp(out2), kKeep);
    }
  }
  fs::remove_all(scratch);
}

INSTANTIATE_TEST_SUITE_P(Corpus, BadInput, ::testing::ValuesIn(LoadCases()),
                         [](const ::testing::TestParamInfo<Case>& i) { return i.param.name; });

TEST(BadInputCorpus, AtLeastThirtyFilesEachUsed) {
  const auto cases = LoadCases();
  EXPECT_GE(cases.size(), 30u);
  std::string all;
  for (const auto& c : cases)
    for (const auto& a : c.args) all += a + "\n";
  int files = 0;
  for (const auto& e : fs::directory_iterator(LIBFIT_SOURCE_DIR "/tests/bad_input/files")) {
    ++files;
    EXPECT_NE(all.find("{dir}/" + e.path().filename().string()), std::string::npos)
        << e.path().filename() << " is not used by any case";
  }
  EXPECT_GE(files, 30);
}

}  // namespace

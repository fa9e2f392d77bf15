// io::OutputSet as a library: all outputs or none, the old files kept on
// rollback, directories created only for a committed run, temporary names
// within NAME_MAX, modes kept, same-file refusal. (tests/cli runs the same
// rules through the deflect binary, with devices, FIFOs and signals.)
#include "libfit/io/output_set.hpp"

#include <gtest/gtest.h>
#include <limits.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "libfit/io/error.hpp"

namespace libfit::io {
namespace {

namespace fs = std::filesystem;

class OutputSetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("output_set_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  std::string Read(const std::string& name) const {
    std::ifstream in(P(name), std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  std::vector<std::string> Listing() const {
    std::vector<std::string> v;
    for (const auto& e : fs::recursive_directory_iterator(dir_)) v.push_back(fs::relative(e.path(), dir_).string());
    std::sort(v.begin(), v.end());
    return v;
  }
  fs::path dir_;
};

TEST_F(OutputSetTest, NotCommittedLeavesEveryOldFileAndNothingElse) {
  std::ofstream(P("a.txt")) << "old a";
  {
    OutputSet out;
    out.Add(P("a.txt")) << "new a";
    out.Add(P("b.txt")) << "new b";
    out.AddDirectory(P("plots/deep"));
    out.Add(P("plots/deep/p.png")) << "png";
    EXPECT_EQ(Listing().size(), 6u);  // a.txt, two temporaries, plots, plots/deep, its temporary
  }
  EXPECT_EQ(Listing(), std::vector<std::string>{"a.txt"});
  EXPECT_EQ(Read("a.txt"), "old a");
}

TEST_F(OutputSetTest, CommitRenamesAllAndKeepsTheModeOfReplacedFiles) {
  std::ofstream(P("a.txt")) << "old a";
  ASSERT_EQ(::chmod(P("a.txt").c_str(), 0640), 0);
  OutputSet out;
  out.Add(P("a.txt")) << "new a";
  out.Add(P("b.txt")) << "new b";
  out.AddDirectory(P("plots"));
  out.Add(P("plots/p.png")) << "png";
  out.Commit();
  EXPECT_TRUE(out.committed());
  EXPECT_EQ(Listing(), (std::vector<std::string>{"a.txt", "b.txt", "plots", "plots/p.png"}));
  EXPECT_EQ(Read("a.txt"), "new a");
  EXPECT_EQ(Read("b.txt"), "new b");
  struct stat st {};
  ASSERT_EQ(::stat(P("a.txt").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 07777, 0640u);
  EXPECT_THROW(out.Commit(), std::logic_error);
}

TEST_F(OutputSetTest, SameFileTwiceOrAnInputIsRefusedBeforeAnythingIsWritten) {
  std::ofstream(P("in.csv")) << "input";
  OutputSet out;
  out.AddInput(P("in.csv"));
  EXPECT_THROW(out.Reserve(P("in.csv")), InputError);
  out.Reserve(P("x.json"));
  try {
    out.Reserve((dir_ / "." / "x.json").string());
    ADD_FAILURE() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is the same file as the output " + P("x.json")), std::string::npos) << e.what();
  }
  EXPECT_THROW(out.Reserve(dir_.string()), InputError);                    // a directory
  EXPECT_THROW(out.Reserve(P("missing/x.json")), InputError);              // no such directory
  EXPECT_EQ(Listing(), std::vector<std::string>{"in.csv"});
}

TEST_F(OutputSetTest, TemporaryNamesFitNameMaxAndStayDistinct) {
  const std::string a = std::string(250, 'a'), b = std::string(249, 'a') + "b";
  const std::string ta = fs::path(TempNameFor("d", a, 4194304, 12)).filename().string();
  const std::string tb = fs::path(TempNameFor("d", b, 4194304, 12)).filename().string();
  EXPECT_LE(ta.size(), static_cast<std::size_t>(NAME_MAX));
  EXPECT_NE(ta, tb);  // the hash tells long names apart
  EXPECT_EQ(ta.find(std::string(kTempTag)), ta.size() - std::string(kTempTag).size() - std::string("4194304.12").size());
  EXPECT_EQ(fs::path(TempNameFor(".", "short.csv", 7, 0)).string(), ".short.csv.deflect-tmp.7.0");
  // Cut at a UTF-8 character boundary.
  std::string u;
  while (u.size() < 300) u += "\xc3\xa9";
  const std::string tu = fs::path(TempNameFor("d", u, 1, 1)).filename().string();
  EXPECT_LE(tu.size(), static_cast<std::size_t>(NAME_MAX));
  const std::size_t tilde = tu.find('~');
  ASSERT_NE(tilde, std::string::npos);
  EXPECT_EQ((tilde - 1) % 2, 0u) << "a multi-byte character was split";
  // A real file of that name can be written.
  WriteFileAtomic(P(a), "x");
  EXPECT_EQ(Read(a), "x");
  EXPECT_EQ(Listing(), std::vector<std::string>{a});
}

TEST_F(OutputSetTest, StdoutIsWrittenAtCommit) {
  testing::internal::CaptureStdout();
  {
    OutputSet out;
    out.Stdout() << "never printed";
  }
  OutputSet out;
  out.Stdout() << "printed at commit\n";
  out.Add(P("f.txt")) << "f";
  out.Commit();
  EXPECT_EQ(testing::internal::GetCapturedStdout(), "printed at commit\n");
}

}  // namespace
}  // namespace libfit::io

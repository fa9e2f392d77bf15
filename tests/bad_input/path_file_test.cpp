// libfit::io::ReadPathFile regressions (found by fuzz_path_file): a value that
// must be an object but is an array threw nlohmann's invalid_iterator (no
// location, and a crash in the fuzzer) instead of a located InputError.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "libfit/io/error.hpp"
#include "libfit/io/path_file.hpp"

namespace {

std::string Slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void ExpectLocated(const std::string& seed, long line, long column, const std::string& what) {
  const std::string text = Slurp(LIBFIT_SOURCE_DIR "/tests/fuzz/corpus/path_file/" + seed);
  ASSERT_FALSE(text.empty()) << seed;
  try {
    libfit::io::ReadPathFile(text, seed);
    ADD_FAILURE() << seed << ": accepted";
  } catch (const libfit::io::InputError& e) {
    EXPECT_EQ(e.file(), seed);
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.column(), column) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(PathFile, NonObjectValuesAreLocatedErrors) {
  ExpectLocated("regress_robot_array.json", 1, 11, "/robot: expected an object");
  ExpectLocated("regress_start_array.json", 1, 67, "/start: expected an object");
  ExpectLocated("regress_to_array.json", 1, 144, "/segments/0/to: expected an object");
}

// 300 nested arrays: a recursive scan overflowed the stack on a 100000-deep
// file (segfault); the reader refuses nesting > 256 first.
TEST(PathFile, DeepNestingIsALocatedError) {
  ExpectLocated("regress_deep_nesting.json", 1, 266, "JSON nested deeper than 256 levels");
}

TEST(PathFile, BundledPathsParse) {
  for (const char* f : {"paper_lp_cp.json", "glass_transfer.json"}) {
    const std::string path = std::string(LIBFIT_SOURCE_DIR "/data/paths/") + f;
    const auto prog = libfit::io::ReadPathFile(Slurp(path), path);
    EXPECT_FALSE(prog.segments.empty()) << f;
    EXPECT_GT(prog.sample_time_s, 0.0) << f;
  }
}

}  // namespace

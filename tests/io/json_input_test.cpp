// The one located JSON parse (json_input.hpp): values as nlohmann's parser
// gives them, errors as InputError with line and column, positions of values.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

#include "libfit/io/error.hpp"
#include "libfit/io/json_input.hpp"
#include "libfit/io/path_file.hpp"

namespace libfit::io {
namespace {

// The InputError of parsing text, as "line:col: message".
std::string Error(const std::string& text) {
  try {
    ParseJsonLocated(text, "in.json");
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "in.json");
    std::string s = std::to_string(e.line());
    (s += ":") += std::to_string(e.column());
    (s += ": ") += e.detail();
    return s;
  }
  return "accepted";
}

TEST(JsonInput, ValuesAsNlohmannParsesThem) {
  const std::string text = R"({"i": 3, "n": -4, "f": 1.0, "e": 1e2, "big": 18446744073709551615,
    "huge": 18446744073709551616, "s": "a\u00e9", "a": [true, null], "o": {}})";
  const LocatedJson doc = ParseJsonLocated(text, "in.json");
  EXPECT_EQ(doc.value(), nlohmann::json::parse(text));
  EXPECT_TRUE(doc.value()["i"].is_number_unsigned());
  EXPECT_TRUE(doc.value()["n"].is_number_integer());
  EXPECT_TRUE(doc.value()["f"].is_number_float());
  EXPECT_TRUE(doc.value()["e"].is_number_float());
  EXPECT_TRUE(doc.value()["big"].is_number_unsigned());
  EXPECT_TRUE(doc.value()["huge"].is_number_float());
}

TEST(JsonInput, PositionsOfValuesAndTheirNearestParent) {
  const LocatedJson doc = ParseJsonLocated("{\n  \"a\": [1,\n    {\"b\": 2}]\n}\n", "in.json");
  long line = 0, col = 0;
  doc.LineColumn({"a", "1", "b"}, &line, &col);
  EXPECT_EQ(line, 3);
  EXPECT_EQ(col, 11);
  doc.LineColumn({"a", "1", "missing"}, &line, &col);  // the object holding it
  EXPECT_EQ(line, 3);
  EXPECT_EQ(col, 5);
  doc.LineColumn({}, &line, &col);
  EXPECT_EQ(line, 1);
  EXPECT_EQ(col, 1);
  EXPECT_TRUE(doc.Contains({"a", "0"}));
  EXPECT_FALSE(doc.Contains({"a", "2"}));
  EXPECT_FALSE(doc.Contains({"a", "1", "c"}));
  EXPECT_EQ(SplitJsonPointer("/a/1/b"), (JsonPath{"a", "1", "b"}));
  LocatedJson none;
  none.LineColumn({"a"}, &line, &col);
  EXPECT_EQ(line, 0);
  EXPECT_EQ(col, 0);
}

TEST(JsonInput, DefectsAreLocated) {
  EXPECT_EQ(Error("{\n  \"k\": 1,\n  \"x\": 2,\n  \"k\": 3\n}"),
            "4:3: duplicate key \"k\" (first at line 2): keys must be unique in an object, the last would silently win");
  // Compared decoded: "a" and "\u0061" are one key.
  EXPECT_NE(Error(R"({"a": 1, "\u0061": 2})").find("1:10: duplicate key \"a\" (first at line 1)"), std::string::npos);
  EXPECT_NE(Error("{\"x\": [1, 2e999]}").find("1:11: invalid JSON: number overflow"), std::string::npos);
  EXPECT_NE(Error("{\"x\": [1, 2],}").find("1:14: invalid JSON"), std::string::npos);
  EXPECT_EQ(Error(std::string(256, '[') + std::string(256, ']')), "accepted");
  EXPECT_EQ(Error(std::string(257, '[') + std::string(257, ']')), "1:257: JSON nested deeper than 256 levels");
  EXPECT_EQ(Error(std::string(100000, '[')), "1:257: JSON nested deeper than 256 levels");
  EXPECT_NE(Error(std::string("{}\n\0\0", 5)).find("2:1: invalid JSON"), std::string::npos);
}

// A libFuzzer crash in the former duplicate-key scan (NULs after the
// document, an escaped key past its end): a located error now.
TEST(JsonInput, NulAfterTheDocumentIsALocatedError) {
  std::ifstream in(LIBFIT_SOURCE_DIR "/tests/fuzz/corpus/path_file/regression_nul_after_document_escaped_key",
                   std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  ASSERT_FALSE(text.empty());
  try {
    ReadPathFile(text, "seed.json");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.line(), 2) << e.what();
    EXPECT_EQ(e.column(), 1) << e.what();
    EXPECT_NE(std::string(e.what()).find("invalid JSON"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace libfit::io

// Reader (docs/formats.md): every bad input is an InputError with the
// exact message and line:column; accepted variations parse to the same data.
#include "libfit/io/reader.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <random>
#include <string>
#include <thread>

#include "libfit/io/error.hpp"
#include "sweep.hpp"

namespace libfit::io {
namespace {

const std::string kHeader = "t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm\n";

std::optional<InputError> ErrorOf(const std::string& text, ReadOptions o = {}) {
  try {
    ParseLog(text, "log.csv", o);
  } catch (const InputError& e) {
    return e;
  }
  return std::nullopt;
}

// Asserts the exact "log.csv:line:col: message".
#define EXPECT_INPUT_ERROR(TEXT, LINE, COL, MSG)                                                  \
  do {                                                                                            \
    auto err_ = ErrorOf(TEXT);                                                                    \
    ASSERT_TRUE(err_.has_value()) << "no error for:\n" << (TEXT);                                 \
    EXPECT_EQ(err_->line(), (LINE));                                                              \
    EXPECT_EQ(err_->column(), (COL));                                                             \
    EXPECT_EQ(err_->detail(), (MSG));                                                             \
    EXPECT_EQ(std::string(err_->what()),                                                          \
              "log.csv:" + std::to_string(LINE) + ":" + std::to_string(COL) + ": " + (MSG));      \
  } while (0)

TEST(ReaderErrors, NonNumericCell) {
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,6\n0.1,1,abc,3,4,5,6\n", 3, 7,
                     "non-numeric value 'abc' in column 'theta_deg'");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3.5mm,4,5,6\n", 2, 7, "non-numeric value '3.5mm' in column 'x_mm'");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,foo,6\n", 2, 11, "non-numeric value 'foo' in column 'Y_mm'");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,1 2\n", 2, 13, "non-numeric value '1 2' in column 'Z_mm'");
  // Extra channels must be numeric too.
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,payload_kg\n0,1,2,3,4,5,6,heavy\n", 2, 15,
                     "non-numeric value 'heavy' in column 'payload_kg'");
  EXPECT_INPUT_ERROR(kHeader + "0,,2,3,4,5,6\n", 2, 3, "empty value in column 'z_mm'");
}

TEST(ReaderErrors, MissingRequiredColumn) {
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,X_mm,Y_mm,Z_mm\n0,1,2,4,5,6\n", 1, 1, "missing required column 'x_mm'");
  EXPECT_INPUT_ERROR("# comment\n\nz_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm\n1,2,3,4,5,6\n", 3, 1,
                     "missing required column 't_s'");
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm\n0,1,2,3,4,5\n", 1, 1, "missing required column 'Z_mm'");
}

TEST(ReaderErrors, DuplicateColumn) {
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,z_mm\n0,1,2,3,4,5,6,7\n", 1, 40,
                     "duplicate column 'z_mm' (first at column 5)");
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,temp,temp\n0,1,2,3,4,5,6,7,8\n", 1, 45,
                     "duplicate column 'temp' (first at column 40)");
  EXPECT_INPUT_ERROR("t_s,z_mm,,x_mm\n", 1, 10, "empty column name");
}

TEST(ReaderErrors, WrongNumberOfFields) {
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,6\n0.1,1,2,3,4,5\n", 3, 14, "row has 6 fields, header has 7");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,6,7,8\n", 2, 15, "row has 9 fields, header has 7");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,6,\n", 2, 15, "row has 8 fields, header has 7");
  EXPECT_INPUT_ERROR(kHeader + "0\n", 2, 2, "row has 1 fields, header has 7");
}

TEST(ReaderErrors, TimeGoingBackwards) {
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,6\n1.5,1,2,3,4,5,6\n1.25,1,2,3,4,5,6\n", 4, 1,
                     "t_s goes backwards: 1.25 < 1.5 (line 3)");
  // Column order is free: t_s last.
  EXPECT_INPUT_ERROR("z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,t_s\n1,2,3,4,5,6,2\n1,2,3,4,5,6,1\n", 3, 13,
                     "t_s goes backwards: 1 < 2 (line 2)");
}

TEST(ReaderErrors, NonFiniteAxisValues) {
  EXPECT_INPUT_ERROR(kHeader + "0,inf,2,3,4,5,6\n", 2, 3, "non-finite value 'inf' in column 'z_mm'");
  EXPECT_INPUT_ERROR(kHeader + "0,1,nan,3,4,5,6\n", 2, 5, "non-finite value 'nan' in column 'theta_deg'");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,-inf,4,5,6\n", 2, 7, "non-finite value '-inf' in column 'x_mm'");
  EXPECT_INPUT_ERROR(kHeader + "NaN,1,2,3,4,5,6\n", 2, 1, "non-finite value 'NaN' in column 't_s'");
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,x_mm,T_mm,X_mm,Y_mm,Z_mm\n0,1,2,3,Infinity,4,5,6\n", 2, 9,
                     "non-finite value 'Infinity' in column 'T_mm'");
  // inf is not "no measurement" (that is empty or nan).
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,inf,5,6\n", 2, 9, "non-finite value 'inf' in column 'X_mm'");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,1e999\n", 2, 13, "value out of range '1e999' in column 'Z_mm'");
}

TEST(ReaderErrors, EmptyFileOrHeaderOnly) {
  EXPECT_INPUT_ERROR(std::string(), 1, 1, "empty log: no header line");
  EXPECT_INPUT_ERROR("# only a comment\n\n# x_max_mm: 3697\n", 1, 1, "empty log: no header line");
  EXPECT_INPUT_ERROR("\xEF\xBB\xBF", 1, 1, "empty log: no header line");
  EXPECT_INPUT_ERROR(kHeader, 1, 1, "header only: no data rows");
  EXPECT_INPUT_ERROR("# c\n" + kHeader + "\n# trailing comment\n", 2, 1, "header only: no data rows");
}

TEST(ReaderErrors, StationNotAnInteger) {
  const std::string h = "t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,station\n";
  EXPECT_INPUT_ERROR(h + "0,1,2,3,4,5,6,1.5\n", 2, 15, "station must be a non-negative integer, got '1.5'");
  EXPECT_INPUT_ERROR(h + "0,1,2,3,4,5,6,A\n", 2, 15, "station must be a non-negative integer, got 'A'");
  EXPECT_INPUT_ERROR(h + "0,1,2,3,4,5,6,-1\n", 2, 15, "station must be a non-negative integer, got '-1'");
  EXPECT_INPUT_ERROR(h + "0,1,2,3,4,5,6,\n", 2, 15, "station must be a non-negative integer, got ''");
}

TEST(ReaderErrors, ValidNotZeroOne) {
  const std::string h = "t_s,valid,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm\n";
  EXPECT_INPUT_ERROR(h + "0,2,1,2,3,4,5,6\n", 2, 3, "valid must be 0 or 1, got '2'");
  EXPECT_INPUT_ERROR(h + "0,yes,1,2,3,4,5,6\n", 2, 3, "valid must be 0 or 1, got 'yes'");
  EXPECT_INPUT_ERROR(h + "0,10,1,2,3,4,5,6\n", 2, 3, "valid must be 0 or 1, got '10'");
  EXPECT_INPUT_ERROR(h + "0,,1,2,3,4,5,6\n", 2, 3, "valid must be 0 or 1, got ''");
}

TEST(ReaderErrors, Metadata) {
  EXPECT_INPUT_ERROR("# x_max_mm: lots\n" + kHeader + "0,1,2,3,4,5,6\n", 1, 13,
                     "metadata x_max_mm must be a positive number, got 'lots'");
  EXPECT_INPUT_ERROR("# z_max_mm: -5\n" + kHeader + "0,1,2,3,4,5,6\n", 1, 13,
                     "metadata z_max_mm must be a positive number, got '-5'");
  EXPECT_INPUT_ERROR("# robot_id: A\n" + kHeader + "0,1,2,3,4,5,6\n# robot_id: B\n", 4, 3,
                     "metadata key 'robot_id' repeated with a different value (first at line 1)");
}

TEST(ReaderErrors, ColumnsCountCharactersAfterBomAndUtf8) {
  // BOM not counted; a two-byte character counts once.
  EXPECT_INPUT_ERROR("\xEF\xBB\xBFt_s,z_mm,z_mm\n", 1, 10, "duplicate column 'z_mm' (first at column 5)");
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,temp_\xC2\xB0" "C,b\n0,1,2,3,4,5,6,1,x\n", 2, 17,
                     "non-numeric value 'x' in column 'b'");
  EXPECT_INPUT_ERROR("\xC2\xB0,t_s,\xC2\xB0\n", 1, 7, "duplicate column '\xC2\xB0' (first at column 1)");
}

TEST(ReaderErrors, InvalidUtf8InHeaderAndComments) {
  const std::string cols = "t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm,";  // 39 characters
  const std::string row = "0,1,2,3,4,5,6,7\n";
  // 0xC3 must be followed by a continuation byte; '(' is not one.
  EXPECT_INPUT_ERROR(cols + "temp_\xC3\x28" "C\n" + row, 1, 45,
                     "invalid UTF-8 (byte 0xC3) in the header line; the log must be UTF-8");
  // After comment lines and a valid two-byte character, the column counts characters.
  EXPECT_INPUT_ERROR("# a\n# b: c\n" + cols + "\xC2\xB0_\xFF\n" + row, 3, 42,
                     "invalid UTF-8 (byte 0xFF) in the header line; the log must be UTF-8");
  // Truncated sequence at the end of the line, also before a CR.
  EXPECT_INPUT_ERROR(cols + "temp_\xE2\x82\n" + row, 1, 45,
                     "invalid UTF-8 (byte 0xE2) in the header line; the log must be UTF-8");
  EXPECT_INPUT_ERROR(cols + "temp_\xE2\x82\r\n" + row, 1, 45,
                     "invalid UTF-8 (byte 0xE2) in the header line; the log must be UTF-8");
  // Overlong form, UTF-16 surrogate, above U+10FFFF, lone continuation byte.
  for (const std::string bad : {"\xC0\xAF", "\xE0\x80\xAF", "\xED\xA0\x80", "\xF4\x90\x80\x80", "\xF5\x80\x80\x80", "\x80"}) {
    const std::string hex = [&] {
      char buf[8];
      std::snprintf(buf, sizeof buf, "0x%02X", static_cast<unsigned char>(bad[0]));
      return std::string(buf);
    }();
    EXPECT_INPUT_ERROR(cols + "c" + bad + "\n" + row, 1, 41,
                       "invalid UTF-8 (byte " + hex + ") in the header line; the log must be UTF-8");
  }
  // Metadata value and key, and a plain comment.
  EXPECT_INPUT_ERROR("# robot_id: R\xFF\n" + kHeader + "0,1,2,3,4,5,6\n", 1, 14,
                     "invalid UTF-8 (byte 0xFF) in a comment line; the log must be UTF-8");
  EXPECT_INPUT_ERROR("# note: ok\n# r\xC3\x28: 1\n" + kHeader + "0,1,2,3,4,5,6\n", 2, 4,
                     "invalid UTF-8 (byte 0xC3) in a comment line; the log must be UTF-8");
  EXPECT_INPUT_ERROR(kHeader + "0,1,2,3,4,5,6\n# free text \xE9t\xE9\n", 3, 13,
                     "invalid UTF-8 (byte 0xE9) in a comment line; the log must be UTF-8");
  // Numeric cells are not UTF-8 checked: bad bytes there are non-numeric values.
  EXPECT_INPUT_ERROR(kHeader + "0,1,\xFF,3,4,5,6\n", 2, 5, "non-numeric value '\xFF' in column 'theta_deg'");
}

TEST(Reader, ValidUtf8IsKeptVerbatim) {
  // 2-, 3- and 4-byte characters, the largest code point, and U+FEFF mid-line.
  const std::string name = "temp_\xC2\xB0" "C_\xE2\x82\xAC_\xF0\x9D\x84\x9E_\xF4\x8F\xBF\xBF_\xEF\xBB\xBF";
  const std::string text = "# site: K\xC3\xB6ln \xE2\x80\x93 hall 2\n# plain \xF0\x9F\x98\x80 comment\n" +
                           kHeader.substr(0, kHeader.size() - 1) + "," + name + "\n0,1,2,3,4,5,6,21.5\n";
  const Log log = ParseLog(text, "log.csv", ReadOptions{});
  ASSERT_EQ(log.extra.size(), 1u);
  EXPECT_EQ(log.extra[0].name, name);
  EXPECT_EQ(log.header.back(), name);
  ASSERT_EQ(log.extra[0].values.size(), 1u);
  EXPECT_EQ(log.extra[0].values[0], 21.5);
  EXPECT_EQ(log.metadata.at("site"), "K\xC3\xB6ln \xE2\x80\x93 hall 2");
}

TEST(ReaderErrors, KindsRequireTheirColumns) {
  ReadOptions tr;
  tr.kind = LogKind::kTracker;
  auto e = ErrorOf("t_s,X_mm,Y_mm\n0,1,2\n", tr);
  ASSERT_TRUE(e);
  EXPECT_EQ(std::string(e->what()), "log.csv:1:1: missing required column 'Z_mm'");
  ReadOptions ct;
  ct.kind = LogKind::kController;
  e = ErrorOf("t_s,z_mm,x_mm\n0,1,2\n", ct);
  ASSERT_TRUE(e);
  EXPECT_EQ(std::string(e->what()), "log.csv:1:1: missing required column 'theta_deg'");
}

TEST(ReaderErrors, MissingFile) {
  try {
    ReadLog("/nonexistent/dir/log.csv", {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/nonexistent/dir/log.csv: cannot open: No such file or directory");
  }
}

// --- accepted input ----------------------------------------------------------

TEST(Reader, CrlfBomMetadataCommentsBlankLinesAnyOrder) {
  const std::string text =
      "\xEF\xBB\xBF# deflect log\r\n"
      "# x_max_mm: 3697\r\n"
      "#z_max_mm:2400\r\n"
      "# robot_id:  LTR-AD7FL1  \r\n"
      "\r\n"
      " Z_mm , X_mm,Y_mm,x_mm,theta_deg,z_mm,t_s,T_mm,station,valid,comp_mm,payload_kg\r\n"
      "3,1,2,100,45,1200,0.0,7000,0,1,0.25,12.5\r\n"
      "# mid comment: with colon\r\n"
      "   \r\n"
      " 3.5 ,1.5,+2.5,101,46,1201,0.01,7001,1,1,0.5,12.75\r\n"
      ",,,102,47,1202,0.02,7002,1,1,0,13\r\n"
      "9,9,9,103,48,1203,0.02,7003,2,0,0,13.25";  // no final newline
  ReadSummary s;
  Log log = ParseLog(text, "mem.csv", {}, &s);
  ASSERT_EQ(log.size(), 4u);
  EXPECT_EQ(log.metadata.size(), 3u);
  EXPECT_EQ(log.metadata.at("x_max_mm"), "3697");
  EXPECT_EQ(log.metadata.at("z_max_mm"), "2400");
  EXPECT_EQ(log.metadata.at("robot_id"), "LTR-AD7FL1");
  EXPECT_EQ(log.metadata.count("mid comment"), 0u);  // a key has no spaces: a plain comment
  const std::vector<std::string> header = {"Z_mm", "X_mm",  "Y_mm",  "x_mm",    "theta_deg", "z_mm",
                                           "t_s",  "T_mm",  "station", "valid", "comp_mm",   "payload_kg"};
  EXPECT_EQ(log.header, header);
  EXPECT_EQ(log.t_s, (std::vector<double>{0.0, 0.01, 0.02, 0.02}));
  EXPECT_EQ(log.z_mm, (std::vector<double>{1200, 1201, 1202, 1203}));
  EXPECT_EQ(log.theta_deg, (std::vector<double>{45, 46, 47, 48}));
  EXPECT_EQ(log.x_mm, (std::vector<double>{100, 101, 102, 103}));
  EXPECT_EQ(log.T_mm, (std::vector<double>{7000, 7001, 7002, 7003}));
  EXPECT_EQ(log.comp_mm, (std::vector<double>{0.25, 0.5, 0, 0}));
  EXPECT_EQ(log.station, (std::vector<int>{0, 1, 1, 2}));
  EXPECT_EQ(log.valid, (std::vector<std::uint8_t>{1, 1, 1, 0}));
  EXPECT_EQ(log.line, (std::vector<long>{7, 10, 11, 12}));
  EXPECT_TRUE(log.has_T && log.has_station && log.has_valid && log.has_comp);
  EXPECT_EQ(log.X_mm[0], 1.0);
  EXPECT_EQ(log.Y_mm[1], 2.5);
  EXPECT_EQ(log.Z_mm[1], 3.5);
  EXPECT_TRUE(log.measured(0) && log.measured(1));
  EXPECT_FALSE(log.measured(2));  // empty cells
  EXPECT_FALSE(log.measured(3));  // valid == 0
  EXPECT_TRUE(std::isnan(log.X_mm[2]) && std::isnan(log.Y_mm[2]) && std::isnan(log.Z_mm[2]));
  EXPECT_TRUE(std::isnan(log.X_mm[3]) && std::isnan(log.Y_mm[3]) && std::isnan(log.Z_mm[3]));
  ASSERT_EQ(log.extra.size(), 1u);
  EXPECT_EQ(log.extra[0].name, "payload_kg");
  EXPECT_EQ(log.extra[0].values, (std::vector<double>{12.5, 12.75, 13, 13.25}));
  ASSERT_NE(log.Find("payload_kg"), nullptr);
  EXPECT_EQ(log.Find("payload_kg"), &log.extra[0].values);
  EXPECT_EQ(log.Find("T_mm"), &log.T_mm);
  EXPECT_EQ(log.Find("nope"), nullptr);
  // Counts: nothing dropped silently.
  EXPECT_EQ(s.rows, 4u);
  EXPECT_EQ(s.lines, 12u);
  EXPECT_EQ(s.comment_lines, 5u);
  EXPECT_EQ(s.metadata_lines, 3u);
  EXPECT_EQ(s.blank_lines, 2u);
  EXPECT_EQ(s.missing_measurements, 2u);
  EXPECT_EQ(s.invalid_rows, 1u);
  EXPECT_EQ(s.empty_xyz_rows, 1u);
  EXPECT_EQ(s.bytes, text.size());
  EXPECT_TRUE(s.bom);
  EXPECT_TRUE(s.crlf);
  EXPECT_EQ(s.rows + s.comment_lines + s.blank_lines + 1 /*header*/, s.lines);
}

TEST(Reader, NanCellsAreMissingMeasurements) {
  const std::string text = kHeader +
                           "0,1,2,3,nan,5,6\n"
                           "1,1,2,3,4,NaN,6\n"
                           "2,1,2,3,4,5,NAN\n"
                           "3,1,2,3, ,5,6\n"
                           "4,1,2,3,4,5,6\n"
                           "5,1,2,3,-nan,5,6\n";
  ReadSummary s;
  Log log = ParseLog(text, "n.csv", {}, &s);
  ASSERT_EQ(log.size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(log.measured(i), i == 4) << i;
    if (i != 4) {
      EXPECT_TRUE(std::isnan(log.X_mm[i]) && std::isnan(log.Y_mm[i]) && std::isnan(log.Z_mm[i])) << i;
    }
  }
  EXPECT_EQ(s.missing_measurements, 5u);
  EXPECT_EQ(s.empty_xyz_rows, 5u);
  EXPECT_EQ(s.invalid_rows, 0u);
  // Defaults of absent optional columns.
  EXPECT_FALSE(log.has_T || log.has_station || log.has_valid || log.has_comp);
  EXPECT_EQ(log.T_mm, std::vector<double>(6, 0.0));
  EXPECT_EQ(log.comp_mm, std::vector<double>(6, 0.0));
  EXPECT_EQ(log.station, std::vector<int>(6, 0));
  EXPECT_EQ(log.valid, std::vector<std::uint8_t>(6, 1));
}

TEST(Reader, RepeatedTimeIsAllowed) {
  Log log = ParseLog(kHeader + "1,1,2,3,4,5,6\n1,1,2,3,4,5,6\n", "r.csv", {});
  EXPECT_EQ(log.size(), 2u);
}

TEST(Reader, TrackerAndControllerKinds) {
  ReadOptions tr;
  tr.kind = LogKind::kTracker;
  Log t = ParseLog("t_s,X_mm,Y_mm,Z_mm,valid,station,temp_C\n0,1,2,3,1,2,20.5\n0.01,,,,0,2,20.6\n", "t.csv", tr);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_TRUE(t.z_mm.empty() && t.theta_deg.empty() && t.x_mm.empty() && t.T_mm.empty());
  EXPECT_EQ(t.Find("z_mm"), nullptr);
  EXPECT_EQ(t.station, (std::vector<int>{2, 2}));
  EXPECT_TRUE(t.measured(0));
  EXPECT_FALSE(t.measured(1));
  ASSERT_EQ(t.extra.size(), 1u);
  EXPECT_EQ(t.extra[0].name, "temp_C");
  ReadOptions ct;
  ct.kind = LogKind::kController;
  Log c = ParseLog("t_s,z_mm,theta_deg,x_mm,arm_id\n0,1,2,3,1\n", "c.csv", ct);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_TRUE(c.X_mm.empty() && c.valid.empty() && c.station.empty());
  EXPECT_FALSE(c.measured(0));
  EXPECT_EQ(c.T_mm, std::vector<double>{0.0});
  ASSERT_EQ(c.extra.size(), 1u);
  EXPECT_EQ(c.extra[0].name, "arm_id");
}

// --- files: round trip, mmap and block paths, provenance ------------------------

class TempDir {
 public:
  TempDir() {
    char tmpl[] = "/tmp/deflect_reader_XXXXXX";
    path_ = ::mkdtemp(tmpl);
  }
  ~TempDir() { std::system(("rm -rf '" + path_ + "'").c_str()); }
  std::string File(const std::string& n) const { return path_ + "/" + n; }

 private:
  std::string path_;
};

std::string Sha256Sum(const std::string& file) {
  std::string out;
  FILE* p = ::popen(("sha256sum '" + file + "'").c_str(), "r");
  if (p == nullptr) return out;
  char buf[256];
  if (std::fgets(buf, sizeof buf, p) != nullptr) out = std::string(buf).substr(0, 64);
  ::pclose(p);
  return out;
}

struct Truth {
  std::vector<double> t, z, th, x, T, X, Y, Z, pay;
  std::vector<int> st, va;
};

// A tiny log written here with %.17g (shortest round-trip text), random values.
std::string WriteCsv(const Truth& tr, bool crlf) {
  std::string s = "# x_max_mm: 3697\n";
  s += "t_s,x_mm,z_mm,theta_deg,T_mm,X_mm,Y_mm,Z_mm,station,valid,payload_kg";
  s += crlf ? "\r\n" : "\n";
  char buf[512];
  for (std::size_t i = 0; i < tr.t.size(); ++i) {
    std::string xyz;
    if (std::isnan(tr.X[i])) {
      xyz = ",,";
    } else {
      std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g", tr.X[i], tr.Y[i], tr.Z[i]);
      xyz = buf;
    }
    std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g,%s,%d,%d,%.17g%s", tr.t[i], tr.x[i], tr.z[i],
                  tr.th[i], tr.T[i], xyz.c_str(), tr.st[i], tr.va[i], tr.pay[i], crlf ? "\r\n" : "\n");
    s += buf;
  }
  return s;
}

Truth RandomTruth(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-5000, 5000);
  Truth tr;
  double t = 1.7e9 * (seed % 2);  // also epoch-sized times
  for (std::size_t i = 0; i < n; ++i) {
    t += std::uniform_real_distribution<double>(0, 0.02)(rng) * (i % 7 != 3);  // some repeated times
    tr.t.push_back(t);
    tr.z.push_back(u(rng)), tr.th.push_back(u(rng) * 1e-3), tr.x.push_back(u(rng) * 1e5);
    tr.T.push_back(u(rng) * 1e-30), tr.pay.push_back(u(rng));
    const bool miss = rng() % 5 == 0;
    tr.X.push_back(miss ? NAN : u(rng)), tr.Y.push_back(miss ? NAN : u(rng)), tr.Z.push_back(miss ? NAN : u(rng));
    tr.st.push_back(static_cast<int>(rng() % 3));
    tr.va.push_back(1);
  }
  return tr;
}

void ExpectEqualTruth(const Log& log, const Truth& tr) {
  ASSERT_EQ(log.size(), tr.t.size());
  EXPECT_EQ(log.t_s, tr.t);
  EXPECT_EQ(log.z_mm, tr.z);
  EXPECT_EQ(log.theta_deg, tr.th);
  EXPECT_EQ(log.x_mm, tr.x);
  EXPECT_EQ(log.T_mm, tr.T);
  EXPECT_EQ(log.station, tr.st);
  ASSERT_EQ(log.extra.size(), 1u);
  EXPECT_EQ(log.extra[0].values, tr.pay);
  for (std::size_t i = 0; i < tr.t.size(); ++i) {
    if (std::isnan(tr.X[i])) {
      EXPECT_FALSE(log.measured(i));
    } else {
      EXPECT_EQ(log.X_mm[i], tr.X[i]);
      EXPECT_EQ(log.Y_mm[i], tr.Y[i]);
      EXPECT_EQ(log.Z_mm[i], tr.Z[i]);
    }
  }
}

TEST(Reader, RoundTripFileExactAndSha256) {
  TempDir dir;
  for (int k = 0; k < 4; ++k) {
    const Truth tr = RandomTruth(500, libfit::test::Seed() + static_cast<std::uint64_t>(k));
    const std::string path = dir.File("log" + std::to_string(k) + ".csv");
    {
      std::ofstream f(path, std::ios::binary);
      f << WriteCsv(tr, k % 2 == 1);
    }
    ReadSummary s;
    Log log = ReadLog(path, {}, &s);
    ExpectEqualTruth(log, tr);
    EXPECT_EQ(log.path, path);
    EXPECT_EQ(log.metadata.at("x_max_mm"), "3697");
    EXPECT_EQ(log.sha256, Sha256Sum(path));  // independent: coreutils
    EXPECT_EQ(log.sha256.size(), 64u);
    EXPECT_EQ(s.crlf, k % 2 == 1);
  }
}

// A pipe cannot be mmap'ed: the block reader, with a block much smaller than
// the input and a line longer than a block, gives the same log.
TEST(Reader, PipeUsesBlockReaderWithSameResult) {
  TempDir dir;
  const Truth tr = RandomTruth(3000, libfit::test::Seed());
  std::string text = WriteCsv(tr, false);
  const std::string long_comment = "# " + std::string(10000, 'c') + "\n";
  text.insert(0, long_comment);
  const std::string fifo = dir.File("pipe.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    std::ofstream f(fifo, std::ios::binary);
    f << text;
  });
  ReadOptions o;
  o.block_bytes = 4096;
  ReadSummary s;
  Log log = ReadLog(fifo, o, &s);
  writer.join();
  ExpectEqualTruth(log, tr);
  Log mem = ParseLog(text, fifo, o);
  EXPECT_EQ(log.sha256, mem.sha256);
  EXPECT_EQ(log.line, mem.line);
  EXPECT_EQ(s.bytes, text.size());
  EXPECT_EQ(s.comment_lines, 2u);
}

TEST(Reader, ErrorsFromFilesNameThePath) {
  TempDir dir;
  const std::string path = dir.File("bad.csv");
  {
    std::ofstream f(path, std::ios::binary);
    f << kHeader << "0,1,2,3,4,5,6\n0.5,1,2,3,4,5,x\n";
  }
  try {
    ReadLog(path, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":3:15: non-numeric value 'x' in column 'Z_mm'");
  }
  const std::string empty = dir.File("empty.csv");
  { std::ofstream f(empty); }
  try {
    ReadLog(empty, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), empty + ":1:1: empty log: no header line");
  }
}

// Seeded mutation sweep (--sweeps=N): random byte edits of a valid log either
// parse or raise InputError with a location inside the input; never another
// exception or a crash (run under the sanitizer build too).
TEST(Reader, MutatedInputsParseOrRaiseInputError) {
  const Truth tr = RandomTruth(12, libfit::test::Seed());
  const std::string base = "# robot_id: X\n" + WriteCsv(tr, true);
  std::mt19937_64 rng(libfit::test::Seed());
  const char alphabet[] = ",\r\n#: .-+0123456789eEnaNiIf\xEF\xBB\xBF\xC2\xB0x";
  std::size_t ok = 0, errors = 0;
  for (int k = 0; k < libfit::test::Sweeps(); ++k) {
    std::string s = base;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % (s.size() + 1);
      const char c = alphabet[rng() % (sizeof alphabet - 1)];
      switch (rng() % 3) {
        case 0: s.insert(pos, 1, c); break;
        case 1: if (pos < s.size()) s.erase(pos, 1); break;
        default: if (pos < s.size()) s[pos] = c; break;
      }
    }
    if (rng() % 5 == 0) s.resize(rng() % (s.size() + 1));
    const long lines = static_cast<long>(std::count(s.begin(), s.end(), '\n')) + 1;
    try {
      ReadSummary sum;
      const Log log = ParseLog(s, "m.csv", {}, &sum);
      ++ok;
      ASSERT_EQ(log.size(), sum.rows);
      for (std::size_t i = 0; i < log.size(); ++i) {
        ASSERT_TRUE(std::isfinite(log.t_s[i]) && std::isfinite(log.z_mm[i]) && std::isfinite(log.x_mm[i]));
        if (i > 0) {
          ASSERT_GE(log.t_s[i], log.t_s[i - 1]);
        }
      }
    } catch (const InputError& e) {
      ++errors;
      ASSERT_GE(e.line(), 1) << e.what();
      ASSERT_LE(e.line(), lines) << e.what();
      ASSERT_GE(e.column(), 1) << e.what();
    }
  }
  EXPECT_GT(ok, 0u);
  EXPECT_GT(errors, 0u);
}

TEST(Reader, InvalidOptionsAreRejected) {
  ReadOptions o;
  o.block_bytes = 10;
  std::string err;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_FALSE(err.empty());
  EXPECT_THROW(ParseLog(kHeader + "0,1,2,3,4,5,6\n", "x", o), std::invalid_argument);
}

TEST(ReaderErrors, SeparatorsAndLineBreaksThatAreNotTheFormat) {
  // CR-only line breaks: the whole file is one line (was reported as an empty log).
  EXPECT_INPUT_ERROR("# x_max_mm: 3697\r" + std::string("t_s,z_mm\r0,1\r"), 1, 17,
                     "carriage return inside a line: the file's line breaks are CR only (classic Mac); "
                     "convert it to LF or CRLF line endings");
  EXPECT_INPUT_ERROR("t_s;z_mm;theta_deg;x_mm;X_mm;Y_mm;Z_mm\n0;1;2;3;4;5;6\n", 1, 4,
                     "the header is separated by ';' (6, against 0 commas): the log must be comma-separated; "
                     "missing required column 't_s'");
  EXPECT_INPUT_ERROR("t_s\tz_mm\ttheta_deg\tx_mm\tX_mm\tY_mm\tZ_mm\n0\t1\t2\t3\t4\t5\t6\n", 1, 4,
                     "the header is separated by tabs (6, against 0 commas): the log must be comma-separated; "
                     "missing required column 't_s'");
  // A comma log that lacks a column is still just missing it.
  EXPECT_INPUT_ERROR("t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,note;a;b\n0,1,2,3,4,5,6\n", 1, 1, "missing required column 'Z_mm'");
}

// A line longer than max_line_bytes is refused where it starts, whether it is
// the last one (mmap) or read in blocks (a pipe), before the rest is read.
TEST(ReaderErrors, LineLongerThanTheMaximum) {
  ReadOptions o;
  o.max_line_bytes = 64;
  const std::string text = kHeader + "0,1,2,3,4,5,6\n" + std::string(200, '7') + "\n0,1,2,3,4,5,6\n";
  const auto e = ErrorOf(text, o);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->line(), 3);
  EXPECT_EQ(e->column(), 1);
  EXPECT_EQ(e->detail(), "line longer than 64 bytes (the longest a log line may be)");
  const auto nul = ErrorOf(kHeader + std::string(100, '\0'), o);
  ASSERT_TRUE(nul.has_value());
  EXPECT_EQ(nul->detail(), "line longer than 64 bytes (the longest a log line may be); NUL bytes: not a text file");
  EXPECT_EQ(nul->line(), 2);
  TempDir dir;
  const std::string fifo = dir.File("pipe.csv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  std::thread writer([&] {
    std::ofstream f(fifo, std::ios::binary);
    f << text;
  });
  o.block_bytes = 4096;
  try {
    ReadLog(fifo, o);
    ADD_FAILURE() << "no error";
  } catch (const InputError& err) {
    EXPECT_EQ(err.line(), 3);
    EXPECT_EQ(err.detail(), "line longer than 64 bytes (the longest a log line may be)");
  }
  writer.join();
  // Exactly the maximum is fine.
  o.max_line_bytes = kHeader.size() - 1;
  EXPECT_NO_THROW(ParseLog(kHeader + "0,1,2,3,4,5,6\n", "log.csv", o));
}

// What from_chars refuses but a user may write: a leading '+' and numbers below
// the smallest double (underflow to 0 or a subnormal); overflow stays an error.
TEST(Reader, PlusSignAndUnderflowAreNumbers) {
  const Log log = ParseLog(kHeader + "0,+1200,-90,1e-400,+4.5,-1e-330,2e-310\n# x_max_mm: +3697\n", "log.csv", ReadOptions{});
  EXPECT_EQ(log.z_mm[0], 1200.0);
  EXPECT_EQ(log.x_mm[0], 0.0);
  EXPECT_EQ(log.X_mm[0], 4.5);
  EXPECT_EQ(log.Y_mm[0], -0.0);
  EXPECT_TRUE(std::signbit(log.Y_mm[0]));
  EXPECT_EQ(log.Z_mm[0], 2e-310);  // subnormal, exactly as strtod reads it
  EXPECT_EQ(log.metadata.at("x_max_mm"), "+3697");
  EXPECT_INPUT_ERROR(kHeader + "0,1e400,2,3,4,5,6\n", 2, 3, "value out of range '1e400' in column 'z_mm'");
  EXPECT_INPUT_ERROR(kHeader + "0,+-1,2,3,4,5,6\n", 2, 3, "non-numeric value '+-1' in column 'z_mm'");
  EXPECT_INPUT_ERROR(kHeader + "0,++1,2,3,4,5,6\n", 2, 3, "non-numeric value '++1' in column 'z_mm'");
}

// Wide headers: duplicates and their columns found in linear time, positions exact.
TEST(ReaderErrors, DuplicateInAWideHeaderIsLocated) {
  std::string header = "t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm";
  long col_of_c5 = 0;
  for (int i = 0; i < 20000; ++i) {
    if (i == 5) col_of_c5 = static_cast<long>(header.size()) + 2;
    header += ",c" + std::to_string(i);
  }
  const long dup_col = static_cast<long>(header.size()) + 2;
  EXPECT_INPUT_ERROR(header + ",c5\n", 1, dup_col, "duplicate column 'c5' (first at column " + std::to_string(col_of_c5) + ")");
  std::string row = "0,0,0,0,0,0,0";
  for (int i = 0; i < 20000; ++i) row += ",1";
  const Log log = ParseLog(header + "\n" + row + "\n", "log.csv", ReadOptions{});
  ASSERT_EQ(log.extra.size(), 20000u);
  EXPECT_EQ(log.extra[19999].name, "c19999");
  EXPECT_EQ(log.extra[19999].values[0], 1.0);
}

TEST(Reader, MetadataLinesAreKept) {
  const Log log = ParseLog("# robot_id: R1\n\n# x_max_mm: 3697\n" + kHeader + "0,1,2,3,4,5,6\n", "log.csv", ReadOptions{});
  EXPECT_EQ(log.metadata_line.at("robot_id"), 1);
  EXPECT_EQ(log.metadata_line.at("x_max_mm"), 3);
}

}  // namespace
}  // namespace libfit::io

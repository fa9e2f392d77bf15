// Tracker exports (tracker_export.hpp) on the real Leica AT960 export of the
// HUST_NC_Robot dataset (Zhang, Peng, Tang, Yan, Zhang, Deng (2023),
// "HUST_NC_Robot", Mendeley Data, V1, doi: 10.17632/srxktn4752.1; fixture
// tests/data/tracker_exports/, byte for byte), and on re-encoded or edited
// copies of it. Expected values are read off the file by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "libfit/io/error.hpp"
#include "libfit/io/time_stamp.hpp"
#include "libfit/io/tracker_export.hpp"

namespace libfit::io {
namespace {

const std::string kFixture = LIBFIT_SOURCE_DIR "/tests/data/tracker_exports/leica_tracker_pilot_40pts.csv";

std::string Bytes() {
  std::ifstream in(kFixture, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::vector<double>& Ch(const Log& log, const std::string& name) {
  const std::vector<double>* v = log.Find(name);
  if (!v) throw std::runtime_error("no channel " + name);
  return *v;
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size())) s.replace(p, from.size(), to);
  return s;
}

// The fixture's two non-ASCII bytes (micro sign 0xB5, degree sign 0xB0) as UTF-8.
std::string ToUtf8(const std::string& cp1252) {
  std::string o;
  for (char c : cp1252) {
    const auto u = static_cast<unsigned char>(c);
    if (u == 0xB5 || u == 0xB0) {
      o += '\xC2';
      o += c;
    } else {
      EXPECT_LT(u, 0x80);  // the fixture has no other non-ASCII byte
      o += c;
    }
  }
  return o;
}

// Checks the values read off the file by hand.
void ExpectFixtureValues(const Log& log) {
  ASSERT_EQ(log.size(), 40u);
  EXPECT_EQ(log.metadata.at("time_origin"), "2022-10-11T15:06:48.043");
  EXPECT_EQ(log.metadata.at("oriented_to_gravity"), "false");
  EXPECT_EQ(log.metadata.at("target"), "TMC 30-B #5320");
  EXPECT_DOUBLE_EQ(log.t_s[0], 0.0);
  EXPECT_NEAR(log.t_s[1], 7.519, 1e-9);     // 15:06:55.562 - 15:06:48.043
  EXPECT_NEAR(log.t_s[39], 369.939, 1e-9);  // 15:12:57.982 - 15:06:48.043
  EXPECT_DOUBLE_EQ(log.X_mm[0], 754.0);
  EXPECT_DOUBLE_EQ(log.Y_mm[0], -3193.366);
  EXPECT_DOUBLE_EQ(log.Z_mm[0], 303.745);
  EXPECT_DOUBLE_EQ(log.X_mm[39], 1302.469);
  EXPECT_DOUBLE_EQ(log.Z_mm[39], 533.413);
  EXPECT_EQ(log.line[0], 2);
  EXPECT_EQ(log.line[39], 41);
  for (auto v : log.valid) EXPECT_EQ(v, 1);
  // U(95) = 0.004, U(95) X/Y/Z = 0.003, 0.001, 0.003 mm: standard uncertainty = U(95) / 2.
  EXPECT_DOUBLE_EQ(Ch(log, "u_mm")[0], 0.002);
  EXPECT_DOUBLE_EQ(Ch(log, "u_X_mm")[0], 0.0015);
  EXPECT_DOUBLE_EQ(Ch(log, "u_Y_mm")[0], 0.0005);
  EXPECT_DOUBLE_EQ(Ch(log, "u_Z_mm")[0], 0.0015);
  // Line 28 prints U(95) Y = 0 (rounded to 0.001 mm): half the last digit, / 2.
  EXPECT_EQ(log.line[26], 28);
  EXPECT_DOUBLE_EQ(Ch(log, "u_Y_mm")[26], 0.00025);
  EXPECT_DOUBLE_EQ(Ch(log, "tilt_deg")[0], 29.9385);
  EXPECT_DOUBLE_EQ(Ch(log, "probe_q3")[0], 0.779364);
  EXPECT_DOUBLE_EQ(Ch(log, "image_rms_um")[0], 0.22);
  EXPECT_DOUBLE_EQ(Ch(log, "air_temp_C")[0], 22.8);
  EXPECT_DOUBLE_EQ(Ch(log, "air_pressure_hPa")[0], 1018.0);
  EXPECT_DOUBLE_EQ(Ch(log, "air_humidity_pct")[11], 32.0);  // line 13
  EXPECT_DOUBLE_EQ(Ch(log, "air_humidity_pct")[12], 31.0);  // line 14
  EXPECT_EQ(log.Find("target_id"), nullptr);  // one target
  const std::vector<std::string> header = {"t_s",      "X_mm",     "Y_mm",     "Z_mm",         "valid",
                                           "u_mm",     "u_X_mm",   "u_Y_mm",   "u_Z_mm",       "tilt_deg",
                                           "probe_q0", "probe_q1", "probe_q2", "probe_q3",     "image_rms_um",
                                           "air_temp_C", "air_pressure_hPa", "air_humidity_pct"};
  EXPECT_EQ(log.header, header);
}

TEST(TrackerExport, RealLeicaFileAsWritten) {
  const std::string b = Bytes();
  ASSERT_EQ(b.size(), 6651u);
  EXPECT_EQ(DetectExportFormat(b), ExportFormat::kLeica);
  ExportSummary s;
  const Log log = ParseTrackerExport(b, "pilot.csv", ExportOptions{}, &s);
  EXPECT_EQ(s.format, ExportFormat::kLeica);
  EXPECT_EQ(s.encoding, "windows-1252");
  EXPECT_TRUE(s.crlf);
  EXPECT_EQ(s.rows, 40u);
  ExpectFixtureValues(log);
  EXPECT_EQ(log.sha256, "2f8f1d963ba636e67ead6ba2da40fd86c71abbf2ec5c2cab281f2ea9d41b79ba");
}

TEST(TrackerExport, Utf8WithAndWithoutBomAndLfReadTheSame) {
  const std::string utf8 = ToUtf8(Bytes());
  for (const std::string& v : {"\xEF\xBB\xBF" + utf8, utf8, Replace(utf8, "\r\n", "\n")}) {
    ExportSummary s;
    const Log log = ParseTrackerExport(v, "pilot.csv", ExportOptions{}, &s);
    EXPECT_EQ(s.encoding, v.rfind("\xEF\xBB\xBF", 0) == 0 ? "utf-8 (BOM)" : "utf-8");
    ExpectFixtureValues(log);
  }
}

TEST(TrackerExport, LengthUnitsConverted) {
  const std::string b = Bytes();
  const Log m = ParseTrackerExport(Replace(b, "X  [mm]", "X  [m]"), "m.csv", ExportOptions{});
  EXPECT_DOUBLE_EQ(m.X_mm[0], 754000.0);
  EXPECT_DOUBLE_EQ(m.Y_mm[0], -3193.366);
  const Log in = ParseTrackerExport(Replace(b, "U(95)  [mm]", "U(95)  [in]"), "in.csv", ExportOptions{});
  EXPECT_NEAR(in.Find("u_mm")->front(), 0.004 * 25.4 / 2.0, 1e-15);
  EXPECT_THROW(ParseTrackerExport(Replace(b, "Z  [mm]", "Z  [furlong]"), "f.csv", ExportOptions{}), InputError);
}

TEST(TrackerExport, SemicolonsAndDecimalCommas) {
  // Every cell but the time stamp with a decimal comma, ';' between cells.
  std::istringstream in(Bytes());
  std::string out, line;
  bool header = true;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    for (std::size_t k = 0; k < cells.size(); ++k) {
      if (!header && k != 17) cells[k] = Replace(cells[k], ".", ",");
      out += (k ? ";" : "") + cells[k];
    }
    out += "\n";
    header = false;
  }
  ExportSummary s;
  const Log log = ParseTrackerExport(out, "semi.csv", ExportOptions{}, &s);
  EXPECT_EQ(s.separator, ';');
  ExpectFixtureValues(log);
}

TEST(TrackerExport, ErrorsNameLineAndColumn) {
  const std::string b = Bytes();
  auto where = [&](const std::string& bytes) -> std::string {
    try {
      ParseTrackerExport(bytes, "e.csv", ExportOptions{});
    } catch (const InputError& e) {
      return std::to_string(e.line()) + ":" + std::to_string(e.column()) + " " + e.detail();
    }
    return "no error";
  };
  // OTG Applied TRUE on line 10 only (column 19: after 18 cells).
  const std::string row9 = "681.114,-3310.042,-242.49,0.016,0.01,0.002,0.012,10.0068,-0.265317,-0.006368,0.673843,0.689566,0.3,TMC 30-B #5320,22.8,1018,32,'11.10.2022 15:08:01.542,FALSE,";
  ASSERT_NE(b.find(row9), std::string::npos);
  std::string otg = Replace(b, row9, Replace(row9, "FALSE", "TRUE"));
  const long col = static_cast<long>(row9.find("FALSE")) + 1;
  EXPECT_EQ(where(otg).substr(0, std::to_string(col).size() + 3), "10:" + std::to_string(col));
  EXPECT_NE(where(otg).find("changes within the export (line 2 has FALSE)"), std::string::npos) << where(otg);
  // Month 13 on line 10.
  const std::string bad = Replace(b, "'11.10.2022 15:08:01.542", "'11.13.2022 15:08:01.542");
  EXPECT_EQ(where(bad).rfind("10:" + std::to_string(row9.find('\'') + 1) + " time stamp", 0), 0u) << where(bad);
  EXPECT_NE(where(bad).find("month 13"), std::string::npos);
  // A point marked for deletion.
  EXPECT_NE(where(Replace(b, "15:08:01.542,FALSE,", "15:08:01.542,FALSE,X")).find("marked for deletion"), std::string::npos);
  // No Y column: at the header line.
  EXPECT_EQ(where(Replace(b, "Y  [mm]", "W  [mm]")).rfind("1:1 missing required column Y", 0), 0u);
}

TEST(TimeStamp, CalendarAndFormats) {
  TimeStamp a, b;
  std::string err;
  ASSERT_TRUE(ParseTimeStamp("'31.12.2022 23:59:59.999", &a, &err)) << err;
  ASSERT_TRUE(ParseTimeStamp("2023-01-01T00:00:00.001", &b, &err)) << err;
  double d = 0;
  ASSERT_TRUE(SecondsBetween(a, b, &d));
  EXPECT_NEAR(d, 0.002, 1e-12);
  ASSERT_TRUE(ParseTimeStamp("29.02.2024 12:00:00", &a, &err)) << err;
  EXPECT_EQ(FormatIsoTime(a), "2024-02-29T12:00:00");
  EXPECT_FALSE(ParseTimeStamp("29.02.2023 12:00:00", &a, &err));  // not a leap year
  EXPECT_FALSE(ParseTimeStamp("11.10.2022 24:00:00", &a, &err));
  EXPECT_FALSE(ParseTimeStamp("11.10.2022", &a, &err));
  // 1970-01-01 + 19276 days = 2022-10-11 (days_from_civil cross-checked by hand: 52 years, 13 leap days).
  ASSERT_TRUE(ParseTimeStamp("2022-10-11T15:06:48.043Z", &a, &err)) << err;
  EXPECT_EQ(a.us, ((19276LL * 86400 + 15 * 3600 + 6 * 60 + 48) * 1000000) + 43000);
  EXPECT_EQ(FormatIsoTime(a), "2022-10-11T15:06:48.043Z");
  ASSERT_TRUE(ParseTimeStamp("2022-10-11T17:06:48.043+02:00", &b, &err)) << err;
  EXPECT_EQ(a.us, b.us);
  ASSERT_TRUE(ParseTimeStamp("2022-10-11T15:06:48", &b, &err));
  EXPECT_FALSE(SecondsBetween(a, b, &d));  // zoned vs local
}

TEST(TrackerExport, PointLists) {
  const std::string with_header =
      "Point,X [m],Y [m],Z [m],Time\r\nP1,1.5,2,3,'11.10.2022 15:06:48.043\r\nP2,1.6,2.25,-3,'11.10.2022 15:06:50.000\r\n";
  EXPECT_EQ(DetectExportFormat(with_header), ExportFormat::kPoints);
  const Log a = ParseTrackerExport(with_header, "p.csv", ExportOptions{});
  ASSERT_EQ(a.size(), 2u);
  EXPECT_DOUBLE_EQ(a.X_mm[1], 1600.0);
  EXPECT_DOUBLE_EQ(a.Y_mm[1], 2250.0);
  EXPECT_DOUBLE_EQ(a.Z_mm[1], -3000.0);
  EXPECT_NEAR(a.t_s[1], 1.957, 1e-9);
  EXPECT_EQ(a.metadata.at("time_origin"), "2022-10-11T15:06:48.043");
  EXPECT_EQ(a.metadata.at("point_names"), "P1,P2");

  const Log b = ParseTrackerExport("A,1,2,3\nB,4,5,6\n", "h.csv", ExportOptions{});  // no header: mm, no time
  ASSERT_EQ(b.size(), 2u);
  EXPECT_DOUBLE_EQ(b.Z_mm[1], 6.0);
  EXPECT_EQ(b.metadata.at("time").rfind("none", 0), 0u);

  const Log c = ParseTrackerExport("name,X_mm,Y_mm,Z_mm,time\nq,1,2,3,12.5\nr,1,2,3,20\n", "s.csv", ExportOptions{});
  EXPECT_DOUBLE_EQ(c.t_s[1], 20.0);  // seconds as given
  EXPECT_EQ(c.metadata.count("time_origin"), 0u);

  ExportOptions force;
  force.format = ExportFormat::kLeica;  // --format overrides: a point list read as Leica lacks bracketed units
  EXPECT_THROW(ParseTrackerExport("A,1,2,3\n", "h.csv", force), InputError);
}

TEST(TrackerExport, ContractLogsAreNotExports) {
  EXPECT_EQ(DetectExportFormat("# robot_id: x\nt_s,X_mm,Y_mm,Z_mm\n0,1,2,3\n"), ExportFormat::kAuto);
  EXPECT_EQ(DetectExportFormat("t_s,z_mm,theta_deg,x_mm\n0,1,2,3\n"), ExportFormat::kAuto);
  EXPECT_THROW(ParseTrackerExport("t_s,z_mm,theta_deg,x_mm\n0,1,2,3\n", "c.csv", ExportOptions{}), InputError);
}

}  // namespace
}  // namespace libfit::io

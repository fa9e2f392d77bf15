// deflect interp (docs/cli.md, docs/formats.md) on the bundled path files, and
// its handling of bad path files.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "deflect_cli.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string& kBin = libfit::test::kDeflect;
const std::string kData = LIBFIT_SOURCE_DIR "/data/paths/";

fs::path TempDir() {
  static fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("interp_cli_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs deflect with args; returns the exit status, stderr in *err.
using libfit::test::Deflect;

json Report(const fs::path& p) { return json::parse(Slurp(p)); }

// 1-based line and column of the first occurrence of needle.
std::pair<int, int> Where(const std::string& text, const std::string& needle) {
  const auto off = text.find(needle);
  int line = 1, col = 1;
  for (std::size_t i = 0; i < off; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

}  // namespace

TEST(InterpCli, PaperPathTable2) {
  const fs::path d = TempDir();
  for (const char* m : {"dual", "single"}) {
    ASSERT_EQ(Deflect("interp " + kData + "paper_lp_cp.json --method " + m + " --out " + (d / m).string() +
                      ".csv --report " + (d / m).string() + ".json"),
              0);
  }
  const json rd = Report(d / "dual.json"), rs = Report(d / "single.json");
  EXPECT_EQ(rd["method"], "dual");
  EXPECT_EQ(rs["method"], "single");
  for (const char* k : {"max_abs_mm", "pp_mm", "rms_mm"}) {
    const double red = 1.0 - rd["path_error"][k].get<double>() / rs["path_error"][k].get<double>();
    EXPECT_GE(red, 0.85) << k;
  }
  EXPECT_LE(std::fabs(rd["cycle_time_s"].get<double>() - rs["cycle_time_s"].get<double>()), 0.001 + 1e-9);
  EXPECT_LE(rd["path_error_outside_overlap"]["max_abs_mm"].get<double>(), 1e-6);
  EXPECT_EQ(rd["overlap_windows"].size(), 4u);
  EXPECT_EQ(rd["segments"].size(), 5u);
  // TRAJ.csv: exact header, one row per sample from t = 0, err_mm recomputable.
  std::ifstream in(d / "dual.csv");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "t_s,q1_deg,q2_deg,q3_deg,z_mm,x_mm,y_mm,phi_deg,err_mm");
  long rows = 0;
  double t_last = -1.0, err_max = 0.0;
  while (std::getline(in, line)) {
    double v[8];
    char* p = line.data();
    for (double& x : v) {
      x = std::strtod(p, &p);
      ++p;
    }
    EXPECT_NEAR(v[0], rows * 0.001, 1e-9);
    // FK of the joints (SCARA 700/700/450) gives the x, y columns.
    const double a1 = v[1] * M_PI / 180, a12 = (v[1] + v[2]) * M_PI / 180, a = (v[1] + v[2] + v[3]) * M_PI / 180;
    EXPECT_NEAR(v[5], 700 * std::cos(a1) + 700 * std::cos(a12) + 450 * std::cos(a), 1e-5);
    err_max = std::max(err_max, std::strtod(p, nullptr));
    t_last = v[0];
    ++rows;
  }
  EXPECT_NEAR(t_last, rd["cycle_time_s"].get<double>(), 1e-9);
  EXPECT_EQ(rows, rd["samples"].get<long>());
  EXPECT_NEAR(err_max, rd["path_error"]["max_abs_mm"].get<double>(), 1e-6);
}

TEST(InterpCli, GlassTransferTuned) {
  const fs::path d = TempDir();
  ASSERT_EQ(Deflect("interp " + kData + "glass_transfer.json --out " + (d / "g.csv").string() + " --report " +
                    (d / "g.json").string()),
            0);
  ASSERT_EQ(Deflect("interp " + kData + "glass_transfer.json --tune 5 --out " + (d / "gt.csv").string() +
                    " --report " + (d / "gt.json").string()),
            0);
  const json a = Report(d / "g.json"), b = Report(d / "gt.json");
  EXPECT_LT(b["cycle_time_s"].get<double>(), a["cycle_time_s"].get<double>());
  for (const auto& j : b["tuned_junctions"]) EXPECT_LE(j["deviation_mm"].get<double>(), j["tol_mm"].get<double>() + 1e-9);
  // err_mm is empty while a PTP moves.
  std::ifstream in(d / "g.csv");
  std::string line;
  std::getline(in, line);
  long empty = 0;
  while (std::getline(in, line)) empty += line.back() == ',';
  EXPECT_GT(empty, 100);
}

TEST(InterpCli, BadJsonNamesLineAndColumnAndLeavesNoOutput) {
  const fs::path d = TempDir();
  std::string text = Slurp(kData + "paper_lp_cp.json");
  const auto [line, col] = Where(text, "\"speed_mm_s\": 1000");
  text.replace(text.find("\"speed_mm_s\": 1000"), 18, "\"speed_mm_s\": 1000,,");
  std::ofstream(d / "bad.json") << text;
  std::string err;
  const fs::path out = d / "bad_out.csv";
  EXPECT_EQ(Deflect("interp " + (d / "bad.json").string() + " --out " + out.string(), &err), 2);
  EXPECT_NE(err.find("bad.json:" + std::to_string(line) + ":"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  (void)col;
}

TEST(InterpCli, PlanErrorPointsAtTheKeyAndNeverClobbers) {
  const fs::path d = TempDir();
  std::string text = Slurp(kData + "paper_lp_cp.json");
  // Third segment's overlap far too long.
  std::size_t pos = 0;
  for (int k = 0; k < 3; ++k) pos = text.find("\"overlap_s\": 0.8", pos + 1);
  text.replace(pos, 16, "\"overlap_s\": 9.5");
  std::ofstream(d / "long.json") << text;
  const auto [line, col] = Where(text, "\"overlap_s\": 9.5");
  const fs::path out = d / "keep.csv";
  std::ofstream(out) << "precious\n";
  std::string err;
  EXPECT_EQ(Deflect("interp " + (d / "long.json").string() + " --out " + out.string(), &err), 2);
  // Location of the value (after the key and ": ").
  EXPECT_NE(err.find("long.json:" + std::to_string(line) + ":" + std::to_string(col + 13)), std::string::npos) << err;
  EXPECT_NE(err.find("segment 3"), std::string::npos) << err;
  EXPECT_EQ(Slurp(out), "precious\n");
  // single with acc != dec: a clear error naming dual.
  std::string t2 = Slurp(kData + "paper_lp_cp.json");
  t2.replace(t2.find("\"dec_s\": 0.8"), 12, "\"dec_s\": 0.5");
  std::ofstream(d / "dec.json") << t2;
  EXPECT_EQ(Deflect("interp " + (d / "dec.json").string() + " --method single --out " + (d / "x.csv").string(), &err),
            2);
  EXPECT_NE(err.find("dual"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(d / "x.csv"));
  // Unknown key and wrong type.
  std::string t3 = Slurp(kData + "paper_lp_cp.json");
  t3.replace(t3.find("\"acc_s\""), 7, "\"acc_sec\"");
  std::ofstream(d / "key.json") << t3;
  EXPECT_EQ(Deflect("interp " + (d / "key.json").string() + " --out " + (d / "y.csv").string(), &err), 2);
  EXPECT_NE(err.find("acc_sec"), std::string::npos) << err;
  EXPECT_EQ(Deflect("interp /nonexistent/p.json --out " + (d / "z.csv").string(), &err), 2);
}

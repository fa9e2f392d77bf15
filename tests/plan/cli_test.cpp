// `deflect plan` end to end: the program it writes runs in `deflect simulate`
// (same run time, the same dwells in the log), the pose list and the sigma
// file agree with it, a budget too small is refused with exit 2, bad requests
// are located, and a failed run leaves no output and clobbers none.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "libfit/prep/classify.hpp"
#include "libfit/io/reader.hpp"

#include "deflect_cli.hpp"

namespace {

namespace fs = std::filesystem;
using libfit::test::kDeflect;
const std::string kData = LIBFIT_SOURCE_DIR "/data";

// Exit status; stderr into *err.
using libfit::test::Deflect;

class PlanCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("deflect_plan_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string P(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

std::vector<std::vector<std::string>> CsvRows(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string l; std::getline(in, l);) {
    if (l.empty() || l[0] == '#') continue;
    std::vector<std::string> c;
    std::stringstream ls(l);
    for (std::string x; std::getline(ls, x, ',');) c.push_back(x);
    rows.push_back(c);
  }
  return rows;
}

TEST_F(PlanCli, ProgramRunsInSimulateWithThePlannedDwells) {
  ASSERT_EQ(Deflect("plan --scenario " + kData + "/clean/scenario.json --budget-min 6 --program " + P("p.json") +
                    " --poses " + P("p.csv") + " --sigma " + P("s.json") + " --plot " + P("s.png") + " --quiet"),
            0);
  std::ifstream sf(P("s.json"));
  const nlohmann::json s = nlohmann::json::parse(sf);
  EXPECT_EQ(s["format"], "deflect-plan/1");
  EXPECT_EQ(s["status"], "ok");
  const double duration = s["time"]["duration_s"].get<double>();
  EXPECT_LE(duration, 360.0);
  const int dwells = s["dwells"]["total"].get<int>();
  EXPECT_GT(s["sigma_mm"]["max"].get<double>(), s["sigma_mm"]["rms"].get<double>());
  EXPECT_EQ(s["grid"]["sigma_mm"].size(), 9u * 9u * 4u);
  // PNG signature.
  std::ifstream png(P("s.png"), std::ios::binary);
  char sig[8] = {};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");

  // The pose list: one row per stop, order 1..N, dwells approached x+.
  const auto rows = CsvRows(P("p.csv"));
  ASSERT_GE(rows.size(), 2u);
  EXPECT_EQ(rows[0][0], "order");
  int measured = 0;
  for (std::size_t k = 1; k < rows.size(); ++k) {
    ASSERT_EQ(rows[k].size(), 12u);
    EXPECT_EQ(std::stoi(rows[k][0]), static_cast<int>(k));
    if (rows[k][5] == "via") {
      EXPECT_EQ(std::stod(rows[k][6]), 0.0);
      continue;
    }
    if (rows[k][5] == "wait") {  // the tracker locking on: no measurement
      EXPECT_EQ(rows[k][10], "0");
      continue;
    }
    EXPECT_EQ(rows[k][5], "x+");
    ++measured;
  }
  EXPECT_EQ(measured, dwells);

  // deflect simulate runs it: same run time; the log's settled dwells are the plan's, in order.
  ASSERT_EQ(Deflect("simulate " + P("p.json") + " --seed 5 --out " + P("log.csv") + " --truth " + P("t.json")), 0);
  std::ifstream tf(P("t.json"));
  const nlohmann::json t = nlohmann::json::parse(tf);
  EXPECT_NEAR(t["samples"]["duration_s"].get<double>(), duration, 1e-6);
  const libfit::io::Log log = libfit::io::ReadLog(P("log.csv"), libfit::io::ReadOptions{});
  const auto cls = libfit::prep::ClassifySamples(log, libfit::prep::ClassifyOptions{});
  // Runs of rows at one pose (z, x, theta) that have settled samples.
  std::vector<std::array<double, 3>> seen;
  bool settled = false;
  for (std::size_t i = 1; i <= log.size(); ++i) {
    const bool end = i == log.size() || log.z_mm[i] != log.z_mm[i - 1] || log.x_mm[i] != log.x_mm[i - 1] ||
                     log.theta_deg[i] != log.theta_deg[i - 1];
    if (end) {
      if (settled) seen.push_back({log.z_mm[i - 1], log.x_mm[i - 1], log.theta_deg[i - 1]});
      settled = false;
    }
    if (i < log.size() && cls[i] == libfit::io::SampleClass::kSettled) settled = true;
  }
  std::vector<std::array<double, 3>> planned;
  for (std::size_t k = 1; k < rows.size(); ++k)
    if (rows[k][5] != "via" && rows[k][5] != "wait") planned.push_back({std::stod(rows[k][1]), std::stod(rows[k][2]), std::stod(rows[k][3])});
  ASSERT_EQ(seen.size(), planned.size());
  for (std::size_t k = 0; k < seen.size(); ++k)
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(seen[k][a], planned[k][a], 1e-3) << "dwell " << k;

  // The fit identifies the model from it.
  ASSERT_EQ(Deflect("fit " + P("log.csv") + " --no-diagnose --quiet --out " + P("c.json") + " --report " + P("r.json")), 0);
  std::ifstream rf(P("r.json"));
  const nlohmann::json rep = nlohmann::json::parse(rf);
  EXPECT_EQ(rep["final"]["observability"]["rank"], rep["final"]["observability"]["parameters"]);
}

TEST_F(PlanCli, EvaluatePredictsAnExistingProgram) {
  ASSERT_EQ(Deflect("plan --scenario " + kData + "/clean/scenario.json --evaluate " + kData + "/clean/scenario.json --sigma " +
                    P("e.json") + " --quiet"),
            0);
  std::ifstream f(P("e.json"));
  const nlohmann::json e = nlohmann::json::parse(f);
  EXPECT_EQ(e["source"], "evaluate");
  std::ifstream tf(kData + "/clean/truth.json");
  const nlohmann::json t = nlohmann::json::parse(tf);
  EXPECT_NEAR(e["time"]["duration_s"].get<double>(), t["samples"]["duration_s"].get<double>(), 1e-6);
  std::string err;
  EXPECT_EQ(Deflect("plan --evaluate " + kData + "/clean/scenario.json --program " + P("x.json"), &err), 2) << err;
  EXPECT_FALSE(fs::exists(P("x.json")));
}

TEST_F(PlanCli, BudgetTooSmallIsRefusedWithTheReason) {
  std::string err;
  EXPECT_EQ(Deflect("plan --scenario " + kData + "/clean/scenario.json --budget-s 60 --program " + P("p.json") +
                        " --sigma " + P("s.json"),
                    &err),
            2);
  EXPECT_NE(err.find("plan refused: the budget of 60 s"), std::string::npos) << err;
  EXPECT_NE(err.find("smallest identifiable plan"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(P("p.json")));
  EXPECT_FALSE(fs::exists(P("s.json")));
}

TEST_F(PlanCli, BadRequestIsLocated) {
  {
    std::ofstream f(P("req.json"));
    f << "{\n  \"format\": \"deflect-plan-request/1\",\n  \"budget_s\": 600,\n  \"noise\": {\"point_um\": \"ten\"}\n}\n";
  }
  std::string err;
  EXPECT_EQ(Deflect("plan " + P("req.json") + " --sigma " + P("s.json"), &err), 2);
  EXPECT_NE(err.find("req.json:4:"), std::string::npos) << err;
  EXPECT_NE(err.find("/noise/point_um: must be a number"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(P("s.json")));
}

TEST_F(PlanCli, FailedRunLeavesNoOutputAndClobbersNone) {
  {
    std::ofstream f(P("p.json"));
    f << "keep";
  }
  std::string err;
  // The plot cannot be written (no such directory): the run fails after planning.
  EXPECT_EQ(Deflect("plan --budget-min 4 --program " + P("p.json") + " --poses " + P("p.csv") + " --sigma " + P("s.json") +
                        " --plot " + P("nodir/s.png"),
                    &err),
            2)
      << err;
  std::ifstream f(P("p.json"));
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_EQ(ss.str(), "keep");
  EXPECT_FALSE(fs::exists(P("p.csv")));
  EXPECT_FALSE(fs::exists(P("s.json")));
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
}

}  // namespace

// `deflect fit` and `deflect check` end to end on simulated logs (contract
// sections 3 and 4): report keys, exit statuses, no output on bad input, and
// the check of a verification run recorded with compensation on.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "libfit/io/log_writer.hpp"
#include "sim_case.hpp"
#include "sweep.hpp"

namespace {

namespace fs = std::filesystem;
const std::string kDeflect = LIBFIT_BINARY_DIR "/apps/deflect";

int Deflect(const std::string& args) {
  const int rc = std::system((kDeflect + " " + args + " >/dev/null 2>&1").c_str());
  return WEXITSTATUS(rc);
}

class FitCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("deflect_fit_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const std::uint64_t seed = libfit::test::Seed() + 77;
    out_ = new libfit::sim::SimOutput(libfit::sim::Simulate(libfit::fit::test::TestScenario(seed), seed));
    libfit::io::WriteLogFile((dir_ / "log.csv").string(), out_->log);
  }
  static void TearDownTestSuite() {
    delete out_;
    fs::remove_all(dir_);
  }
  static fs::path dir_;
  static libfit::sim::SimOutput* out_;
};
fs::path FitCli::dir_;
libfit::sim::SimOutput* FitCli::out_ = nullptr;

TEST_F(FitCli, FitWritesContractReportAndCheckGates) {
  const std::string log = (dir_ / "log.csv").string(), comp = (dir_ / "comp.json").string(),
                    rep = (dir_ / "report.json").string();
  ASSERT_EQ(Deflect("fit " + log + " --out " + comp + " --report " + rep), 0);
  std::ifstream f(rep);
  const nlohmann::json r = nlohmann::json::parse(f);
  EXPECT_EQ(r["format"], "deflect-report/1");
  EXPECT_GT(r["samples"]["total"].get<long>(), 0);
  EXPECT_GT(r["samples"]["used"].get<long>(), 0);
  EXPECT_GT(r["uncompensated"]["rms_mm"].get<double>(), 1.0);  // mm of sag
  EXPECT_GT(r["uncompensated"]["max_abs_mm"].get<double>(), 5.0);
  EXPECT_EQ(r["baseline"]["model"], "paper");
  EXPECT_LT(r["baseline"]["holdout_rms_mm"].get<double>(), 0.02);
  EXPECT_TRUE(r["effects"].is_array());
  for (const char* k : {"holdout_rms_mm", "rms_mm", "max_abs_mm"}) EXPECT_TRUE(r["final"][k].is_number()) << k;
  EXPECT_TRUE(fs::exists(comp));
  // The compensation checked against the same log (fresh-log mode): gates.
  EXPECT_EQ(Deflect("check " + comp + " " + log + " --max-rms 0.02 --max-abs 0.2"), 0);
  EXPECT_EQ(Deflect("check " + comp + " " + log + " --max-rms 0.0001"), 1);
  // Bad input: exit 2, nothing written, an existing file never clobbered.
  const std::string bad = (dir_ / "bad.csv").string();
  std::ofstream(bad) << "t_s,z_mm\n0,1\n";
  const std::string comp2 = (dir_ / "comp2.json").string(), rep2 = (dir_ / "rep2.json").string();
  EXPECT_EQ(Deflect("fit " + bad + " --out " + comp2 + " --report " + rep2), 2);
  EXPECT_FALSE(fs::exists(comp2));
  EXPECT_FALSE(fs::exists(rep2));
  const auto before = fs::file_size(rep);
  EXPECT_EQ(Deflect("fit " + bad + " --out " + comp + " --report " + rep), 2);
  EXPECT_EQ(fs::file_size(rep), before);
  EXPECT_EQ(Deflect("check " + comp + " " + bad), 2);
}

// A verification run: the controller added comp_mm. With comp = the true
// static sag the fork sits at the target (residual = tracker noise); with
// 80 % of it, a fifth of the sag remains and the gate fails.
TEST_F(FitCli, CheckVerificationRun) {
  const std::string comp = (dir_ / "comp_v.json").string(), rep = (dir_ / "report_v.json").string();
  ASSERT_EQ(Deflect("fit " + (dir_ / "log.csv").string() + " --out " + comp + " --report " + rep + " --no-diagnose"), 0);
  for (double share : {1.0, 0.8}) {
    libfit::io::Log v = out_->log;
    v.has_comp = true;
    v.comp_mm.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      v.comp_mm[i] = share * out_->rows[i].sag_static_mm;
      v.z_mm[i] += v.comp_mm[i];  // commanded z' = target + comp; the fork sags from there
    }
    // The fork rises by comp with the motor (the sag itself is kept as
    // simulated at z): the measured point moves by R_s (0, 0, comp).
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v.X_mm[i])) continue;
      const auto& st = libfit::fit::test::TestScenario(libfit::test::Seed() + 77).stations[static_cast<std::size_t>(v.station.empty() ? 0 : v.station[i])];
      const Eigen::Matrix3d R = libfit::fit::test::TruthRotation(st);
      const Eigen::Vector3d d = R * Eigen::Vector3d(0, 0, v.comp_mm[i]);
      v.X_mm[i] += d.x();
      v.Y_mm[i] += d.y();
      v.Z_mm[i] += d.z();
    }
    const std::string path = (dir_ / "verify.csv").string();
    libfit::io::WriteLogFile(path, v);
    const int rc = Deflect("check " + comp + " " + path + " --max-rms 0.02");
    EXPECT_EQ(rc, share == 1.0 ? 0 : 1) << "share " << share;
  }
}

}  // namespace

// `deflect fit` and `deflect check` end to end on simulated logs (contract
// sections 3 and 4): report keys, exit statuses, no output on bad input, and
// the check of a verification run recorded with compensation on.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "libfit/io/log_writer.hpp"
#include "libfit/runtime/compensator.hpp"
#include "sim_case.hpp"
#include "sweep.hpp"

#include "deflect_cli.hpp"

namespace {

namespace fs = std::filesystem;
using libfit::test::kDeflect;

using libfit::test::Deflect;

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
  // Eq. 9's second-order error, a second way: the first-order estimate
  // dz d(dz)/dz from the runtime (its Jacobian) at the settled rows, whose
  // poses are the dwell groups' (same max to the second-order term).
  {
    libfit::runtime::Compensator c;
    libfit::runtime::LoadError e;
    ASSERT_EQ(c.LoadPath(comp, libfit::runtime::CompensatorOptions{}, &e), libfit::runtime::LoadStatus::kOk) << e.Format();
    double first_order_max = 0.0;
    const auto& lg = out_->log;
    std::vector<const std::vector<double>*> cols;
    for (const std::string& name : c.channel_names()) {
      cols.push_back(lg.Find(name));
      ASSERT_NE(cols.back(), nullptr) << name;
    }
    std::vector<double> ch(cols.size());
    for (std::size_t i = 0; i < lg.size(); ++i) {
      if (out_->rows[i].sample_class != libfit::io::SampleClass::kSettled) continue;
      for (std::size_t k = 0; k < cols.size(); ++k) ch[k] = (*cols[k])[i];
      const libfit::runtime::InverseResult q = c.Inverse(lg.z_mm[i], lg.x_mm[i], lg.theta_deg[i], ch.data());
      c.Reset();
      // Rows a hair past the envelope (it spans the groups' mean poses) are
      // clamped there; the z Jacobian is still the model's.
      if (q.status != libfit::runtime::Status::kOk && q.flags != libfit::runtime::kFlagClamped) continue;
      first_order_max = std::max(first_order_max, std::abs(q.dz_mm * q.J_dz_in[0]));
    }
    const double reported = r["final"]["eq9_second_order"]["max_abs_mm"].get<double>();
    EXPECT_GT(first_order_max, 0.01);  // the test robot's sag varies with z
    EXPECT_NEAR(reported, first_order_max, 0.05 * first_order_max);
  }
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
    // (The scenario is a value: a reference into a temporary one dangled; ASan found it.)
    const auto scenario = libfit::fit::test::TestScenario(libfit::test::Seed() + 77);
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v.X_mm[i])) continue;
      const auto& st = scenario.stations[static_cast<std::size_t>(v.station.empty() ? 0 : v.station[i])];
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


// Against the simulator's truth on data/clean: the runtime commands z', the
// fork sags the true sag at its motor z', and lands at z' - sag(z'). With
// Eq. 9 (CompensatorOptions::eq9) it misses by about dz d(dz)/dz; the default
// exact inverse lands within the fit's own error.
TEST(FitTruth, ExactMotorSagLandsOnTargetWhereEq9Misses) {
  const fs::path dir = fs::temp_directory_path() / ("deflect_fit_truth_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string data = std::string(LIBFIT_SOURCE_DIR) + "/data/clean";
  const std::string comp = (dir / "comp.json").string();
  ASSERT_EQ(Deflect("fit " + data + "/log.csv --out " + comp + " --report " + (dir / "r.json").string()), 0);
  const libfit::sim::TrueDeflection truth(libfit::sim::ReadScenarioFile(data + "/scenario.json"));
  libfit::runtime::Compensator eq9, exact;
  libfit::runtime::CompensatorOptions o;
  ASSERT_EQ(exact.LoadPath(comp, o, nullptr), libfit::runtime::LoadStatus::kOk);
  o.eq9 = true;
  ASSERT_EQ(eq9.LoadPath(comp, o, nullptr), libfit::runtime::LoadStatus::kOk);
  ASSERT_EQ(exact.num_channels(), 0);
  double lo[3], hi[3];
  const char* names[3] = {"z_mm", "x_mm", "theta_deg"};
  for (int k = 0; k < 3; ++k)
    for (const auto& r : exact.file().envelope)
      if (r.name == names[k]) lo[k] = r.min, hi[k] = r.max;
  std::mt19937_64 rng(libfit::test::Seed() + 91);
  struct Stats {
    double sum2 = 0.0, max = 0.0;
    int n = 0;
  } s9, sx;
  auto land = [&](libfit::runtime::Compensator& c, double z, double x, double th, Stats* st) {
    c.Reset();
    const libfit::runtime::InverseResult r = c.Inverse(z, x, th, nullptr);
    ASSERT_EQ(r.status, libfit::runtime::Status::kOk);
    libfit::sim::RobotState rs;
    rs.z_mm = r.z_cmd_mm;  // the motor position
    rs.x_mm = x;
    rs.theta_deg = th;
    const double e = r.z_cmd_mm - truth.Evaluate(rs).compensable_mm() - z;
    st->sum2 += e * e;
    st->max = std::max(st->max, std::abs(e));
    ++st->n;
  };
  for (int i = 0; i < 2000; ++i) {
    // z_r kept a sag's height below the top so z' stays inside the envelope
    const double z = std::uniform_real_distribution<double>(lo[0], hi[0] - 25.0)(rng);
    const double x = std::uniform_real_distribution<double>(lo[1], hi[1])(rng);
    const double th = std::uniform_real_distribution<double>(lo[2], hi[2])(rng);
    land(eq9, z, x, th, &s9);
    land(exact, z, x, th, &sx);
  }
  const double rms9 = std::sqrt(s9.sum2 / s9.n), rmsx = std::sqrt(sx.sum2 / sx.n);
  std::printf("data/clean vs truth, fork height - target over %d poses: Eq. 9 max %.4f rms %.4f mm; exact max %.4f "
              "rms %.4f mm\n",
              sx.n, s9.max, rms9, sx.max, rmsx);
  EXPECT_LT(sx.max, 0.02);   // the fit's own error (dz rms 0.0008 mm vs truth in fit_sim_test, here edges too)
  EXPECT_LT(rmsx, 0.005);
  EXPECT_GT(rms9, 3.0 * rmsx);  // Eq. 9's second-order term dominates
  EXPECT_GT(s9.max, 0.04);
  fs::remove_all(dir);
}

}  // namespace

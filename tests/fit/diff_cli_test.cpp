// `deflect diff` against closed-form differences: compensation files whose
// dz differ by a known function (the paper's model with deltas shifted, and a
// block in a channel only one file has), gates, robot refusal, no output on
// refusal.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "libfit/model/paper.hpp"
#include "libfit/export/comp_file_writer.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace {

namespace fs = std::filesystem;
namespace rt = libfit::runtime;
namespace model = libfit::model;
const std::string kDeflect = LIBFIT_BINARY_DIR "/apps/deflect";
constexpr double kXm = 3697.0, kZm = 2400.0;

const model::Deltas kD = {{{19.0, 18.2, 17.5, 18.6}, {15.6, 14.9, 14.2, 15.2}, {8.9, 9.6, 8.2, 9.1}}};

class DiffCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("deflect_diff_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string Write(const std::string& name, const model::Model& m, const std::string& robot, double x_lo = 0.0,
                    double x_hi = kXm, bool payload = false) {
    rt::CompFile f;
    f.model = m;
    f.x_max_mm = kXm;
    f.z_max_mm = kZm;
    f.envelope = {{"z_mm", 0.0, kZm}, {"x_mm", x_lo, x_hi}, {"theta_deg", -90.0, 180.0}};
    if (payload) f.envelope.push_back({"payload_kg", 0.0, 80.0});
    f.provenance.robot_id = robot;
    f.provenance.created_utc = "2026-01-01T00:00:00Z";
    f.provenance.toolkit_version = "test";
    const std::string p = (dir_ / name).string();
    std::ofstream(p) << libfit::exporter::SerializeCompFile(f);
    return p;
  }
  int Run(const std::string& args, nlohmann::json* out = nullptr) {
    const std::string js = (dir_ / "diff.json").string();
    fs::remove(js);
    const int rc = WEXITSTATUS(std::system((kDeflect + " diff " + args + " --json " + js + " >/dev/null 2>&1").c_str()));
    if (out) {
      std::ifstream in(js);
      *out = in ? nlohmann::json::parse(in) : nlohmann::json();
    }
    return rc;
  }
  fs::path dir_;
};

// dz of the paper's model with every delta shifted by c shifts by c (x/x_m)^2
// (the Lagrange quadratic and the sextic both reproduce constants): over a
// uniform x grid of 21 points on [lo, hi] the max is c (hi/x_m)^2 and the rms
// c sqrt(mean x_i^4) / x_m^2, independent of z and theta.
TEST_F(DiffCli, ShiftedDeltasGiveCTimesXSquared) {
  const double c = 0.125;
  model::Deltas d2 = kD;
  for (auto& row : d2)
    for (double& v : row) v += c;
  for (const auto& [lo, hi] : {std::pair{0.0, kXm}, std::pair{500.0, 3000.0}}) {
    SCOPED_TRACE(lo);
    const std::string a = Write("a.json", model::PaperModel(kXm, kZm, kD), "R1");
    const std::string b = Write("b.json", model::PaperModel(kXm, kZm, d2), "R1", lo, hi);
    nlohmann::json j;
    ASSERT_EQ(Run(a + " " + b, &j), 0);
    double s4 = 0.0;
    for (int i = 0; i < 21; ++i) {
      const double x = lo + (hi - lo) * i / 20.0;
      s4 += std::pow(x / kXm, 4);
    }
    EXPECT_NEAR(j["max_abs_mm"].get<double>(), c * (hi / kXm) * (hi / kXm), 1e-12);
    EXPECT_NEAR(j["rms_mm"].get<double>(), c * std::sqrt(s4 / 21.0), 1e-12);
    EXPECT_LT(j["mean_mm"].get<double>(), 0.0);  // A - B: B sags more
    EXPECT_NEAR(j["at_max"]["x_mm"].get<double>(), hi, 1e-9);
    EXPECT_EQ(j["envelope"][1]["min"].get<double>(), lo);  // the common envelope
    EXPECT_EQ(j["envelope"][1]["max"].get<double>(), hi);
    ASSERT_EQ(j["per_theta"].size(), 55u);  // -90 .. 180 every 5 deg
    for (const auto& t : j["per_theta"]) EXPECT_NEAR(t["max_abs_mm"].get<double>(), c * (hi / kXm) * (hi / kXm), 1e-12);
  }
}

// A shift of the theta = 0 node only: c (x/x_m)^2 L(theta), L the cardinal
// sextic of that node: 1 at 0 deg, 0 at -90, 90, 180 deg.
TEST_F(DiffCli, OneThetaNodePerDirection) {
  const double c = 0.2;
  model::Deltas d2 = kD;
  for (auto& row : d2) row[1] += c;
  const std::string a = Write("a.json", model::PaperModel(kXm, kZm, kD), "R1");
  const std::string b = Write("b.json", model::PaperModel(kXm, kZm, d2), "R1");
  nlohmann::json j;
  ASSERT_EQ(Run(a + " " + b + " --max-abs 0.3", &j), 0);
  for (const auto& t : j["per_theta"]) {
    const double th = t["theta_deg"].get<double>(), m = t["max_abs_mm"].get<double>();
    if (std::abs(th) < 1e-9) {
      EXPECT_NEAR(m, c, 1e-12);
    }
    if (std::abs(std::abs(th) - 90.0) < 1e-9 || std::abs(th - 180.0) < 1e-9) {
      EXPECT_LT(m, 1e-12) << th;
    }
  }
  EXPECT_NEAR(j["max_abs_mm"].get<double>(), c, 1e-12);
  EXPECT_EQ(Run(a + " " + b + " --max-abs 0.19", &j), 1);  // gate
  EXPECT_FALSE(j["gate"]["pass"].get<bool>());
}

// A payload block only B has: dz_B - dz_A = k payload / 80 over B's payload range.
TEST_F(DiffCli, ChannelOfOneFile) {
  const double k = 0.3;
  model::Model mb = model::PaperModel(kXm, kZm, kD);
  const int slot = mb.AddVariable("payload_kg");
  mb.AddBlock({"payload", {{slot, model::Basis::Power({1}, 80.0)}}, true, 0, 0});
  mb.coefficients().back() = k;
  const std::string a = Write("a.json", model::PaperModel(kXm, kZm, kD), "R1");
  const std::string b = Write("b.json", mb, "R1", 0.0, kXm, true);
  nlohmann::json j;
  ASSERT_EQ(Run(a + " " + b, &j), 0);
  EXPECT_NEAR(j["max_abs_mm"].get<double>(), k, 1e-12);
  EXPECT_NEAR(j["at_max"]["payload_kg"].get<double>(), 80.0, 1e-12);
  // 5 payload levels 0, 20, .. 80: rms = k sqrt(mean (p/80)^2) = k sqrt(0.375).
  EXPECT_NEAR(j["rms_mm"].get<double>(), k * std::sqrt((0 + 1 + 4 + 9 + 16) / 16.0 / 5.0), 1e-12);
}

TEST_F(DiffCli, TwoRobotsRefusedUnlessForced) {
  const std::string a = Write("a.json", model::PaperModel(kXm, kZm, kD), "R1");
  const std::string b = Write("b.json", model::PaperModel(kXm, kZm, kD), "R2");
  nlohmann::json j;
  EXPECT_EQ(Run(a + " " + b, &j), 2);
  EXPECT_TRUE(j.is_null());  // no output
  ASSERT_EQ(Run(a + " " + b + " --force", &j), 0);
  EXPECT_TRUE(j["forced"].get<bool>());
  EXPECT_LT(j["max_abs_mm"].get<double>(), 1e-12);  // same model
}

TEST_F(DiffCli, PlotWritten) {
  const std::string a = Write("a.json", model::PaperModel(kXm, kZm, kD), "R1");
  model::Deltas d2 = kD;
  d2[2][3] += 0.1;
  const std::string b = Write("b.json", model::PaperModel(kXm, kZm, d2), "R1");
  const std::string png = (dir_ / "map.png").string();
  ASSERT_EQ(Run(a + " " + b + " --plot " + png), 0);
  std::ifstream in(png, std::ios::binary);
  char sig[8] = {};
  in.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
}

}  // namespace

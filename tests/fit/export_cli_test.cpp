// `deflect fit --tracker EXPORT ... --controller C.csv` end to end on
// simulated Leica exports (Windows-1252, CRLF, 'dd.mm.yyyy stamps, one file
// per station), against the simulator's truth: clock offsets (the time
// origins are off by the tracker PC's clock error, which the merge must
// refine away), the fitted dz, stop-and-measure point exports, and U(95) as
// weights (a second fit without it).
#include <gtest/gtest.h>

#include <unistd.h>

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

#include "libfit/prep/derived.hpp"
#include "libfit/io/log_writer.hpp"
#include "libfit/io/time_stamp.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "libfit/sim/truth.hpp"
#include "sim_case.hpp"
#include "sweep.hpp"

#include "deflect_cli.hpp"

namespace {

namespace fs = std::filesystem;
namespace io = libfit::io;
namespace sim = libfit::sim;
using libfit::test::kDeflect;

using libfit::test::Deflect;

io::TimeStamp Base() {
  io::TimeStamp t;
  std::string err;
  EXPECT_TRUE(io::ParseTimeStamp("2022-10-11T08:00:00.000", &t, &err)) << err;
  return t;
}

// "'11.10.2022 08:17:02.345" for the stamp base + seconds (ms).
std::string LeicaStamp(double seconds) {
  io::TimeStamp t = Base();
  t.us += std::llround(seconds * 1000.0) * 1000;
  t.decimals = 3;
  const std::string iso = io::FormatIsoTime(t);  // 2022-10-11T08:17:02.345
  char b[40];
  std::snprintf(b, sizeof b, "'%.2s.%.2s.%.4s %s", iso.c_str() + 8, iso.c_str() + 5, iso.c_str(), iso.c_str() + 11);
  return b;
}

struct Point {
  double t_s, X, Y, Z, u_mm;  // program time; tracker frame; per-axis standard uncertainty (0: none)
  bool valid;
};

// A Leica export of points whose stamps are the tracker PC's clock:
// program time + pc_ahead_s (to the ms). Returns its first stamp, s after Base().
double WriteExport(const fs::path& path, const std::vector<Point>& pts, double pc_ahead_s, bool with_u,
                   bool leveled = false) {
  std::string s = "X  [mm],Y  [mm],Z  [mm],";
  if (with_u) s += "U(95)  [mm],U(95) X  [mm],U(95) Y  [mm],U(95) Z  [mm],";
  s += "Temperature  [\xB0" "C],Time Stamp,OTG Applied,Delete\r\n";  // 0xB0: Windows-1252 degree sign
  char b[256];
  for (const Point& p : pts) {
    if (p.valid) std::snprintf(b, sizeof b, "%.4f,%.4f,%.4f,", p.X, p.Y, p.Z);
    else std::snprintf(b, sizeof b, ",,,");
    s += b;
    if (with_u) {  // U(95) = 2 u per axis, 2 sqrt(3) u for the point
      std::snprintf(b, sizeof b, "%.5f,%.5f,%.5f,%.5f,", 2.0 * std::sqrt(3.0) * p.u_mm, 2 * p.u_mm, 2 * p.u_mm, 2 * p.u_mm);
      s += b;
    }
    s += "22.8," + LeicaStamp(p.t_s + pc_ahead_s) + (leveled ? ",TRUE,\r\n" : ",FALSE,\r\n");
  }
  std::ofstream(path, std::ios::binary) << s;
  return static_cast<double>(std::llround((pts.front().t_s + pc_ahead_s) * 1000.0)) / 1000.0;
}

class ExportCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("deflect_export_cli_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const std::uint64_t seed = libfit::test::Seed() + 91;
    scenario_ = new sim::Scenario(libfit::fit::test::TestScenario(seed));
    sim::SimOptions so;
    so.split = true;
    out_ = new sim::SimOutput(sim::Simulate(*scenario_, seed, so));
    io::Log c = out_->controller_log;
    c.metadata["time_origin"] = io::FormatIsoTime(Base());  // the controller's own clock: program time
    io::WriteControllerLogFile((dir_ / "controller.csv").string(), c, 0.0);
  }
  static void TearDownTestSuite() {
    delete out_;
    delete scenario_;
    fs::remove_all(dir_);
  }

  // The tracker rows of station k as points (continuous export).
  static std::vector<Point> StationRows(int k) {
    const io::Log& t = out_->tracker_log;
    std::vector<Point> p;
    for (std::size_t i = 0; i < t.size(); ++i)
      if (t.station[i] == k) p.push_back({t.t_s[i], t.X_mm[i], t.Y_mm[i], t.Z_mm[i], 0.0, t.measured(i)});
    return p;
  }

  // One point per dwell of station k: the measured tracker row nearest 80 % into each controller rest >= 3 s.
  static std::vector<Point> StopAndMeasure(int k) {
    const io::Log& c = out_->controller_log;
    const io::Log& t = out_->tracker_log;
    std::vector<Point> p;
    std::size_t a = 0;
    for (std::size_t i = 1; i <= c.size(); ++i) {
      const bool same = i < c.size() && c.z_mm[i] == c.z_mm[a] && c.x_mm[i] == c.x_mm[a] && c.theta_deg[i] == c.theta_deg[a] &&
                        c.T_mm[i] == c.T_mm[a];
      if (same) continue;
      const double t0 = c.t_s[a], t1 = c.t_s[i - 1];
      a = i;
      if (t1 - t0 < 3.0) continue;
      const double tm = t0 + 0.8 * (t1 - t0);
      const auto it = std::lower_bound(t.t_s.begin(), t.t_s.end(), tm);
      const std::size_t j = static_cast<std::size_t>(it - t.t_s.begin());
      if (j < t.size() && t.station[j] == k && t.measured(j)) p.push_back({t.t_s[j], t.X_mm[j], t.Y_mm[j], t.Z_mm[j], 0.0, true});
    }
    return p;
  }

  // rms and max of the fitted dz against the truth over random poses of the envelope (mm).
  static std::pair<double, double> TruthError(const std::string& comp) {
    libfit::runtime::CompFile f;
    libfit::runtime::LoadError e;
    EXPECT_EQ(libfit::runtime::LoadCompFilePath(comp, &f, &e), libfit::runtime::LoadStatus::kOk) << e.Format();
    const sim::TrueDeflection truth(*scenario_);
    std::mt19937_64 rng(7);
    double ss = 0.0, mx = 0.0;
    const int n = 2000;
    for (int i = 0; i < n; ++i) {
      sim::RobotState st;
      st.z_mm = std::uniform_real_distribution<double>(0.0, scenario_->robot.z_max_mm)(rng);
      st.x_mm = std::uniform_real_distribution<double>(0.0, scenario_->robot.x_max_mm)(rng);
      st.theta_deg = scenario_->program.theta_deg[static_cast<std::size_t>(i) % scenario_->program.theta_deg.size()];
      const double in[3] = {st.z_mm, st.x_mm, st.theta_deg};
      const double err = f.model.Evaluate(in) - truth.Evaluate(st).compensable_mm();
      ss += err * err;
      mx = std::max(mx, std::abs(err));
    }
    return {std::sqrt(ss / n), mx};
  }

  static nlohmann::json Report(const std::string& path) {
    std::ifstream in(path);
    return nlohmann::json::parse(in);
  }

  static fs::path dir_;
  static sim::Scenario* scenario_;
  static sim::SimOutput* out_;
};
fs::path ExportCli::dir_;
sim::Scenario* ExportCli::scenario_ = nullptr;
sim::SimOutput* ExportCli::out_ = nullptr;

constexpr double kPcAhead = 12.3456;  // the tracker PC's clock runs ahead of the controller's by this

TEST_F(ExportCli, ContinuousExportsPerStation) {
  std::vector<double> first(2);
  for (int k = 0; k < 2; ++k) first[k] = WriteExport(dir_ / ("st" + std::to_string(k) + ".csv"), StationRows(k), kPcAhead, false);
  const std::string comp = (dir_ / "c.json").string(), rep = (dir_ / "r.json").string();
  ASSERT_EQ(Deflect("fit --tracker " + (dir_ / "st0.csv").string() + " --tracker " + (dir_ / "st1.csv").string() +
                    " --controller " + (dir_ / "controller.csv").string() + " --out " + comp + " --report " + rep +
                    " --no-diagnose --quiet"),
            0);
  const nlohmann::json r = Report(rep);
  const auto& tr = r["clock"]["trackers"];
  ASSERT_EQ(tr.size(), 2u);
  for (int k = 0; k < 2; ++k) {
    // The origins say first stamp - base; the controller's clock is 12.3456 s behind the stamps.
    EXPECT_NEAR(tr[k]["origin_offset_s"].get<double>(), first[k], 1e-6);
    EXPECT_NEAR(tr[k]["offset_s"].get<double>(), first[k] - kPcAhead, 2e-3) << tr[k]["message"];
    EXPECT_EQ(tr[k]["mode"], "continuous");
    EXPECT_EQ(tr[k]["source"], "time origins, refined by the motion");
  }
  // Station labels follow the files; no controller row counted twice.
  EXPECT_NE(r["final"]["registration"][0]["station"].get<std::string>().find("st0.csv#0"), std::string::npos);
  EXPECT_NE(r["final"]["registration"][1]["station"].get<std::string>().find("st1.csv#1"), std::string::npos);
  EXPECT_EQ(r["samples"]["total"].get<std::size_t>(), out_->controller_log.size());
  const auto [rms, mx] = TruthError(comp);
  std::printf("continuous exports: dz vs truth rms %.4f max %.4f mm\n", rms, mx);
  EXPECT_LT(rms, 0.005);  // as the combined-log fit (fit_cli_test, fit_sim_test)
  EXPECT_LT(mx, 0.02);
  EXPECT_FALSE(r["final"]["registration"][0]["leveled"].get<bool>());
  EXPECT_FALSE(r["final"].contains("robot_tilt"));
  // check takes the exports as they are: a fresh log the fit saw, at its own noise level.
  EXPECT_EQ(Deflect("check " + comp + " --tracker " + (dir_ / "st0.csv").string() + " --tracker " +
                    (dir_ / "st1.csv").string() + " --controller " + (dir_ / "controller.csv").string() + " --max-rms 0.02"),
            0);
}

// OTG Applied TRUE: the tracker frame's Z is up. The simulated stations are
// re-oriented (each point rotated by R_leveled R_s^T, exact) as if both
// trackers had been leveled beside a robot tilted by 0.15 / 0.4 mm/m.
TEST_F(ExportCli, LeveledExportsReportTheRobotsTilt) {
  const Eigen::Vector3d g = libfit::fit::test::GravityInRobot(0.15, 0.4);
  std::string args;
  for (int k = 0; k < 2; ++k) {
    const auto& st = scenario_->stations[static_cast<std::size_t>(k)];
    const Eigen::Matrix3d Rs = libfit::fit::test::TruthRotation(st);
    const Eigen::Matrix3d C = libfit::fit::test::LeveledRotation(st.yaw_deg, 0.0, g) * Rs.transpose();
    std::vector<Point> pts = StationRows(k);
    for (Point& p : pts) {
      if (!p.valid) continue;
      const Eigen::Vector3d v = C * Eigen::Vector3d(p.X, p.Y, p.Z);
      p.X = v.x(), p.Y = v.y(), p.Z = v.z();
    }
    const fs::path f = dir_ / ("lev" + std::to_string(k) + ".csv");
    WriteExport(f, pts, kPcAhead, false, true);
    args += " --tracker " + f.string();
  }
  const std::string comp = (dir_ / "cl.json").string(), rep = (dir_ / "rl.json").string();
  ASSERT_EQ(Deflect("fit" + args + " --controller " + (dir_ / "controller.csv").string() + " --out " + comp +
                    " --report " + rep + " --no-diagnose --quiet"),
            0);
  const nlohmann::json r = Report(rep);
  const auto& t = r["final"]["robot_tilt"];
  std::printf("leveled exports: slope x %.5f (truth 0.15), y %.5f (truth 0.40) mm/m; level residuals %s arcsec\n",
              t["slope_x_mm_per_m"].get<double>(), t["slope_y_mm_per_m"].get<double>(), t["level_residual_arcsec"].dump().c_str());
  EXPECT_EQ(t["leveled_stations"].size(), 2u);
  for (const auto& reg : r["final"]["registration"]) EXPECT_TRUE(reg["leveled"].get<bool>());
  // The 4 decimals of the export (0.1 um) and the data fix each tilt to ~1e-6 rad (0.001 mm/m).
  EXPECT_NEAR(t["slope_x_mm_per_m"].get<double>(), 0.15, 0.003);
  EXPECT_NEAR(t["slope_y_mm_per_m"].get<double>(), 0.40, 0.003);
  for (const auto& a : t["level_residual_arcsec"]) EXPECT_LT(a.get<double>(), 1.0);  // consistent levels
  // The deflection is that of the unleveled fit.
  const auto [rms, mx] = TruthError(comp);
  EXPECT_LT(rms, 0.005);
  EXPECT_LT(mx, 0.02);
}

TEST_F(ExportCli, StopAndMeasurePointExportsAndWeights) {
  // One point per dwell; half the points of each station 10x noisier (0.3 mm
  // per axis), which U(95) says: weighted, they count for 1/100.
  std::mt19937_64 rng(libfit::test::Seed() + 5);
  std::normal_distribution<double> extra(0.0, 0.3);
  const double sigma_tracker = 0.035;  // the simulator's ~10 um + 3 um/m at ~8 m
  std::vector<std::string> with_u, without_u;
  double first[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    std::vector<Point> pts = StopAndMeasure(k);
    ASSERT_GT(pts.size(), 60u);
    for (std::size_t i = 0; i < pts.size(); ++i) {
      pts[i].u_mm = sigma_tracker;
      if (i % 2 == 1) {
        pts[i].X += extra(rng), pts[i].Y += extra(rng), pts[i].Z += extra(rng);
        pts[i].u_mm = std::hypot(sigma_tracker, 0.3);
      }
    }
    with_u.push_back((dir_ / ("pu" + std::to_string(k) + ".csv")).string());
    without_u.push_back((dir_ / ("pn" + std::to_string(k) + ".csv")).string());
    first[k] = WriteExport(with_u.back(), pts, kPcAhead, true);
    WriteExport(without_u.back(), pts, kPcAhead, false);
  }
  const std::string ctrl = " --controller " + (dir_ / "controller.csv").string();
  std::pair<double, double> err[2];
  for (int w = 0; w < 2; ++w) {
    const auto& files = w ? with_u : without_u;
    const std::string comp = (dir_ / ("pc" + std::to_string(w) + ".json")).string(),
                      rep = (dir_ / ("pr" + std::to_string(w) + ".json")).string();
    ASSERT_EQ(Deflect("fit --tracker " + files[0] + " --tracker " + files[1] + ctrl + " --out " + comp + " --report " + rep +
                      " --no-diagnose --quiet"),
              0);
    const nlohmann::json r = Report(rep);
    for (int k = 0; k < 2; ++k) {
      const auto& t = r["clock"]["trackers"][static_cast<std::size_t>(k)];
      EXPECT_EQ(t["mode"], "points");
      EXPECT_EQ(t["points_at_rest"].get<long>(), t["interpolated"].get<long>());
      // Every offset of the feasible interval (width sqrt(12) sigma) puts the
      // points at rest in their dwells; the truth is inside it.
      EXPECT_LE(std::abs(t["offset_s"].get<double>() - (first[k] - kPcAhead)),
                std::sqrt(3.0) * t["offset_sigma_s"].get<double>() + 2e-3)
          << t["message"];
    }
    err[w] = TruthError(comp);
    std::printf("point exports %s U(95): dz vs truth rms %.4f max %.4f mm (%ld groups)\n", w ? "with" : "without",
                err[w].first, err[w].second, r["samples"]["groups"].get<long>());
  }
  // Weights from U(95): the noisy half hardly counts. Without them the
  // error is that of the 0.3 mm points averaged; with them, of the 0.035 mm ones.
  EXPECT_LT(err[1].first, 0.5 * err[0].first);
  EXPECT_LT(err[1].first, 0.03);
}

}  // namespace

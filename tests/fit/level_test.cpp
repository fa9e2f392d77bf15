// Leveled stations (fit.hpp): a tracker oriented to gravity sees the robot's
// tilt from gravity. Simulated robot tilted by a known slope, trackers
// leveled exactly or with a known leveling error; the fitted slope against
// the truth and against the closed-form estimate the priors imply.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/model/paper.hpp"
#include "sim_case.hpp"
#include "sweep.hpp"

namespace libfit::fit {
namespace {

constexpr double kDeg = M_PI / 180.0;
using test::GravityInRobot;
using test::LeveledRotation;
using test::ToStation;

struct Case {
  sim::Scenario scenario;
  FitProblem problem;
};

Case MakeLeveled(const std::vector<double>& level_rad, const Eigen::Vector3d& g, bool leveled, std::uint64_t seed) {
  Case c;
  c.scenario = test::TestScenario(seed);
  for (std::size_t s = 0; s < c.scenario.stations.size(); ++s)
    ToStation(LeveledRotation(c.scenario.stations[s].yaw_deg, level_rad[s], g), &c.scenario.stations[s]);
  sim::SimOutput out = sim::Simulate(c.scenario, seed);
  if (leveled) out.log.metadata[io::kLeveledKey] = "true";
  prep::AddDerivedChannels(out.log);
  const std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(out.log, prep::ClassifyOptions{})};
  c.problem = MakeFitProblem({out.log}, cls, GroupingOptions{}, c.scenario.robot.x_max_mm, c.scenario.robot.z_max_mm);
  return c;
}

const Eigen::Vector3d kG = GravityInRobot(0.21, -0.34);  // ~0.023 deg of tilt: 0.8 mm over a 2 m radius

TEST(LeveledStations, ExactlyLeveledTrackersGiveTheRobotsTilt) {
  const std::uint64_t seed = libfit::test::Seed() + 401;
  const Case c = MakeLeveled({0.0, 0.0}, kG, true, seed);
  ASSERT_EQ(c.problem.stations.size(), 2u);
  for (const auto& st : c.problem.stations) EXPECT_TRUE(st.leveled);
  const FitResult r = Fit(c.problem, PaperSpec(c.problem), FitOptions{});
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  const RobotTilt& t = r.robot_tilt;
  ASSERT_TRUE(t.estimated);
  EXPECT_EQ(t.leveled_stations, 2);
  std::printf("slope x %.5f +- %.5f (truth 0.21000), y %.5f +- %.5f (truth -0.34000) mm/m, tilt %.5f deg\n",
              t.slope_x_mm_per_m, t.slope_x_std_mm_per_m, t.slope_y_mm_per_m, t.slope_y_std_mm_per_m, t.angle_deg());
  // The data fix each R_s's tilt to ~1e-6 rad: 0.001 mm/m; the truth is 0.21 / -0.34 mm/m.
  EXPECT_NEAR(t.slope_x_mm_per_m, 0.21, 0.003);
  EXPECT_NEAR(t.slope_y_mm_per_m, -0.34, 0.003);
  EXPECT_NEAR(t.angle_deg(), std::acos(kG.z()) / kDeg, 2e-4);
  // Its uncertainty is the level's, sigma / sqrt(stations), scaled by the fit's reduced chi^2.
  const double sigma_mm_per_m = 2.0 / 3600.0 * kDeg * 1e3 / std::sqrt(2.0) * std::sqrt(r.summary.reduced_chi2);
  EXPECT_NEAR(t.slope_x_std_mm_per_m / sigma_mm_per_m, 1.0, 0.1);
  EXPECT_NEAR(t.slope_y_std_mm_per_m / sigma_mm_per_m, 1.0, 0.1);
  // The estimate is in the report's parameters.
  bool named = false;
  for (const auto& e : r.estimates) named = named || e.name == "robot_slope_x_mm_per_m";
  EXPECT_TRUE(named);
}

TEST(LeveledStations, LevelingErrorsAverageAsThePriorsSay) {
  // Station 0 leveled 3 sigma off about its X axis, station 1 exactly: the
  // priors, equal, put g where sum_s |(R_s g)_xy|^2 is least, i.e. the
  // eigenvector of M = sum_s R_s^T diag(1, 1, 0) R_s with the least eigenvalue.
  const std::uint64_t seed = libfit::test::Seed() + 402;
  const double sigma_rad = 2.0 / 3600.0 * kDeg;
  const std::vector<double> level = {3.0 * sigma_rad, 0.0};
  const Case c = MakeLeveled(level, kG, true, seed);
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (std::size_t s = 0; s < 2; ++s) {
    const Eigen::Matrix3d R = test::TruthRotation(c.scenario.stations[s]);
    M += R.transpose() * Eigen::Vector3d(1, 1, 0).asDiagonal() * R;
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
  Eigen::Vector3d g = es.eigenvectors().col(0);
  if (g.z() < 0) g = -g;
  const FitResult r = Fit(c.problem, PaperSpec(c.problem), FitOptions{});
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  std::printf("slope x %.5f (closed form %.5f, truth %.5f), y %.5f (closed form %.5f, truth %.5f) mm/m\n",
              r.robot_tilt.slope_x_mm_per_m, g.x() * 1e3, kG.x() * 1e3, r.robot_tilt.slope_y_mm_per_m, g.y() * 1e3,
              kG.y() * 1e3);
  EXPECT_NEAR(r.robot_tilt.slope_x_mm_per_m, g.x() * 1e3, 0.003);
  EXPECT_NEAR(r.robot_tilt.slope_y_mm_per_m, g.y() * 1e3, 0.003);
  // Half the 3-sigma error of station 0 (0.0145 mm/m) moves the estimate: measurably away from the truth.
  EXPECT_GT((Eigen::Vector2d(r.robot_tilt.slope_x_mm_per_m, r.robot_tilt.slope_y_mm_per_m) - 1e3 * kG.head<2>()).norm(),
            0.010);
}

TEST(LeveledStations, NotLeveledOrNoPriorLeavesTheFitAsItWas) {
  const std::uint64_t seed = libfit::test::Seed() + 403;
  const Case lev = MakeLeveled({0.0, 0.0}, kG, true, seed);
  const Case plain = MakeLeveled({0.0, 0.0}, kG, false, seed);
  for (const auto& st : plain.problem.stations) EXPECT_FALSE(st.leveled);
  FitOptions off;
  off.level_sigma_arcsec = 0.0;  // leveled, but no prior
  const FitResult a = Fit(plain.problem, PaperSpec(plain.problem), FitOptions{});
  const FitResult b = Fit(lev.problem, PaperSpec(lev.problem), off);
  const FitResult c = Fit(lev.problem, PaperSpec(lev.problem), FitOptions{});
  ASSERT_TRUE(a.summary.usable && b.summary.usable && c.summary.usable);
  EXPECT_FALSE(a.robot_tilt.estimated);
  EXPECT_FALSE(b.robot_tilt.estimated);
  EXPECT_TRUE(c.robot_tilt.estimated);
  EXPECT_EQ(a.parameter_names.size() + 2, c.parameter_names.size());
  // With consistent levels the prior moves nothing else: same deltas and registration.
  const model::Deltas da = model::PaperDeltas(a.model), dc = model::PaperDeltas(c.model);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(da[i][j], dc[i][j], 1e-4);
  for (std::size_t s = 0; s < a.poses.size(); ++s)
    EXPECT_LT(test::AngleDeg(a.poses[s].q.toRotationMatrix(), c.poses[s].q.toRotationMatrix()), 1e-5);
}

}  // namespace
}  // namespace libfit::fit

// Simulated field data for the fit tests: libfit::sim logs classified and
// grouped the way `deflect fit` does it, plus the ground truth to check against.
#pragma once

#include <Eigen/Dense>
#include <cstdint>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/prep/classify.hpp"
#include "libfit/prep/derived.hpp"
#include "libfit/sim/scenario.hpp"
#include "libfit/sim/simulator.hpp"
#include "libfit/sim/truth.hpp"

namespace libfit::fit::test {

struct SimCase {
  sim::Scenario scenario;
  sim::SimOutput out;
  FitProblem problem;
};

// A scenario different from the bundled data: other strokes, deltas,
// station poses and offsets (seed-dependent perturbations).
inline sim::Scenario TestScenario(std::uint64_t seed) {
  sim::Scenario s;
  s.stations = sim::DefaultStations();
  const double f = static_cast<double>(seed % 97) / 97.0;  // deterministic variety
  s.robot.x_max_mm = 3500.0 + 200.0 * f;
  s.robot.z_max_mm = 2200.0 + 300.0 * f;
  s.robot.r0_mm = 820.0 + 40.0 * f;
  s.robot.e_mm = 30.0 - 10.0 * f;
  s.robot.deltas_mm = {{{17.0 + f, 18.9, 16.5, 18.0 - f}, {14.1, 15.3 + f, 13.2, 14.8}, {8.0, 9.9, 7.6 + f, 8.8}}};
  s.stations[0].position_mm = {8700.0 + 300.0 * f, -1000.0, 1300.0 + 100.0 * f};
  s.stations[0].yaw_deg = 170.0 + 4.0 * f;
  s.stations[1].position_mm = {-5200.0 - 300.0 * f, 1400.0, 1000.0};
  s.stations[1].roll_deg = 0.3 + 0.2 * f;
  return s;
}

inline SimCase MakeCase(const sim::Scenario& s, std::uint64_t seed) {
  SimCase c;
  c.scenario = s;
  c.out = sim::Simulate(s, seed);
  prep::AddDerivedChannels(c.out.log);
  std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(c.out.log, prep::ClassifyOptions{})};
  c.problem = MakeFitProblem({c.out.log}, cls, GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  return c;
}

// Rotation angle between two rotations, deg.
inline double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() * 180.0 / M_PI;
}

inline Eigen::Matrix3d TruthRotation(const sim::Station& st) {
  const auto r = st.Rotation();
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = r[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
  return m;
}

// Truth: gravity up in the robot frame for slopes sx, sy (mm/m): a robot point
// (X, Y, 0) is (X sx + Y sy) / 1000 mm higher than the origin.
inline Eigen::Vector3d GravityInRobot(double sx_mm_per_m, double sy_mm_per_m) {
  const double gx = sx_mm_per_m * 1e-3, gy = sy_mm_per_m * 1e-3;
  return {gx, gy, std::sqrt(1.0 - gx * gx - gy * gy)};
}

// roll, pitch, yaw (deg) with Rx(roll) Ry(pitch) Rz(yaw) = R (the simulator's convention).
inline void ToStation(const Eigen::Matrix3d& R, sim::Station* st) {
  st->pitch_deg = std::asin(R(0, 2)) / (M_PI / 180.0);
  st->roll_deg = std::atan2(-R(1, 2), R(2, 2)) / (M_PI / 180.0);
  st->yaw_deg = std::atan2(-R(0, 1), R(0, 0)) / (M_PI / 180.0);
}

// Robot frame -> leveled tracker frame: R = Rz(yaw) Rlevel Rtilt, Rtilt taking
// the gravity up g (robot frame) to +Z, Rlevel the tracker's leveling error
// (a rotation about the tracker's X axis by level_rad).
inline Eigen::Matrix3d LeveledRotation(double yaw_deg, double level_rad, const Eigen::Vector3d& g) {
  const Eigen::Matrix3d tilt = Eigen::Quaterniond::FromTwoVectors(g, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return (Eigen::AngleAxisd(yaw_deg * (M_PI / 180.0), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(level_rad, Eigen::Vector3d::UnitX()))
             .toRotationMatrix() *
         tilt;
}

}  // namespace libfit::fit::test

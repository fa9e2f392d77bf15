// The tracker's per-sample standard uncertainty as the dwell group's prior
// std (problem.hpp): group sigmas against their closed form.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "libfit/fit/problem.hpp"

namespace libfit::fit {
namespace {

// Rows at poses x = 100 * pose (one group per pose), measured points given.
io::Log MakeLog(const std::vector<int>& pose, const std::vector<std::array<double, 3>>& xyz) {
  io::Log l;
  for (std::size_t i = 0; i < pose.size(); ++i) {
    l.t_s.push_back(static_cast<double>(i));
    l.z_mm.push_back(0.0);
    l.theta_deg.push_back(0.0);
    l.x_mm.push_back(100.0 * (pose[i] + 1));
    l.T_mm.push_back(0.0);
    l.comp_mm.push_back(0.0);
    l.X_mm.push_back(xyz[i][0]);
    l.Y_mm.push_back(xyz[i][1]);
    l.Z_mm.push_back(xyz[i][2]);
    l.valid.push_back(1);
    l.station.push_back(0);
    l.line.push_back(static_cast<long>(i) + 2);
  }
  l.path = "w.csv";
  return l;
}

TEST(GroupWeights, SinglePointGroupsTakeTheInstrumentsUncertainty) {
  io::Log l = MakeLog({0, 1, 2}, {{{1, 2, 3}}, {{4, 5, 6}}, {{7, 8, 9}}});
  l.extra.push_back({"u_X_mm", {0.010, 0.020, 0.030}});
  l.extra.push_back({"u_Y_mm", {0.011, 0.021, 0.031}});
  l.extra.push_back({"u_Z_mm", {0.012, 0.022, 0.032}});
  const FitProblem p = MakeFitProblem({l}, {}, GroupingOptions{});
  ASSERT_EQ(p.num_groups(), 3);
  for (int g = 0; g < 3; ++g)
    for (int a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(p.groups[g].sigma_mm[a], 0.010 * (g + 1) + 0.001 * a);
}

TEST(GroupWeights, ThreeDUncertaintySplitOverTheAxes) {
  io::Log l = MakeLog({0, 1}, {{{1, 2, 3}}, {{4, 5, 6}}});
  l.extra.push_back({"u_mm", {0.03, 0.06}});
  const FitProblem p = MakeFitProblem({l}, {}, GroupingOptions{});
  for (int g = 0; g < 2; ++g)
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(p.groups[g].sigma_mm[a], 0.03 * (g + 1) / std::sqrt(3.0), 1e-15);
}

TEST(GroupWeights, ScatterShrunkTowardsTheStatedUncertainty) {
  // One group of 4 samples: X = 0, 0.02, 0.04, 0.06 (sample std s), u_X = 0.05:
  // var = (3 s^2 + 5 u^2) / 8, sigma = sqrt(var / 4).
  io::Log l = MakeLog({0, 0, 0, 0}, {{{0.00, 1, 1}}, {{0.02, 1, 1}}, {{0.04, 1, 1}}, {{0.06, 1, 1}}});
  l.extra.push_back({"u_X_mm", {0.05, 0.05, 0.05, 0.05}});
  l.extra.push_back({"u_Y_mm", {0.05, 0.05, 0.05, 0.05}});
  l.extra.push_back({"u_Z_mm", {0.05, 0.05, 0.05, 0.05}});
  const FitProblem p = MakeFitProblem({l}, {}, GroupingOptions{});
  ASSERT_EQ(p.num_groups(), 1);
  const double s2 = (0.03 * 0.03 + 0.01 * 0.01) * 2 / 3.0;  // deviations -0.03, -0.01, 0.01, 0.03
  EXPECT_NEAR(p.groups[0].sigma_mm[0], std::sqrt((3 * s2 + 5 * 0.05 * 0.05) / 8.0 / 4.0), 1e-15);
  EXPECT_NEAR(p.groups[0].sigma_mm[1], std::sqrt((5 * 0.05 * 0.05) / 8.0 / 4.0), 1e-15);  // no scatter in Y
}

}  // namespace
}  // namespace libfit::fit

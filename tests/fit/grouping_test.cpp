// Dwell groups and integer state channels (problem.hpp,
// GroupingOptions::split_integer_levels): a dwell during which an arm number
// changes is two groups at levels that exist, not one at fork 1.5; a
// continuous sensor or a channel switched off (NaN) never splits.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "libfit/fit/problem.hpp"

namespace libfit::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// n rows at one pose, one station, measured.
io::Log OnePose(std::size_t n) {
  io::Log l;
  for (std::size_t i = 0; i < n; ++i) {
    l.t_s.push_back(static_cast<double>(i));
    l.z_mm.push_back(500.0);
    l.theta_deg.push_back(0.0);
    l.x_mm.push_back(1000.0);
    l.T_mm.push_back(0.0);
    l.comp_mm.push_back(0.0);
    l.X_mm.push_back(1.0 + 1e-3 * static_cast<double>(i % 2));
    l.Y_mm.push_back(2.0);
    l.Z_mm.push_back(3.0);
    l.valid.push_back(1);
    l.station.push_back(0);
    l.line.push_back(static_cast<long>(i) + 2);
  }
  l.path = "g.csv";
  return l;
}

std::vector<double> GroupValues(const FitProblem& p, const char* ch) {
  std::vector<double> v;
  const int c = p.FindChannel(ch);
  for (int g = 0; g < p.num_groups(); ++g) v.push_back(c >= 0 ? p.channel(g, c) : kNaN);
  return v;
}

TEST(Grouping, IntegerStateChangeSplitsTheDwell) {
  io::Log l = OnePose(6);
  l.extra.push_back({"fork", {1, 1, 1, 2, 2, 2}});
  const FitProblem p = MakeFitProblem({l}, {}, GroupingOptions{});
  ASSERT_EQ(p.num_groups(), 2);
  EXPECT_EQ(GroupValues(p, "fork"), (std::vector<double>{1.0, 2.0}));
}

TEST(Grouping, OffTheOldWayOneGroupAtTheMean) {
  io::Log l = OnePose(6);
  l.extra.push_back({"fork", {1, 1, 1, 2, 2, 2}});
  GroupingOptions o;
  o.split_integer_levels = 0;
  const FitProblem p = MakeFitProblem({l}, {}, o);
  ASSERT_EQ(p.num_groups(), 1);
  EXPECT_DOUBLE_EQ(GroupValues(p, "fork")[0], 1.5);
}

TEST(Grouping, ContinuousSensorAndSwitchedOffChannelDoNotSplit) {
  io::Log l = OnePose(6);
  l.extra.push_back({"temp_C", {20.00, 20.01, 20.02, 20.03, 20.04, 20.05}});
  l.extra.push_back({"arm", {1, 1, kNaN, kNaN, 1, 1}});
  // Integer but more levels than a state has (a counter): averaged.
  l.extra.push_back({"count", {1, 2, 3, 4, 5, 6}});
  GroupingOptions o;
  o.split_integer_levels = 5;
  const FitProblem p = MakeFitProblem({l}, {}, o);
  ASSERT_EQ(p.num_groups(), 1);
  EXPECT_NEAR(GroupValues(p, "temp_C")[0], 20.025, 1e-12);
  EXPECT_DOUBLE_EQ(GroupValues(p, "count")[0], 3.5);
}

TEST(Grouping, NegativeLevelLimitRefused) {
  GroupingOptions o;
  o.split_integer_levels = -1;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("split_integer_levels"), std::string::npos);
}

}  // namespace
}  // namespace libfit::fit

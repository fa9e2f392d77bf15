// CountLevels / IsIntegerValue: a state is told from a sensor the same way
// by grouping, the lag channels and the diagnosis.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "libfit/io/channel_levels.hpp"

namespace libfit::io {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(ChannelLevels, AMeanOfIntegerSamplesIsAnInteger) {
  double sum = 0.0;
  for (int i = 0; i < 49; ++i) sum += 2.0;
  const double mean = sum * (1.0 / 49.0);  // 1.9999999999999998 (issue 14)
  ASSERT_NE(mean, 2.0);
  EXPECT_TRUE(IsIntegerValue(mean));
  EXPECT_FALSE(IsIntegerValue(1.5));
  EXPECT_FALSE(IsIntegerValue(2.0 + 10 * kIntegerTolerance));
}

TEST(ChannelLevels, StatesAndSensors) {
  const LevelCount arm = CountLevels({1, 1, 2, 2, 1, kNaN, 2, kInf}, 8);
  EXPECT_TRUE(arm.integer);
  EXPECT_EQ(arm.distinct, 2);
  const LevelCount near = CountLevels({1.0, 1.9999999999999998, 2.0}, 8);
  EXPECT_TRUE(near.integer);
  EXPECT_EQ(near.distinct, 2);  // rounded before counting
  const LevelCount temp = CountLevels({20.1, 20.2, 20.3, 21.0, 20.1}, 8);
  EXPECT_FALSE(temp.integer);
  EXPECT_EQ(temp.distinct, 4);
  const LevelCount none = CountLevels({kNaN, kNaN}, 8);
  EXPECT_TRUE(none.integer);
  EXPECT_EQ(none.distinct, 0);
}

TEST(ChannelLevels, CountStopsAboveTheCapButTheIntegerFlagIsComplete) {
  std::vector<double> counter;
  for (int i = 0; i < 100; ++i) counter.push_back(i);
  const LevelCount c = CountLevels(counter, 8);
  EXPECT_TRUE(c.integer);
  EXPECT_EQ(c.distinct, 9);  // cap + 1: "more than 8"
  counter.push_back(99.5);   // one non-integer after the cap was reached
  EXPECT_FALSE(CountLevels(counter, 8).integer);
}

}  // namespace
}  // namespace libfit::io

// The fit's lagged sensor channels (prep/lag_channels.hpp) against the closed
// form of a first-order lag's step response, the duration rule (a tau longer
// than the log is a ramp in time: not offered) and the channels a
// compensation file names (made whatever the log's duration).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "libfit/prep/lag_channels.hpp"

namespace libfit::prep {
namespace {

// Rows every 10 s for duration_s; temp_C steps from 20 to 30 degC after the
// first row, arm_id is an integer state (never lagged).
io::Log StepLog(double duration_s) {
  io::Log l;
  io::Channel temp{"temp_C", {}}, arm{"arm_id", {}};
  for (double t = 0.0; t <= duration_s + 1e-9; t += 10.0) {
    l.t_s.push_back(t);
    l.z_mm.push_back(0.0);
    l.x_mm.push_back(0.0);
    l.theta_deg.push_back(0.0);
    temp.values.push_back(t == 0.0 ? 20.0 : 30.0 + 1e-6 * std::fmod(t, 130.0));  // 13 levels: a sensor
    arm.values.push_back(1.0);
  }
  l.extra = {temp, arm};
  return l;
}

const io::Channel* Find(const io::Log& l, const std::string& name) {
  const auto it = std::find_if(l.derived.begin(), l.derived.end(), [&](const io::Channel& c) { return c.name == name; });
  return it == l.derived.end() ? nullptr : &*it;
}

TEST(LagChannels, StepResponseAndDurationRule) {
  io::Log l = StepLog(3000.0);
  const int n = AddLagChannels(l, {600.0, 2400.0, 4800.0});
  EXPECT_EQ(n, 2);  // 4800 s > the 3000 s log: a ramp, not offered
  EXPECT_EQ(Find(l, "temp_C:lag4800s"), nullptr);
  EXPECT_EQ(Find(l, "arm_id:lag600s"), nullptr);
  const io::Channel* y = Find(l, "temp_C:lag600s");
  ASSERT_NE(y, nullptr);
  // Held input between rows: y_k = x_k + (y_{k-1} - x_k) e^{-dt/tau}; with the
  // reading 30 + eps_k the error against the pure step's closed form stays
  // within max(eps) = 1.2e-4 degC.
  for (std::size_t i = 1; i < l.size(); ++i)
    EXPECT_NEAR(y->values[i], 30.0 - 10.0 * std::exp(-l.t_s[i] / 600.0), 1.3e-4) << "row " << i;
}

TEST(LagChannels, TheFilesChannelsWhateverTheDuration) {
  io::Log l = StepLog(600.0);
  EXPECT_EQ(AddLagChannels(l, {4800.0}), 0);
  EXPECT_EQ(AddLagChannelsFor(l, {"z_mm", "temp_C:lag4800s", "missing_C:lag600s"}), 1);
  const io::Channel* y = Find(l, "temp_C:lag4800s");
  ASSERT_NE(y, nullptr);
  EXPECT_NEAR(y->values.back(), 30.0 - 10.0 * std::exp(-600.0 / 4800.0), 1.3e-4);
}

}  // namespace
}  // namespace libfit::prep

// The compensator's lag filter reproduces the fitter's lag channels
// (prep::AddLagChannels) over a bundled log with a temperature sensor
// (data/drift_temp: t_s, temp_C, ~4 h at 10 Hz): stepped once per row with
// the row's dt and raw temp_C, each state equals the fitted channel.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "fixtures.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/prep/lag_channels.hpp"
#include "libfit/runtime/compensator.hpp"

namespace libfit::runtime {
namespace {

const std::vector<double>* Derived(const io::Log& log, const std::string& name) {
  for (const auto& c : log.derived)
    if (c.name == name) return &c.values;
  return nullptr;
}

TEST(LagFilterVsFitter, DriftTempLog) {
  io::Log log = io::ReadLog(std::string(LIBFIT_SOURCE_DIR) + "/data/drift_temp/log.csv", io::ReadOptions{});
  ASSERT_GT(prep::AddLagChannels(log, {600.0, 1200.0}), 0);
  const std::vector<double>* raw = log.Find("temp_C");
  const std::vector<double>* fast = Derived(log, "temp_C:lag600s");
  const std::vector<double>* slow = Derived(log, "temp_C:lag1200s");
  ASSERT_TRUE(raw && fast && slow);
  CompensatorOptions o;
  o.lag_filter = LagFilter::kCompensator;
  Compensator c;
  ASSERT_EQ(c.Load(testing::TempLagComp(), o, nullptr), LoadStatus::kOk);
  ASSERT_EQ(c.lag_channels().size(), 2u);
  double worst = 0.0, moved = 0.0;
  for (std::size_t i = 0; i < log.size(); ++i) {
    // The fitter's dt (prep/src/lag_channels.cpp): time since the previous row, >= 0.
    const double dt_s = i > 0 ? std::max(log.t_s[i] - log.t_s[i - 1], 0.0) : 0.0;
    const double ch[3] = {(*raw)[i], 1.0, (*raw)[i]};
    ASSERT_GE(static_cast<int>(c.Step(dt_s, ch).status), 0) << "row " << i;
    const double e = std::max(std::abs(c.lag_state(0) - (*fast)[i]), std::abs(c.lag_state(1) - (*slow)[i]));
    worst = std::max(worst, e);
    ASSERT_LE(e, 1e-12) << "row " << i;
    moved = std::max(moved, std::abs((*slow)[i] - (*raw)[i]));
  }
  EXPECT_GT(moved, 0.1);  // the lag is not trivial on this log (degC)
  std::printf("data/drift_temp: %zu rows, max |runtime lag - fitter lag| %.3g degC (max lag %.3g degC)\n", log.size(),
              worst, moved);
}

}  // namespace
}  // namespace libfit::runtime

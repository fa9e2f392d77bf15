// Time base of logs whose stamps are exact, rounded, repeated or jittered,
// against the rate and rounding they were written with.
#include "libfit/prep/time_base.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace libfit::prep {
namespace {

// n stamps k / rate_hz from t0, rounded to quantum_s (0: exact).
std::vector<double> Stamps(std::size_t n, double rate_hz, double quantum_s, double t0 = 12.0) {
  std::vector<double> t;
  for (std::size_t k = 0; k < n; ++k) {
    const double v = t0 + static_cast<double>(k) / rate_hz;
    t.push_back(quantum_s > 0 ? std::round(v / quantum_s) * quantum_s : v);
  }
  return t;
}

std::size_t StepsAboveGap(const std::vector<double>& t, const TimeBase& tb) {
  std::size_t g = 0;
  for (std::size_t i = 1; i < t.size(); ++i) g += tb.IsGap(t[i] - t[i - 1]) ? 1 : 0;
  return g;
}

TEST(TimeBase, ExactStampsKeepTheClassicGap) {
  const auto t = Stamps(50000, 1000.0, 0.0);
  const TimeBase tb = EstimateTimeBase(t);
  EXPECT_NEAR(tb.period_s, 1e-3, 1e-12);
  EXPECT_NEAR(tb.quantum_s, 1e-3, 1e-12);  // regular stamps lie on a grid of one period
  EXPECT_LT(tb.jitter_s, 1e-9);
  EXPECT_NEAR(tb.gap_s, 1.5e-3, 1e-9);     // one missing row is a gap
  EXPECT_EQ(tb.gaps, 0u);
  EXPECT_EQ(tb.repeated, 0u);
}

TEST(TimeBase, RoundedStampsAreNoGaps) {
  // 800 Hz written to 1 ms: steps of 1 and 2 ms, the period is 1.25 ms.
  auto t = Stamps(80000, 800.0, 1e-3);
  const TimeBase tb = EstimateTimeBase(t);
  EXPECT_NEAR(tb.period_s, 1.25e-3, 1e-8);
  EXPECT_NEAR(tb.median_step_s, 1e-3, 1e-9);
  EXPECT_NEAR(tb.quantum_s, 1e-3, 1e-9);
  EXPECT_GE(tb.jitter_s, 1e-3 - 1e-9);      // one quantum
  EXPECT_GT(tb.gap_s, 2e-3 + 0.25e-3);     // above the largest rounded step, with margin
  EXPECT_EQ(tb.gaps, 0u);
  EXPECT_EQ(StepsAboveGap(t, tb), 0u);
  // Three missing rows (3.75 ms more) are a gap, whatever the rounding.
  for (std::size_t cut : {1000u, 20001u, 50002u, 70003u}) {
    auto u = t;
    u.erase(u.begin() + static_cast<long>(cut), u.begin() + static_cast<long>(cut) + 3);
    const TimeBase tu = EstimateTimeBase(u);
    EXPECT_EQ(StepsAboveGap(u, tu), 1u) << cut;
    EXPECT_NEAR(tu.period_s, 1.25e-3, 1e-6);
  }
}

TEST(TimeBase, RepeatedStampsOfAFastTracker) {
  // 2 kHz written to 1 ms: pairs of rows share a stamp (t0 off the rounding ties).
  const auto t = Stamps(40000, 2000.0, 1e-3, 12.00021);
  const TimeBase tb = EstimateTimeBase(t);
  EXPECT_NEAR(tb.period_s, 0.5e-3, 1e-3 / 40000);  // rounding of the two end stamps
  EXPECT_NEAR(tb.quantum_s, 1e-3, 1e-9);
  EXPECT_NEAR(static_cast<double>(tb.repeated), 20000.0, 2.0);
  EXPECT_EQ(tb.normal_repeat, 2u);
  EXPECT_LE(tb.max_repeat, 2u);
  EXPECT_EQ(StepsAboveGap(t, tb), 0u);
}

TEST(TimeBase, ContinuousJitterAndRealGaps) {
  // 500 Hz, each stamp jittered by N(0, 40 us), and five beam breaks of 0.3 s.
  std::mt19937_64 rng(17);
  std::normal_distribution<double> j(0.0, 40e-6);
  std::vector<double> t;
  double base = 3.0;
  for (int k = 0; k < 100000; ++k) {
    if (k % 20000 == 10000) base += 0.3;
    t.push_back(base + k * 2e-3 + j(rng));
  }
  std::sort(t.begin(), t.end());
  const TimeBase tb = EstimateTimeBase(t);
  EXPECT_EQ(tb.quantum_s, 0.0);
  EXPECT_NEAR(tb.period_s, 2e-3, 1e-6);     // the breaks do not enter the period
  EXPECT_GT(tb.jitter_s, 3 * 40e-6);         // the step spread (sigma sqrt 2) at 0.1 % / 99.9 %
  EXPECT_LT(tb.jitter_s, 8 * 40e-6);
  EXPECT_EQ(StepsAboveGap(t, tb), 5u);       // exactly the breaks
  EXPECT_EQ(tb.gaps, 5u);
}

TEST(TimeBase, TimeThatDoesNotAdvance) {
  const TimeBase same = EstimateTimeBase(std::vector<double>(100, 7.0));
  EXPECT_EQ(same.period_s, 0.0);
  EXPECT_EQ(same.repeated, 99u);
  EXPECT_EQ(same.max_repeat, 100u);
  EXPECT_TRUE(std::isinf(same.gap_s));
  const TimeBase one = EstimateTimeBase({1.0});
  EXPECT_EQ(one.steps, 0u);
  EXPECT_EQ(one.period_s, 0.0);
}

}  // namespace
}  // namespace libfit::prep

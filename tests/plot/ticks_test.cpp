// Nice ticks (1-2-5 rule) against hand-worked cases and a brute-force check.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "libfit/plot/ticks.hpp"
#include "sweep.hpp"

namespace libfit::plot {
namespace {

void ExpectTicks(const Ticks& t, std::vector<double> want, double step) {
  ASSERT_EQ(t.values.size(), want.size());
  EXPECT_DOUBLE_EQ(t.step, step);
  for (std::size_t i = 0; i < want.size(); ++i) EXPECT_DOUBLE_EQ(t.values[i], want[i]) << i;
}

TEST(NiceTicks, KnownCases) {
  ExpectTicks(NiceTicks(0, 10, 6), {0, 2, 4, 6, 8, 10}, 2);
  ExpectTicks(NiceTicks(0, 10, 11), {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10}, 1);
  ExpectTicks(NiceTicks(0, 10, 5), {0, 5, 10}, 5);  // step 2 would give 6
  ExpectTicks(NiceTicks(-3.7, 12.2, 8), {-2, 0, 2, 4, 6, 8, 10, 12}, 2);
  ExpectTicks(NiceTicks(0.0013, 0.0091, 5), {0.002, 0.004, 0.006, 0.008}, 0.002);
  ExpectTicks(NiceTicks(123456, 123789, 5), {123500, 123600, 123700}, 100);  // step 50 gives 6
  ExpectTicks(NiceTicks(10, 0, 6), {0, 2, 4, 6, 8, 10}, 2);                 // swapped limits
  ExpectTicks(NiceTicks(-1, 1, 5), {-1, -0.5, 0, 0.5, 1}, 0.5);
  ExpectTicks(NiceTicks(0, 1, 11), {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0}, 0.1);
  ExpectTicks(NiceTicks(-250, -20, 4), {-200, -100}, 100);
  EXPECT_EQ(NiceTicks(0, 1, 11).exponent, -1);
  // Decimal values come out exactly as their literals (no 0.30000000000000004).
  EXPECT_EQ(NiceTicks(0, 1, 11).values[3], 0.3);
  EXPECT_EQ(NiceTicks(0, 1, 11).values[7], 0.7);
}

TEST(NiceTicks, NoNegativeZero) {
  const Ticks t = NiceTicks(-1, 1, 5);
  EXPECT_FALSE(std::signbit(t.values[2]));
}

TEST(NiceTicks, DegenerateAndNonFinite) {
  EXPECT_EQ(NiceTicks(3.5, 3.5, 5).values, std::vector<double>{3.5});
  EXPECT_TRUE(NiceTicks(std::nan(""), 1, 5).values.empty());
  EXPECT_TRUE(NiceTicks(0, INFINITY, 5).values.empty());
  EXPECT_EQ(NiceTicks(0, 10, 0).values.size(), 2u);  // max_count clamped to 2: step 10
}

// Independent check: among all steps {1,2,5} x 10^k the chosen one is the finest
// with count <= max_count, counted by stepping through the range.
TEST(NiceTicks, FinestStepSweep) {
  std::mt19937_64 rng(libfit::test::Seed());
  std::uniform_real_distribution<double> mag(-6, 6), u(-1, 1);
  std::uniform_int_distribution<int> cnt(2, 15);
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const double scale = std::pow(10.0, mag(rng));
    const double a = u(rng) * scale * 10, b = a + std::fabs(u(rng)) * scale + 1e-3 * scale;
    const int max_count = cnt(rng);
    const Ticks t = NiceTicks(a, b, max_count);
    ASSERT_FALSE(t.values.empty());
    ASSERT_LE(static_cast<int>(t.values.size()), max_count);
    const double m = t.step / std::pow(10.0, t.exponent);
    EXPECT_TRUE(std::fabs(m - 1) < 1e-9 || std::fabs(m - 2) < 1e-9 || std::fabs(m - 5) < 1e-9) << m;
    for (std::size_t i = 0; i < t.values.size(); ++i) {
      EXPECT_GE(t.values[i], a - 1e-9 * t.step);
      EXPECT_LE(t.values[i], b + 1e-9 * t.step);
      if (i) {
        EXPECT_NEAR(t.values[i] - t.values[i - 1], t.step, 1e-9 * t.step);
      }
    }
    // The next finer 1-2-5 step would not fit.
    const double finer = std::fabs(m - 1) < 1e-9 ? t.step / 2 : std::fabs(m - 2) < 1e-9 ? t.step / 2 : t.step * 2 / 5;
    int n = 0;
    for (double v = std::ceil(a / finer - 1e-9) * finer; v <= b + 1e-9 * finer; v += finer) ++n;
    EXPECT_GT(n, max_count) << "a=" << a << " b=" << b << " step=" << t.step;
  }
}

TEST(FormatTick, DecimalsFollowTheStep) {
  const Ticks t = NiceTicks(0, 1, 11);
  EXPECT_EQ(FormatTick(0.3, t), "0.3");
  EXPECT_EQ(FormatTick(0.0, t), "0");
  EXPECT_EQ(FormatTick(0.25, NiceTicks(0, 0.5, 11)), "0.25");
  EXPECT_EQ(FormatTick(-10, NiceTicks(-20, 20, 9)), "-10");
  EXPECT_EQ(FormatTick(0.004, NiceTicks(0.0013, 0.0091, 5)), "0.004");
  EXPECT_EQ(FormatTick(2e-7, NiceTicks(0, 1e-6, 6)), "2e-07");
}

TEST(PaddedLimits, PadsAndWidensDegenerate) {
  auto [a, b] = PaddedLimits(0, 10, 0.05);
  EXPECT_DOUBLE_EQ(a, -0.5);
  EXPECT_DOUBLE_EQ(b, 10.5);
  auto [c, d] = PaddedLimits(5, 5, 0.05);
  EXPECT_LT(c, 5);
  EXPECT_GT(d, 5);
  auto [e, f] = PaddedLimits(0, 0, 0.05);
  EXPECT_DOUBLE_EQ(e, -1);
  EXPECT_DOUBLE_EQ(f, 1);
  auto [g, h] = PaddedLimits(std::nan(""), 1, 0.05);
  EXPECT_DOUBLE_EQ(g, 0);
  EXPECT_DOUBLE_EQ(h, 1);
}

TEST(LinearMap, MapsAndInverts) {
  const LinearMap x{0, 10, 100, 200};
  EXPECT_DOUBLE_EQ(x(5), 150);
  EXPECT_DOUBLE_EQ(x(0), 100);
  EXPECT_DOUBLE_EQ(x.Inverse(175), 7.5);
  const LinearMap y{-1, 1, 500, 100};  // pixel rows grow downwards
  EXPECT_DOUBLE_EQ(y(1), 100);
  EXPECT_DOUBLE_EQ(y(0), 300);
  EXPECT_DOUBLE_EQ(y.Inverse(400), -0.5);
}

}  // namespace
}  // namespace libfit::plot

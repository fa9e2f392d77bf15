// Acc/dec filters against closed-form velocity profiles (paper Eq. 1, 3).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "libfit/interp/filter.hpp"
#include "sweep.hpp"

namespace li = libfit::interp;

namespace {

// Continuous trapezoid: ramp a (samples), cruise until n_pulse, amplitude v.
double TrapezoidVelocity(double t, double a, double n_pulse, double v) {
  return v * std::max(0.0, std::min({t / a, 1.0, (n_pulse + a - t) / a}));
}

// Continuous step response of two cascaded boxes of widths a, b (samples).
double SCurveStep(double t, double a, double b) {
  if (a < b) std::swap(a, b);
  if (t <= 0.0) return 0.0;
  if (t <= b) return t * t / (2.0 * a * b);
  if (t <= a) return (t - 0.5 * b) / a;
  if (t <= a + b) return 1.0 - (a + b - t) * (a + b - t) / (2.0 * a * b);
  return 1.0;
}

std::vector<double> Pulse(int n_pulse, int total, double v) {
  std::vector<double> u(total, 0.0);
  for (int i = 0; i < n_pulse && i < total; ++i) u[i] = v;
  return u;
}

}  // namespace

TEST(Filter, FirstOrderIsSampledTrapezoid) {
  std::mt19937_64 rng(libfit::test::Seed());
  const int n = std::max(20, libfit::test::Sweeps() / 20);
  for (int c = 0; c < n; ++c) {
    const int m = std::uniform_int_distribution<int>(1, 900)(rng);
    const int np = m + std::uniform_int_distribution<int>(0, 2000)(rng);
    const double v = std::uniform_real_distribution<double>(0.01, 3.0)(rng);
    li::MovingAverage ma;
    ma.Reserve(1000, 1);
    ASSERT_TRUE(ma.Reset(m));
    const auto u = Pulse(np, np + m + 5, v);
    double pos = 0.0, in_sum = 0.0;
    for (std::size_t k = 0; k < u.size(); ++k) {
      double y = 0.0;
      ma.Step(&u[k], &y);
      // Output of sample k is the trapezoid at t = k + 1 (samples).
      ASSERT_NEAR(y, TrapezoidVelocity(k + 1.0, m, np, v), 1e-12 * v * np) << "m " << m << " k " << k;
      pos += y;
      in_sum += u[k];
    }
    EXPECT_NEAR(pos, in_sum, 1e-9 * in_sum);  // the filter keeps the path length
  }
}

TEST(Filter, SecondOrderMatchesClosedFormSCurve) {
  std::mt19937_64 rng(libfit::test::Seed() + 1);
  const int n = std::max(20, libfit::test::Sweeps() / 20);
  for (int c = 0; c < n; ++c) {
    const int m1 = std::uniform_int_distribution<int>(2, 600)(rng);
    const int m2 = std::uniform_int_distribution<int>(2, 600)(rng);
    const int np = m1 + m2 + std::uniform_int_distribution<int>(0, 1500)(rng);
    const double v = std::uniform_real_distribution<double>(0.01, 3.0)(rng);
    li::FirFilter f;
    f.Reserve(600, 1);
    li::FilterShape s;
    s.stages = 2;
    s.taps = {m1, m2};
    ASSERT_TRUE(f.Reset(s));
    const auto u = Pulse(np, np + m1 + m2 + 5, v);
    double max_err = 0.0, pos = 0.0, jerk_bound = v / (2.0 * m1 * m2);
    for (std::size_t k = 0; k < u.size(); ++k) {
      double y = 0.0;
      f.Step(&u[k], &y);
      // Discrete cascade = continuous S-curve at t = k + 3/2 up to the
      // midpoint-rule error at the two kinks (<= v / (4 m1 m2)).
      const double t = k + 1.5;
      const double ref = v * (SCurveStep(t, m1, m2) - SCurveStep(t - np, m1, m2));
      max_err = std::max(max_err, std::fabs(y - ref));
      pos += y;
    }
    EXPECT_LE(max_err, jerk_bound) << "m1 " << m1 << " m2 " << m2;
    EXPECT_NEAR(pos, v * np, 1e-9 * v * np);
  }
}

TEST(Filter, AccDecIndependentRampsAreExactDifferenceOfSteps) {
  std::mt19937_64 rng(libfit::test::Seed() + 2);
  const int n = std::max(20, libfit::test::Sweeps() / 20);
  for (int c = 0; c < n; ++c) {
    const int ma = std::uniform_int_distribution<int>(1, 500)(rng);
    const int md = std::uniform_int_distribution<int>(1, 500)(rng);
    const int np = std::max(ma, md) + std::uniform_int_distribution<int>(0, 800)(rng);
    const double v = std::uniform_real_distribution<double>(0.01, 3.0)(rng);
    li::AccDecFilter f;
    f.Reserve(500);
    li::FilterShape a, d;
    a.taps = {ma, 1};
    d.taps = {md, 1};
    ASSERT_TRUE(f.Reset(a, d));
    const auto u = Pulse(np, np + std::max(ma, md) + 5, v);
    double pos = 0.0;
    for (std::size_t k = 0; k < u.size(); ++k) {
      const double y = f.Step(u[k]);
      // Ramp up over ma samples, cruise, ramp down over md samples.
      const double t = k + 1.0;
      const double up = std::min(t / ma, 1.0), down = std::clamp((t - np) / md, 0.0, 1.0);
      ASSERT_NEAR(y, v * (up - down), 1e-12 * v * np) << k;
      pos += y;
    }
    // Sum of the output = sum of the input + (Lag_dec - Lag_acc) * v.
    EXPECT_NEAR(pos, v * np + 0.5 * (md - ma) * v, 1e-9 * v * np);
  }
}

TEST(Filter, RejectsTapsOutsideCapacity) {
  li::MovingAverage ma;
  ma.Reserve(10, 2);
  EXPECT_FALSE(ma.Reset(0));
  EXPECT_FALSE(ma.Reset(11));
  EXPECT_TRUE(ma.Reset(10));
}

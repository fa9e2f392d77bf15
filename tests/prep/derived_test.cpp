// Derived channels vs analytic derivatives of a known motion, with the
// Taylor-remainder bounds of the finite-difference formulas as tolerances.
#include "libfit/prep/derived.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "libfit/io/reader.hpp"
#include "sweep.hpp"

namespace libfit::prep {
namespace {

using namespace libfit::io;  // the logs prepared

// y = A sin(w t) + B t^2 (mm); M3, M4 bound |y'''|, |y''''|.
struct Motion {
  double A = 150, w = 2 * M_PI * 0.7, B = 3;
  double y(double t) const { return A * std::sin(w * t) + B * t * t; }
  double v(double t) const { return A * w * std::cos(w * t) + 2 * B * t; }
  double a(double t) const { return -A * w * w * std::sin(w * t) + 2 * B; }
  double M3() const { return A * w * w * w; }
  double M4() const { return A * w * w * w * w; }
};

// Non-uniform times (jitter), with every 5th time repeated.
std::vector<double> Times(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> h(0.006, 0.014);
  std::vector<double> t;
  double s = 0.3;
  for (std::size_t i = 0; i < n; ++i) {
    t.push_back(s);
    if (i % 5 == 2) t.push_back(s);
    s += h(rng);
  }
  return t;
}

TEST(Derived, VelocityAndAccelerationMatchAnalyticWithinTaylorBounds) {
  const Motion m;
  const int cases = std::max(1, libfit::test::Sweeps() / 200);
  for (int c = 0; c < cases; ++c) {
    const std::vector<double> t = Times(800, libfit::test::Seed() + static_cast<std::uint64_t>(c));
    std::vector<double> y;
    for (double ti : t) y.push_back(m.y(ti));
    const std::vector<double> v = Velocity(t, y), a = Acceleration(t, y);
    // Unique times and their neighbours.
    std::vector<double> u;
    for (double ti : t)
      if (u.empty() || ti != u.back()) u.push_back(ti);
    std::size_t k = 0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      while (u[k] != t[i]) ++k;
      const double eps = 1e-9 * (1 + std::abs(m.v(t[i])));
      double bv, ba;
      if (k == 0 || k + 1 == u.size()) {
        const double h1 = k == 0 ? u[1] - u[0] : u[k] - u[k - 1];
        const double h2 = k == 0 ? u[2] - u[1] : u[k - 1] - u[k - 2];
        bv = h1 * (h1 + h2) / 6 * m.M3();
        const std::size_t kk = k == 0 ? 1 : k - 1;  // copied from the neighbour
        const double g1 = u[kk] - u[kk - 1], g2 = u[kk + 1] - u[kk];
        ba = std::abs(g2 - g1) / 3 * m.M3() + (g1 * g1 * g1 + g2 * g2 * g2) / (12 * (g1 + g2)) * m.M4() + h1 * m.M3();
      } else {
        const double h1 = u[k] - u[k - 1], h2 = u[k + 1] - u[k];
        bv = h1 * h2 / 6 * m.M3();
        ba = std::abs(h2 - h1) / 3 * m.M3() + (h1 * h1 * h1 + h2 * h2 * h2) / (12 * (h1 + h2)) * m.M4();
      }
      ASSERT_LE(std::abs(v[i] - m.v(t[i])), bv + eps) << "row " << i << " t " << t[i];
      ASSERT_LE(std::abs(a[i] - m.a(t[i])), ba + 1e3 * eps) << "row " << i << " t " << t[i];
      if (i > 0 && t[i] == t[i - 1]) {
        EXPECT_EQ(v[i], v[i - 1]);
        EXPECT_EQ(a[i], a[i - 1]);
      }
    }
  }
}

TEST(Derived, SecondOrderConvergence) {
  // Halving the step divides the interior velocity error by ~4 (uniform grid).
  const Motion m;
  auto max_err = [&](double h) {
    std::vector<double> t, y;
    for (double s = 0; s <= 3.0; s += h) t.push_back(s), y.push_back(m.y(s));
    const auto v = Velocity(t, y);
    double e = 0;
    for (std::size_t i = 1; i + 1 < t.size(); ++i) e = std::max(e, std::abs(v[i] - m.v(t[i])));
    return e;
  };
  const double r = max_err(0.02) / max_err(0.01);
  EXPECT_GT(r, 3.6);
  EXPECT_LT(r, 4.4);
}

TEST(Derived, RepeatedTimesWithDifferentValuesAverage) {
  const std::vector<double> t = {0, 1, 1, 2};
  const std::vector<double> y = {0, 1, 3, 4};  // the point at t = 1 is y = 2
  const auto v = Velocity(t, y);
  EXPECT_DOUBLE_EQ(v[1], 2.0);
  EXPECT_DOUBLE_EQ(v[2], 2.0);
  EXPECT_TRUE(std::isfinite(v[0]) && std::isfinite(v[3]));
  const auto a = Acceleration(t, y);
  EXPECT_DOUBLE_EQ(a[1], 0.0);
  // All rows at one time: 0, not NaN.
  EXPECT_EQ(Velocity({5, 5, 5}, {1, 2, 3}), (std::vector<double>{0, 0, 0}));
  EXPECT_EQ(Acceleration({5, 5}, {1, 2}), (std::vector<double>{0, 0}));
}

TEST(Derived, ConstantPositionGivesExactZero) {
  const std::vector<double> t = Times(100, 7);
  const std::vector<double> y(t.size(), 1234.567);
  for (double v : Velocity(t, y)) EXPECT_EQ(v, 0.0);
  for (double a : Acceleration(t, y)) EXPECT_EQ(a, 0.0);
}

TEST(Derived, DirectionHoldsTheLastMovement) {
  // still, up, still, down, still, up
  const std::vector<double> y = {5, 5, 6, 7, 7, 7, 6.5, 6, 6, 6.2, 6.2};
  const std::vector<double> expect = {0, 0, 1, 1, 1, 1, -1, -1, -1, 1, 1};
  EXPECT_EQ(Direction(y, 0.0), expect);
  // Jitter smaller than the deadband does not flip it.
  const std::vector<double> j = {0, 1, 2, 3, 2.98, 3.01, 2.99, 3, 2.5, 2};
  EXPECT_EQ(Direction(j, 0.05), (std::vector<double>{0, 1, 1, 1, 1, 1, 1, 1, -1, -1}));
  EXPECT_EQ(Direction(j, 0.0), (std::vector<double>{0, 1, 1, 1, -1, 1, -1, 1, -1, -1}));
}

TEST(Derived, ThetaIsUnwrapped) {
  const std::vector<double> th = {340, 350, 0, 10, 20, -330};  // +10 deg per step throughout
  const auto u = UnwrapDeg(th);
  for (std::size_t i = 1; i < u.size(); ++i) EXPECT_DOUBLE_EQ(u[i] - u[i - 1], 10.0);
  const std::vector<double> t = {0, 1, 2, 3, 4, 5};
  for (double v : Velocity(t, u)) EXPECT_NEAR(v, 10.0, 1e-9);
}

TEST(Derived, ChannelsAreAddedAndFoundByName) {
  const std::string text =
      "t_s,z_mm,theta_deg,x_mm,X_mm,Y_mm,Z_mm\n"
      "0,0,0,0,1,2,3\n0.1,1,0,0,1,2,3\n0.2,2,0,-1,1,2,3\n0.3,3,0,-2,1,2,3\n0.4,3,0,-2,1,2,3\n";
  Log log = ParseLog(text, "d.csv", {});
  AddDerivedChannels(log);
  for (const char* col : {"z_mm", "theta_deg", "x_mm"})
    for (const char* kind : {":velocity", ":acceleration", ":direction"}) {
      const auto* v = log.Find(std::string(col) + kind);
      ASSERT_NE(v, nullptr) << col << kind;
      EXPECT_EQ(v->size(), log.size());
    }
  EXPECT_EQ(log.Find("T_mm:velocity"), nullptr);  // no T_mm column
  EXPECT_EQ(log.derived.size(), 9u);
  EXPECT_NEAR((*log.Find("z_mm:velocity"))[1], 10.0, 1e-9);
  EXPECT_NEAR((*log.Find("x_mm:velocity"))[2], -10.0, 1e-9);
  EXPECT_EQ(*log.Find("z_mm:direction"), (std::vector<double>{0, 1, 1, 1, 1}));
  EXPECT_EQ(*log.Find("x_mm:direction"), (std::vector<double>{0, 0, -1, -1, -1}));
  EXPECT_EQ(*log.Find("theta_deg:direction"), (std::vector<double>{0, 0, 0, 0, 0}));
  // Recomputing replaces, not duplicates.
  AddDerivedChannels(log);
  EXPECT_EQ(log.derived.size(), 9u);
  Log with_t = ParseLog("t_s,z_mm,theta_deg,x_mm,T_mm,X_mm,Y_mm,Z_mm\n0,0,0,0,0,1,2,3\n1,0,0,0,5,1,2,3\n", "t.csv", {});
  AddDerivedChannels(with_t);
  ASSERT_NE(with_t.Find("T_mm:velocity"), nullptr);
  EXPECT_DOUBLE_EQ((*with_t.Find("T_mm:velocity"))[0], 5.0);
  DerivedOptions bad;
  bad.direction_deadband_mm = -1;
  EXPECT_THROW(AddDerivedChannels(with_t, bad), std::invalid_argument);
}

}  // namespace
}  // namespace libfit::prep

// Distribution tails (Boost.Math) against closed forms.
#include <gtest/gtest.h>

#include <cmath>

#include "libfit/diag/profile.hpp"
#include "libfit/diag/stats.hpp"

namespace libfit::diag {
namespace {

TEST(Stats, StudentAndF) {
  // t with 1 dof is Cauchy: P(T > t) = 1/2 - atan(t)/pi.
  for (double t : {-2.0, 0.0, 0.5, 3.0, 40.0}) EXPECT_NEAR(TSurvival(t, 1.0), 0.5 - std::atan(t) / M_PI, 1e-12);
  // t with 2 dof: P(T > t) = 1/2 - t / (2 sqrt(t^2 + 2)).
  for (double t : {0.3, 1.7, 9.0}) EXPECT_NEAR(TSurvival(t, 2.0), 0.5 - t / (2.0 * std::sqrt(t * t + 2.0)), 1e-12);
  // F(1, nu) = T(nu)^2: P(F > t^2) = 2 P(T > t).
  for (double t : {0.4, 2.0, 5.0}) EXPECT_NEAR(FSurvival(t * t, 1.0, 7.0), 2.0 * TSurvival(t, 7.0), 1e-12);
  // F(2, d2): P(F > f) = (1 + 2 f / d2)^(-d2/2).
  for (double f : {0.1, 1.0, 6.0}) EXPECT_NEAR(FSurvival(f, 2.0, 9.0), std::pow(1.0 + 2.0 * f / 9.0, -4.5), 1e-12);
  EXPECT_EQ(FSurvival(0.0, 3.0, 4.0), 1.0);
  EXPECT_TRUE(std::isnan(FSurvival(1.0, -1.0, 4.0)));
  // Far tails stay accurate (the screen's F values reach 1e5).
  EXPECT_NEAR(FSurvival(1e4, 2.0, 9.0), std::pow(1.0 + 2e4 / 9.0, -4.5), 1e-12 * std::pow(1.0 + 2e4 / 9.0, -4.5));
  // Two-sided quantile: 2 dof, P(|T| <= q) = q / sqrt(q^2 + 2).
  const double q = TQuantile(0.95, 2.0);
  EXPECT_NEAR(q / std::sqrt(q * q + 2.0), 0.95, 1e-12);
}

TEST(Profile, BinsMeansAndAnova) {
  // 40 groups, channel x_mm at 4 levels, residual = level step + alternating +-0.1.
  fit::FitProblem p;
  p.channel_names = {"t_s", "z_mm", "x_mm", "theta_deg", "T_mm", "comp_mm", "station"};
  std::vector<double> r;
  for (int g = 0; g < 40; ++g) {
    p.groups.push_back(fit::DwellGroup{});
    const double x = 1000.0 * (g % 4);
    for (double v : {static_cast<double>(g), 0.0, x, 0.0, 0.0, 0.0, 0.0}) p.channels.push_back(v);
    r.push_back((g % 4 == 3 ? 1.0 : 0.0) + ((g / 4) % 2 ? 0.1 : -0.1));
  }
  const ResidualProfile pr = Profile(p, r, 2, ProfileOptions{});
  ASSERT_EQ(pr.bins.size(), 4u);
  EXPECT_EQ(pr.levels, 4);
  EXPECT_NEAR(pr.bins[3].mean_mm, 1.0, 1e-12);
  EXPECT_NEAR(pr.bins[0].mean_mm, 0.0, 1e-12);
  EXPECT_LT(pr.bins[3].ci_lo_mm, 1.0);
  EXPECT_GT(pr.bins[3].ci_hi_mm, 1.0);
  // Between SS = 40 * 3/16, total SS = that + 40 * 0.01.
  EXPECT_NEAR(pr.variance_explained, 7.5 / (7.5 + 0.4), 1e-12);
  EXPECT_LT(pr.p_value, 1e-10);
  // The time channel: 40 levels, 8 equal-count bins of 5 groups.
  const ResidualProfile pt = Profile(p, r, 0, ProfileOptions{});
  ASSERT_EQ(pt.bins.size(), 8u);
  for (const auto& b : pt.bins) EXPECT_EQ(b.n, 5);
}

}  // namespace
}  // namespace libfit::diag

// 1-D bases: cardinal/partition properties, periodicity, analytic derivatives
// vs central finite differences, closed-form references (cos, Chebyshev via
// cos(k acos s)), exact quadratic expansion, non-finite handling.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "libfit/model/basis.hpp"
#include "sweep.hpp"

using namespace libfit::model;

namespace {

constexpr double kPi = std::numbers::pi;

std::vector<Basis> AllKinds() {
  return {Basis::Power({0, 1, 2, 3}, 1500.0),
          Basis::Chebyshev(6, 0.0, 3000.0),
          Basis::Lagrange({0.0, 700.0, 1500.0, 3000.0}),
          Basis::PaperSextic(),
          Basis::PeriodicSpline(12),
          Basis::Fourier(4),
          Basis::CubicSpline({0.0, 500.0, 1200.0, 2000.0, 3000.0}),
          Basis::Indicator({0.0, 1.0, 3.0}),
          Basis::FourierAc(3),
          Basis::Cosine(3, -150.0),
          Basis::Harmonics({{1, 90.0}, {2, 0.0}, {3, -120.0}})};
}

// Input range for a basis (deg for periodic ones).
double Draw(const Basis& b, std::mt19937_64& rng) {
  if (b.kind() == BasisKind::kIndicator) return static_cast<double>(std::uniform_int_distribution<int>(-1, 4)(rng));
  if (b.periodic()) return std::uniform_real_distribution<double>(-900.0, 900.0)(rng);
  return std::uniform_real_distribution<double>(-500.0, 3500.0)(rng);
}

}  // namespace

TEST(Basis, KindNamesRoundTrip) {
  for (int k = 0; k <= static_cast<int>(BasisKind::kHarmonics); ++k) {
    BasisKind out{};
    ASSERT_TRUE(BasisKindFromString(ToString(static_cast<BasisKind>(k)), &out));
    EXPECT_EQ(static_cast<int>(out), k);
  }
  BasisKind out{};
  EXPECT_FALSE(BasisKindFromString("nope", &out));
}

TEST(Basis, WrapDegRangeAndPeriod) {
  EXPECT_EQ(WrapDeg(180.0), -180.0);
  EXPECT_EQ(WrapDeg(-180.0), -180.0);
  EXPECT_EQ(WrapDeg(540.0), -180.0);
  EXPECT_EQ(WrapDeg(359.5), -0.5);
  std::mt19937_64 rng(libfit::test::Seed());
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    // multiples of 2^-10 deg: v + 360 k is exact, so the wrap must be too
    const double v = std::ldexp(static_cast<double>(std::uniform_int_distribution<int>(-400000, 400000)(rng)), -10);
    const int k = std::uniform_int_distribution<int>(-50, 50)(rng);
    const double w = WrapDeg(v);
    EXPECT_GE(w, -180.0);
    EXPECT_LT(w, 180.0);
    EXPECT_EQ(w, WrapDeg(v + 360.0 * k));
    EXPECT_NEAR(std::remainder(w - v, 360.0), 0.0, 1e-9);
  }
}

// The inline one-turn shortcuts must give what std::remainder gives (the
// reference definition; equal as doubles, so -0 == +0), at every branch edge
// and on random doubles of every magnitude.
TEST(Basis, WrapDegShortcutsMatchRemainder) {
  auto reference = [](double v) {
    double r = std::remainder(v, 360.0);
    if (r >= 180.0) r -= 360.0;
    return r;
  };
  std::vector<double> edges = {-540.0, -180.0, 180.0, 540.0, 0.0, -0.0, 360.0, -360.0, 720.0};
  for (double e : std::vector<double>(edges))
    for (int k = -3; k <= 3; ++k) {
      double v = e;
      for (int s = 0; s < std::abs(k); ++s) v = std::nextafter(v, k > 0 ? 1e9 : -1e9);
      edges.push_back(v);
    }
  std::mt19937_64 rng(libfit::test::Seed());
  std::uniform_real_distribution<double> turn(-600.0, 600.0), expo(-20.0, 20.0);
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    edges.push_back(turn(rng));
    edges.push_back(std::ldexp(turn(rng), static_cast<int>(expo(rng))));
  }
  for (double v : edges) {
    const double w = WrapDeg(v), r = reference(v);
    EXPECT_EQ(w, r) << v;
  }
  EXPECT_TRUE(std::isnan(WrapDeg(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(WrapDeg(std::numeric_limits<double>::infinity())));
}

TEST(Basis, FactoriesRejectBadInput) {
  EXPECT_THROW(Basis::Power({}, 1.0), std::invalid_argument);
  EXPECT_THROW(Basis::Power({1}, 0.0), std::invalid_argument);
  EXPECT_THROW(Basis::Power({-1}, 1.0), std::invalid_argument);
  EXPECT_THROW(Basis::Chebyshev(3, 1.0, 1.0), std::invalid_argument);
  EXPECT_THROW(Basis::Chebyshev(0, 0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(Basis::Lagrange({0.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(Basis::Lagrange({0.0, NAN}), std::invalid_argument);
  EXPECT_THROW(Basis::PeriodicSpline(2), std::invalid_argument);
  EXPECT_THROW(Basis::PeriodicSpline(kMaxBasisSize + 1), std::invalid_argument);
  EXPECT_THROW(Basis::Fourier(-1), std::invalid_argument);
  EXPECT_THROW(Basis::Fourier(kMaxBasisSize), std::invalid_argument);
  EXPECT_THROW(Basis::CubicSpline({1.0}), std::invalid_argument);
  EXPECT_THROW(Basis::CubicSpline({2.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(Basis::Indicator({0.5}), std::invalid_argument);
  EXPECT_THROW(Basis::Indicator({1.0, 1.0}), std::invalid_argument);
  EXPECT_THROW(Basis::Cosine(0, 0.0), std::invalid_argument);
  EXPECT_THROW(Basis::Cosine(3, NAN), std::invalid_argument);
  EXPECT_THROW(Basis::Cosine(3, 400.0), std::invalid_argument);
  EXPECT_THROW(Basis::Cosine(kMaxCosineHarmonic + 1, 0.0), std::invalid_argument);
  EXPECT_THROW(Basis::Harmonics({}), std::invalid_argument);
  EXPECT_THROW(Basis::Harmonics({{2, 0.0}, {0, 0.0}}), std::invalid_argument);
  EXPECT_THROW(Basis::Harmonics({{2, 0.0}, {1, -400.0}}), std::invalid_argument);
  EXPECT_THROW(Basis::Harmonics(std::vector<std::pair<int, double>>(kMaxBasisSize + 1, {1, 0.0})), std::invalid_argument);
}

TEST(Basis, NonFiniteInputGivesNaN) {
  for (const Basis& b : AllKinds()) {
    for (double v : {NAN, INFINITY, -INFINITY}) {
      double out[kMaxBasisSize], d[kMaxBasisSize];
      b.Evaluate(v, out, d);
      for (int k = 0; k < b.size(); ++k) {
        EXPECT_TRUE(std::isnan(out[k])) << ToString(b.kind());
        EXPECT_TRUE(std::isnan(d[k])) << ToString(b.kind());
      }
    }
  }
}

TEST(Basis, DerivativesMatchCentralDifferences) {
  std::mt19937_64 rng(libfit::test::Seed() + 1);
  for (const Basis& b : AllKinds()) {
    const double h = b.periodic() ? 1e-4 : 1e-3;  // deg or mm
    double worst = 0.0;
    for (int s = 0; s < libfit::test::Sweeps(); ++s) {
      const double v = Draw(b, rng);
      double f[kMaxBasisSize], df[kMaxBasisSize], fp[kMaxBasisSize], fm[kMaxBasisSize];
      b.Evaluate(v, f, df);
      b.Evaluate(v + h, fp, nullptr);
      b.Evaluate(v - h, fm, nullptr);
      for (int k = 0; k < b.size(); ++k) {
        const double fd = (fp[k] - fm[k]) / (2 * h);
        // scale: the function's typical slope magnitude (value / range)
        const double scale = std::max({std::abs(df[k]), std::abs(f[k]) / (b.periodic() ? 360.0 : 3000.0), 1e-6});
        worst = std::max(worst, std::abs(fd - df[k]) / scale);
      }
    }
    EXPECT_LT(worst, 1e-5) << ToString(b.kind());
  }
}

TEST(Basis, CardinalBasesInterpolateAndSumToOne) {
  struct Case {
    Basis b;
    std::vector<double> nodes;
  };
  std::vector<Case> cases = {
      {Basis::Lagrange({0.0, 700.0, 1500.0, 3000.0}), {0.0, 700.0, 1500.0, 3000.0}},
      {Basis::PaperSextic(), {-90.0, 0.0, 90.0, 180.0}},
      {Basis::CubicSpline({0.0, 500.0, 1200.0, 2000.0, 3000.0}), {0.0, 500.0, 1200.0, 2000.0, 3000.0}},
  };
  std::vector<double> pn;
  for (int k = 0; k < 12; ++k) pn.push_back(-180.0 + 30.0 * k);
  cases.push_back({Basis::PeriodicSpline(12), pn});
  std::mt19937_64 rng(libfit::test::Seed() + 2);
  for (const Case& c : cases) {
    for (size_t j = 0; j < c.nodes.size(); ++j) {
      double out[kMaxBasisSize];
      c.b.Evaluate(c.nodes[j], out, nullptr);
      for (int k = 0; k < c.b.size(); ++k) EXPECT_NEAR(out[k], k == static_cast<int>(j) ? 1.0 : 0.0, 1e-13) << ToString(c.b.kind());
    }
    for (int s = 0; s < libfit::test::Sweeps(); ++s) {
      const double v = Draw(c.b, rng);
      double out[kMaxBasisSize], d[kMaxBasisSize];
      c.b.Evaluate(v, out, d);
      double sum = 0.0, dsum = 0.0;
      for (int k = 0; k < c.b.size(); ++k) {
        sum += out[k];
        dsum += d[k];
      }
      EXPECT_NEAR(sum, 1.0, 1e-12) << ToString(c.b.kind()) << " v=" << v;
      EXPECT_NEAR(dsum, 0.0, 1e-12) << ToString(c.b.kind()) << " v=" << v;
    }
  }
}

TEST(Basis, PeriodicBasesRepeatEvery360Deg) {
  std::mt19937_64 rng(libfit::test::Seed() + 3);
  for (const Basis& b : {Basis::PaperSextic(), Basis::PeriodicSpline(7), Basis::Fourier(5), Basis::Cosine(3, 37.5),
                         Basis::Harmonics({{1, 90.0}, {3, 37.5}})}) {
    ASSERT_TRUE(b.periodic());
    for (int s = 0; s < libfit::test::Sweeps(); ++s) {
      const double v = std::uniform_real_distribution<double>(-180.0, 180.0)(rng);
      const int k = std::uniform_int_distribution<int>(-20, 20)(rng);
      double a[kMaxBasisSize], da[kMaxBasisSize], c[kMaxBasisSize], dc[kMaxBasisSize];
      b.Evaluate(v, a, da);
      b.Evaluate(v + 360.0 * k, c, dc);
      for (int j = 0; j < b.size(); ++j) {
        EXPECT_NEAR(a[j], c[j], 1e-10);
        EXPECT_NEAR(da[j], dc[j], 1e-10);
      }
    }
  }
}

TEST(Basis, ThetaBasesAreC1AcrossTheWrap) {
  // Jumps of value and slope across +-180 deg, sampled at 180 - e and -180 + e
  // and extrapolated linearly to e = 0 (2 D(e) - D(2 e)): zero for a C1 basis.
  for (const Basis& b : {Basis::PaperSextic(), Basis::PeriodicSpline(5), Basis::PeriodicSpline(24), Basis::Fourier(3),
                         Basis::Cosine(3, 37.5), Basis::Harmonics({{2, 45.0}, {3, -10.0}})}) {
    auto jumps = [&](double e, double* dv, double* dd) {
      double l[kMaxBasisSize], dl[kMaxBasisSize], r[kMaxBasisSize], dr[kMaxBasisSize];
      b.Evaluate(180.0 - e, l, dl);
      b.Evaluate(-180.0 + e, r, dr);
      for (int j = 0; j < b.size(); ++j) {
        dv[j] = l[j] - r[j];
        dd[j] = dl[j] - dr[j];
      }
    };
    const double e = 1e-5;
    double v1[kMaxBasisSize], d1[kMaxBasisSize], v2[kMaxBasisSize], d2[kMaxBasisSize];
    jumps(e, v1, d1);
    jumps(2 * e, v2, d2);
    for (int j = 0; j < b.size(); ++j) {
      EXPECT_NEAR(2 * v1[j] - v2[j], 0.0, 1e-11) << ToString(b.kind()) << " j=" << j;
      EXPECT_NEAR(2 * d1[j] - d2[j], 0.0, 1e-11) << ToString(b.kind()) << " j=" << j;
    }
    // and exactly at the wrap (180 is mapped to -180): both sides agree
    double a[kMaxBasisSize], da[kMaxBasisSize], c[kMaxBasisSize], dc[kMaxBasisSize];
    b.Evaluate(180.0, a, da);
    b.Evaluate(-180.0, c, dc);
    for (int j = 0; j < b.size(); ++j) {
      EXPECT_EQ(a[j], c[j]);
      EXPECT_EQ(da[j], dc[j]);
    }
  }
}

TEST(Basis, PeriodicSplineIsC2AndConverges) {
  // Second derivative from central differences of the analytic first
  // derivative, left and right of each node: equal for a C2 spline.
  const Basis b = Basis::PeriodicSpline(9);
  const double h = 1e-5;
  for (int node = 0; node < 9; ++node) {
    const double v = -180.0 + 40.0 * node;
    double d0[kMaxBasisSize], dl[kMaxBasisSize], dr[kMaxBasisSize], tmp[kMaxBasisSize];
    b.Evaluate(v, tmp, d0);
    b.Evaluate(v - h, tmp, dl);
    b.Evaluate(v + h, tmp, dr);
    for (int j = 0; j < 9; ++j) EXPECT_NEAR((d0[j] - dl[j]) / h, (dr[j] - d0[j]) / h, 1e-6);
  }
  // Interpolating a smooth periodic function: the error falls like h^4.
  auto g = [](double deg) { return std::cos(deg * kPi / 180) + 0.3 * std::sin(2 * deg * kPi / 180); };
  double err_prev = 0.0;
  for (int n : {8, 16, 32}) {
    const Basis s = Basis::PeriodicSpline(n);
    double err = 0.0;
    for (int t = 0; t < 2000; ++t) {
      const double v = -180.0 + 360.0 * (t + 0.37) / 2000;
      double out[kMaxBasisSize];
      s.Evaluate(v, out, nullptr);
      double y = 0.0;
      for (int j = 0; j < n; ++j) y += g(-180.0 + 360.0 * j / n) * out[j];
      err = std::max(err, std::abs(y - g(v)));
    }
    if (err_prev > 0.0) {
      EXPECT_GT(err_prev / err, 12.0) << "n=" << n;  // ~16 for h^4
    }
    err_prev = err;
  }
  EXPECT_LT(err_prev, 1e-4);
}

TEST(Basis, NaturalSplineReproducesLinesAndExtrapolatesLinearly) {
  const std::vector<double> x = {0.0, 400.0, 1100.0, 2000.0, 3000.0};
  const Basis b = Basis::CubicSpline(x);
  std::mt19937_64 rng(libfit::test::Seed() + 4);
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const double v = std::uniform_real_distribution<double>(-2000.0, 5000.0)(rng);
    double out[kMaxBasisSize], d[kMaxBasisSize];
    b.Evaluate(v, out, d);
    double y = 0.0, dy = 0.0;
    for (int j = 0; j < 5; ++j) {
      y += (3.0 - 0.002 * x[j]) * out[j];
      dy += (3.0 - 0.002 * x[j]) * d[j];
    }
    EXPECT_NEAR(y, 3.0 - 0.002 * v, 1e-11);
    EXPECT_NEAR(dy, -0.002, 1e-14);
  }
  // Outside the nodes every function is linear with the end slope; S'' = 0 at the ends.
  double d1[kMaxBasisSize], d2[kMaxBasisSize], d3[kMaxBasisSize], tmp[kMaxBasisSize];
  b.Evaluate(-100.0, tmp, d1);
  b.Evaluate(-900.0, tmp, d2);
  b.Evaluate(1e-3, tmp, d3);
  for (int j = 0; j < 5; ++j) {
    EXPECT_NEAR(d1[j], d2[j], 1e-15);
    EXPECT_NEAR(d1[j], d3[j], 1e-8);  // (d3 - d1) ~ S'' * 1e-3, S''(x0) = 0
  }
}

TEST(Basis, ClosedFormReferences) {
  std::mt19937_64 rng(libfit::test::Seed() + 5);
  const Basis four = Basis::Fourier(6), cheb = Basis::Chebyshev(9, -200.0, 1800.0), pw = Basis::Power({0, 2, 5}, 250.0);
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const double th = std::uniform_real_distribution<double>(-1000.0, 1000.0)(rng);
    double out[kMaxBasisSize];
    four.Evaluate(th, out, nullptr);
    EXPECT_EQ(out[0], 1.0);
    for (int k = 1; k <= 6; ++k) {
      EXPECT_NEAR(out[2 * k - 1], std::cos(k * th * kPi / 180), 1e-12);
      EXPECT_NEAR(out[2 * k], std::sin(k * th * kPi / 180), 1e-12);
    }
    const double v = std::uniform_real_distribution<double>(-200.0, 1800.0)(rng);
    cheb.Evaluate(v, out, nullptr);
    const double sv = 2 * (v + 200.0) / 2000.0 - 1;
    for (int k = 0; k < 9; ++k) EXPECT_NEAR(out[k], std::cos(k * std::acos(std::clamp(sv, -1.0, 1.0))), 1e-11);
    pw.Evaluate(v, out, nullptr);
    EXPECT_EQ(out[0], 1.0);
    EXPECT_NEAR(out[1], std::pow(v / 250.0, 2), 1e-12 * std::pow(v / 250.0, 2));
    EXPECT_NEAR(out[2], std::pow(v / 250.0, 5), 1e-12 * std::abs(std::pow(v / 250.0, 5)));
  }
  // cos(n (th - phase)): at N = 2 n equally spaced directions from the phase
  // it alternates +1, -1; between them it is 0.
  const Basis cs = Basis::Cosine(3, -180.0);
  for (int k = 0; k < 12; ++k) {
    double c[1];
    cs.Evaluate(-180.0 + 30.0 * k, c, nullptr);
    EXPECT_NEAR(c[0], k % 2 == 1 ? 0.0 : (k / 2) % 2 == 0 ? 1.0 : -1.0, 1e-12) << k;
  }
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const double th = std::uniform_real_distribution<double>(-1000.0, 1000.0)(rng);
    double c[1];
    Basis::Cosine(2, 25.0).Evaluate(th, c, nullptr);
    EXPECT_NEAR(c[0], std::cos(2 * (th - 25.0) * kPi / 180), 1e-12);
    // Harmonics: each function its own cosine; phase 90 / n is sin n theta.
    double hv[3];
    Basis::Harmonics({{1, 90.0}, {2, 0.0}, {3, 30.0}}).Evaluate(th, hv, nullptr);
    EXPECT_NEAR(hv[0], std::sin(th * kPi / 180), 1e-12);
    EXPECT_NEAR(hv[1], std::cos(2 * th * kPi / 180), 1e-12);
    EXPECT_NEAR(hv[2], std::sin(3 * th * kPi / 180), 1e-12);
  }
  const Basis hs = Basis::Harmonics({{2, 0.0}, {3, -120.0}});
  EXPECT_EQ(hs.size(), 2);
  EXPECT_EQ(hs.order(), 3);
  EXPECT_EQ(hs.params(), (std::vector<double>{2.0, 0.0, 3.0, -120.0}));
  const Basis ind = Basis::Indicator({-1.0, 0.0, 2.0});
  double out[kMaxBasisSize], d[kMaxBasisSize];
  ind.Evaluate(1.6, out, d);
  EXPECT_EQ(out[0] + out[1], 0.0);
  EXPECT_EQ(out[2], 1.0);
  EXPECT_EQ(d[2], 0.0);
  ind.Evaluate(-0.8, out, d);
  EXPECT_EQ(out[0], 1.0);
  ind.Evaluate(5.0, out, d);
  EXPECT_EQ(out[0] + out[1] + out[2], 0.0);
}

TEST(Basis, QuadraticExpansionIsExact) {
  const std::vector<Basis> quad = {Basis::Power({0, 1, 2}, 1800.0), Basis::Power({2}, 3.0), Basis::Chebyshev(3, -50.0, 2950.0),
                                   Basis::Lagrange({0.0, 1500.0, 3000.0}), Basis::Lagrange({100.0, 2000.0}),
                                   Basis::Lagrange({7.0}), Basis::CubicSpline({0.0, 3000.0})};
  std::mt19937_64 rng(libfit::test::Seed() + 6);
  for (const Basis& b : quad) {
    ASSERT_TRUE(b.IsQuadraticPolynomial()) << ToString(b.kind());
    double c[3 * kMaxBasisSize];
    ASSERT_TRUE(b.QuadraticCoefficients(c));
    for (int s = 0; s < 200; ++s) {
      const double v = std::uniform_real_distribution<double>(-1000.0, 4000.0)(rng);
      double out[kMaxBasisSize];
      b.Evaluate(v, out, nullptr);
      for (int k = 0; k < b.size(); ++k) {
        const double p = c[3 * k] + c[3 * k + 1] * v + c[3 * k + 2] * v * v;
        EXPECT_NEAR(p, out[k], 1e-12 * std::max(1.0, std::abs(out[k]))) << ToString(b.kind());
      }
    }
  }
  for (const Basis& b : {Basis::Power({3}, 1.0), Basis::Chebyshev(4, 0.0, 1.0), Basis::Lagrange({0.0, 1.0, 2.0, 3.0}),
                         Basis::CubicSpline({0.0, 1.0, 2.0}), Basis::PaperSextic(), Basis::Fourier(1),
                         Basis::Indicator({1.0})}) {
    EXPECT_FALSE(b.IsQuadraticPolynomial()) << ToString(b.kind());
    double c[3 * kMaxBasisSize];
    EXPECT_FALSE(b.QuadraticCoefficients(c));
  }
}

// The paper's model (Eq. 5-8) as a general Model: node values, C1 across the
// wrap for any real theta, derivatives vs finite differences, an independent
// second implementation of Eq. 5/8 written out in this file, the design row,
// and forward(inverse(z)) == z over the envelope (Eq. 9-17).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "libfit/model/paper.hpp"
#include "sweep.hpp"

using namespace libfit::model;

namespace {

constexpr double kPi = std::numbers::pi;

Deltas RandomDeltas(std::mt19937_64& rng, double mm = 30.0) {
  std::uniform_real_distribution<double> U(-mm, mm);
  Deltas d;
  for (auto& row : d)
    for (double& x : row) x = U(rng);
  return d;
}

// Second implementation, Eq. 5-8 written out: f_i(theta) with the closed-form
// a_k (Eq. 17's a2..a7, a1 with the deltas in the text's order), theta wrapped
// here with fmod, p, q, r from Eq. 8, dz from Eq. 5.
double DirectEq5(const Deltas& dl, double xm, double zm, double z, double x, double theta_deg) {
  double t = std::fmod(theta_deg, 360.0);
  if (t >= 180.0) t -= 360.0;
  if (t < -180.0) t += 360.0;
  const double th = t * kPi / 180.0;
  double f[3];
  for (int i = 0; i < 3; ++i) {
    const double d1 = dl[i][0], d2 = dl[i][1], d3 = dl[i][2], d4 = dl[i][3];
    const double a1 = 4 * (8 * d1 - 9 * d2 + 8 * d3 - 7 * d4) / (9 * std::pow(kPi, 6));
    const double a2 = 16 * (d3 - d1) / (9 * std::pow(kPi, 5));
    const double a3 = (47 * d4 - 64 * d3 + 81 * d2 - 64 * d1) / (9 * std::pow(kPi, 4));
    const double a4 = 32 * (d1 - d3) / (9 * std::pow(kPi, 3));
    const double a5 = 2 * (-5 * d4 + 16 * d3 - 27 * d2 + 16 * d1) / (9 * std::pow(kPi, 2));
    const double a6 = 16 * (d3 - d1) / (9 * kPi);
    const double a7 = d2;
    f[i] = a1 * std::pow(th, 6) + a2 * std::pow(th, 5) + a3 * std::pow(th, 4) + a4 * std::pow(th, 3) +
           a5 * th * th + a6 * th + a7;
  }
  const double p = (2 * f[0] - 4 * f[1] + 2 * f[2]) / (zm * zm);
  const double q = (-3 * f[0] + 4 * f[1] - f[2]) / zm;
  const double r = f[0];
  return (x / xm) * (x / xm) * (p * z * z + q * z + r);
}

}  // namespace

TEST(Paper, LayoutAndRoundTrip) {
  std::mt19937_64 rng(libfit::test::Seed() + 20);
  const Deltas d = RandomDeltas(rng);
  const Model m = PaperModel(2400.0, 3600.0, d);
  ASSERT_EQ(m.num_coefficients(), 12);
  ASSERT_EQ(m.blocks().size(), 1u);
  EXPECT_TRUE(m.QuadraticInZ());
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) EXPECT_EQ(m.coefficients()[4 * i + j], d[i][j]);
  EXPECT_EQ(PaperDeltas(m), d);
  EXPECT_THROW(PaperDeltas(Model()), std::invalid_argument);
  EXPECT_THROW(PaperModel(0.0, 1.0, d), std::invalid_argument);
  EXPECT_THROW(PaperModel(1.0, NAN, d), std::invalid_argument);
}

TEST(Paper, NodeValuesForAnyTurn) {
  std::mt19937_64 rng(libfit::test::Seed() + 21);
  const double xm = 2400.0, zm = 3600.0, zn[3] = {0.0, zm / 2, zm};
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const Deltas d = RandomDeltas(rng);
    const Model m = PaperModel(xm, zm, d);
    const int turn = std::uniform_int_distribution<int>(-5, 5)(rng);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) {
        const double in[3] = {zn[i], xm, kPaperThetaNodesDeg[j] + 360.0 * turn};
        EXPECT_NEAR(m.Evaluate(in), d[i][j], 1e-12 * 30.0) << i << "," << j;
      }
    // at -180 deg too (the same node as 180)
    const double in[3] = {zn[1], xm, -180.0 + 360.0 * turn};
    EXPECT_NEAR(m.Evaluate(in), d[1][3], 1e-12 * 30.0);
  }
}

TEST(Paper, SexticIsC1AcrossPi) {
  std::mt19937_64 rng(libfit::test::Seed() + 22);
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const Deltas d = RandomDeltas(rng);
    for (int i = 0; i < 3; ++i) {
      const SexticCoeffs a = PaperSexticCoefficients(d[i]);
      double dm = 0.0, dp = 0.0;
      const double fm = EvaluateSextic(a, -kPi, &dm), fp = EvaluateSextic(a, kPi, &dp);
      EXPECT_NEAR(fm, fp, 1e-12 * 30.0);
      EXPECT_NEAR(dm * kPi, dp * kPi, 1e-12 * 30.0);
    }
    // The model across theta = 180 (2k+1): value and slope from both sides
    // extrapolated to the wrap agree.
    const Model m = PaperModel(2000.0, 3000.0, d);
    const double z = std::uniform_real_distribution<double>(0.0, 3000.0)(rng);
    const double x = std::uniform_real_distribution<double>(0.0, 2000.0)(rng);
    const double wrap = 180.0 + 360.0 * std::uniform_int_distribution<int>(-4, 3)(rng);
    const double e = 1e-5;
    double Jl[3], Jr[3], Jl2[3], Jr2[3];
    const double l[3] = {z, x, wrap - e}, r[3] = {z, x, wrap + e}, l2[3] = {z, x, wrap - 2 * e}, r2[3] = {z, x, wrap + 2 * e};
    const double vl = m.Evaluate(l, Jl), vr = m.Evaluate(r, Jr), vl2 = m.Evaluate(l2, Jl2), vr2 = m.Evaluate(r2, Jr2);
    EXPECT_NEAR(2 * (vl - vr) - (vl2 - vr2), 0.0, 1e-9);                            // value jump -> 0
    EXPECT_NEAR(2 * (Jl[2] - Jr[2]) - (Jl2[2] - Jr2[2]), 0.0, 1e-11);               // slope jump -> 0 (mm/deg)
  }
}

TEST(Paper, EqualsEq5And8WrittenOut) {
  std::mt19937_64 rng(libfit::test::Seed() + 23);
  double worst = 0.0;
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const Deltas d = RandomDeltas(rng);
    const double xm = std::uniform_real_distribution<double>(1000.0, 4000.0)(rng);
    const double zm = std::uniform_real_distribution<double>(1000.0, 4000.0)(rng);
    const Model m = PaperModel(xm, zm, d);
    const double in[3] = {std::uniform_real_distribution<double>(0.0, zm)(rng),
                          std::uniform_real_distribution<double>(0.0, xm)(rng),
                          std::uniform_real_distribution<double>(-1000.0, 1000.0)(rng)};
    const double ref = DirectEq5(d, xm, zm, in[0], in[1], in[2]);
    worst = std::max(worst, std::abs(m.Evaluate(in) - ref) / 30.0);
  }
  EXPECT_LT(worst, 1e-12);
}

TEST(Paper, DerivativesMatchFiniteDifferences) {
  std::mt19937_64 rng(libfit::test::Seed() + 24);
  double worst = 0.0;
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    const Deltas d = RandomDeltas(rng);
    const double xm = 2500.0, zm = 3000.0;
    const Model m = PaperModel(xm, zm, d);
    double in[3] = {std::uniform_real_distribution<double>(0.0, zm)(rng),
                    std::uniform_real_distribution<double>(0.0, xm)(rng),
                    std::uniform_real_distribution<double>(-720.0, 720.0)(rng)};
    double J[3];
    m.Evaluate(in, J);
    const double h[3] = {1e-3, 1e-3, 1e-4}, scale[3] = {30.0 / zm, 30.0 / xm, 30.0 / 90.0};
    for (int k = 0; k < 3; ++k) {
      // the independent implementation supplies the finite differences
      double a[3] = {in[0], in[1], in[2]}, b[3] = {in[0], in[1], in[2]};
      a[k] += h[k];
      b[k] -= h[k];
      const double fd = (DirectEq5(d, xm, zm, a[0], a[1], a[2]) - DirectEq5(d, xm, zm, b[0], b[1], b[2])) / (2 * h[k]);
      worst = std::max(worst, std::abs(fd - J[k]) / scale[k]);
    }
  }
  EXPECT_LT(worst, 1e-7);
}

TEST(Paper, DesignRowIsTheCardinalProduct) {
  std::mt19937_64 rng(libfit::test::Seed() + 25);
  const double xm = 2000.0, zm = 3000.0;
  const Model m = PaperModel(xm, zm, RandomDeltas(rng));
  for (int s = 0; s < 100; ++s) {
    const double in[3] = {std::uniform_real_distribution<double>(0.0, zm)(rng),
                          std::uniform_real_distribution<double>(0.0, xm)(rng),
                          std::uniform_real_distribution<double>(-400.0, 400.0)(rng)};
    double row[12];
    m.DesignRow(in, row);
    // row[4 i + j] = dz for delta = e_ij (checked through the written-out Eq. 5)
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) {
        Deltas e{};
        e[i][j] = 1.0;
        EXPECT_NEAR(row[4 * i + j], DirectEq5(e, xm, zm, in[0], in[1], in[2]), 1e-13);
      }
  }
}

TEST(Paper, ForwardInvertsInverseOverTheEnvelope) {
  std::mt19937_64 rng(libfit::test::Seed() + 26);
  const double xm = 2600.0, zm = 3600.0;
  double worst = 0.0, worst_paper = 0.0, worst_paper_small_a = 0.0;
  int paper_a0 = 0;
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    Deltas d = RandomDeltas(rng, 40.0);
    // every 4th case: p(theta) = 0 exactly (delta_2j the mean of delta_1j, delta_3j) -> A = 0
    if (s % 4 == 0)
      for (int j = 0; j < 4; ++j) d[1][j] = 0.5 * (d[0][j] + d[2][j]);
    const Model m = PaperModel(xm, zm, d);
    const double z_r = std::uniform_real_distribution<double>(0.0, zm)(rng);
    const double x = std::uniform_real_distribution<double>(0.0, xm)(rng);
    const double th = std::uniform_real_distribution<double>(-1080.0, 1080.0)(rng);
    double in[3] = {z_r, x, th};
    in[0] = z_r + m.Evaluate(in);  // Eq. 9
    const ForwardResult r = m.Forward(in);
    ASSERT_EQ(r.status, ForwardStatus::kOk);
    EXPECT_EQ(r.iterations, 1);
    worst = std::max(worst, std::abs(r.z_r_mm - z_r));
    // The paper's Eq. 17 root (-B + sqrt(Det)) / 2A for comparison; its A ~ 0
    // branch is needed exactly where the stable root needs none.
    double f[3];  // (x/xm)^2 f_i(theta) = dz at z = z_i
    for (int i = 0; i < 3; ++i) {
      const double zi[3] = {0.5 * zm * i, x, th};
      f[i] = m.Evaluate(zi);
    }
    const double A = (2 * f[0] - 4 * f[1] + 2 * f[2]) / (zm * zm), B = 1 + (-3 * f[0] + 4 * f[1] - f[2]) / zm,
                 C = f[0] - in[0];
    if (A == 0.0) {
      ++paper_a0;
    } else {
      const double zp = (-B + std::sqrt(B * B - 4 * A * C)) / (2 * A);
      double& w = s % 4 == 0 ? worst_paper_small_a : worst_paper;
      w = std::max(w, std::abs(zp - z_r));
    }
  }
  EXPECT_LT(worst, 1e-9);
  std::printf("[ forward  ] paper model: max |z - forward(inverse(z))| = %.3g mm (stable root); "
              "Eq. 17's (-B+sqrt(Det))/2A: %.3g mm generic, %.3g mm where p = 0 up to rounding, "
              "%d cases A == 0 (needs Eq. 16)\n",
              worst, worst_paper, worst_paper_small_a, paper_a0);
}

TEST(Paper, ForwardReportsNonInvertibleDeltas) {
  // Absurd deltas: dz decreases faster than z rises (dz'/dz_r < 0) -> reported.
  Deltas d{};
  for (int j = 0; j < 4; ++j) {
    d[0][j] = 0.0;
    d[1][j] = -3000.0;
    d[2][j] = -6000.0;
  }
  const Model m = PaperModel(1000.0, 3000.0, d);  // dz = -2 z at x = xm
  const double in[3] = {500.0, 1000.0, 10.0};
  EXPECT_EQ(m.Forward(in).status, ForwardStatus::kNotInvertible);
}

// Compiled (monomial tensor, nested Horner) vs generic (tensor product of
// 1-D bases) evaluation: value, Jacobian and Forward on random polynomial
// models and the paper model, incl. theta near +-180 deg where wrapping
// happens; and that mutation through coefficients() falls back to the
// generic path until Compile(); non-polynomial factors as dot axes.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "libfit/model/model.hpp"
#include "libfit/model/paper.hpp"
#include "sweep.hpp"

using namespace libfit::model;

namespace {

constexpr double kXm = 2500.0, kZm = 3000.0;
constexpr double kRelTol = 1e-12;

// Polynomial bases only (all compile); z factors quadratic when asked.
Basis PolyBasis(int slot, bool z_quadratic, std::mt19937_64& rng) {
  auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  if (slot == kSlotTheta) return Basis::PaperSextic();
  const double top = slot == kSlotX ? kXm : slot == kSlotZ ? kZm : 100.0;
  if (slot == kSlotZ && z_quadratic) {
    switch (pick(4)) {
      case 0: return Basis::Lagrange({0.0, 0.5 * top, top});
      case 1: return Basis::Chebyshev(1 + pick(3), 0.0, top);
      case 2: return Basis::CubicSpline({0.1 * top, top});
      default: return Basis::Power({0, 1, 2}, top);
    }
  }
  switch (pick(5)) {
    case 0: return Basis::Power({1, 2, 3}, top);
    case 1: return Basis::Chebyshev(2 + pick(7), 0.0, top);  // up to T_7 (T_6, T_7 stay generic)
    case 2: return Basis::Lagrange({0.0, 0.3 * top, 0.7 * top, top});
    case 3: return Basis::Power({0, 4}, top);
    default: return Basis::Power({2}, top);
  }
}

// Non-polynomial factors (one per block) compile as a "dot" axis: their
// basis values are contracted directly. Random blocks mixing them with
// polynomial factors, both fixed-shape (<= 2 contraction axes) and generic
// (3-4) kernels, against the generic path; Forward too (dot axis off z).
Basis NonPolyBasis(int slot, std::mt19937_64& rng) {
  auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  if (slot == kSlotTheta) {
    switch (pick(3)) {
      case 0: return Basis::Fourier(1 + pick(3));
      case 1: return Basis::PeriodicSpline(4 + pick(5));
      default: return Basis::PaperSextic();  // polynomial: the block may have no dot axis
    }
  }
  const double top = slot == kSlotX ? kXm : slot == kSlotZ ? kZm : 100.0;
  if (slot == 3 && pick(2) == 0) return Basis::Indicator({0.0, 25.0, 50.0, 75.0});
  return Basis::CubicSpline({0.0, 0.25 * top, 0.6 * top, top});
}

// Random blocks of 1-4 factors over z, x, theta, T_mm; mixed: one factor per
// block may be non-polynomial (never a quadratic z factor).
Model RandomPolyModel(std::mt19937_64& rng, bool z_quadratic, bool mixed = false) {
  Model m;
  m.AddVariable("T_mm");
  const int nblocks = std::uniform_int_distribution<int>(1, 3)(rng);
  for (int b = 0; b < nblocks; ++b) {
    Block blk;
    blk.name = std::to_string(b);
    blk.name.insert(blk.name.begin(), 'b');  // not "b" + ...: GCC 12 -Wrestrict false positive
    const int nf = std::uniform_int_distribution<int>(1, 4)(rng);
    std::vector<int> slots = {0, 1, 2, 3};
    std::shuffle(slots.begin(), slots.end(), rng);
    const int dot = mixed ? std::uniform_int_distribution<int>(0, nf - 1)(rng) : -1;
    for (int f = 0; f < nf; ++f) {
      const bool z_poly = slots[f] == kSlotZ && z_quadratic;
      blk.factors.push_back(
          {slots[f], f == dot && !z_poly ? NonPolyBasis(slots[f], rng) : PolyBasis(slots[f], z_quadratic, rng)});
    }
    m.AddBlock(std::move(blk));
  }
  std::normal_distribution<double> N(0.0, 1.0);
  for (double& c : m.coefficients()) c = 0.01 * N(rng);
  return m;
}

// Term-wise absolute scales sum_t |c_t prod_f B_f| and, per slot, the same
// with slot's factor differentiated: the rounding scale of either path
// (for the paper sextics B_f is the sum of its absolute monomial terms).
void Scales(const Model& m, const double* in, double* s_val, double* s_J) {
  *s_val = 0.0;
  for (int k = 0; k < m.num_variables(); ++k) s_J[k] = 0.0;
  for (const Block& b : m.blocks()) {
    const int nf = static_cast<int>(b.factors.size());
    std::vector<std::vector<double>> v(nf), d(nf);
    for (int f = 0; f < nf; ++f) {
      v[f].resize(b.factors[f].basis.size());
      d[f].resize(b.factors[f].basis.size());
      b.factors[f].basis.Evaluate(in[b.factors[f].variable], v[f].data(), d[f].data());
      if (b.factors[f].basis.kind() == BasisKind::kPaperSextic) {
        // Rounding scale of a polynomial: its absolute terms, sum |a_k| |th|^(6-k)
        // (the cardinal sextics cancel ~20x at th = +-pi).
        const double th = std::abs(WrapDeg(in[b.factors[f].variable])) * 3.141592653589793 / 180.0;
        for (int j = 0; j < 4; ++j) {
          std::array<double, 4> e{};
          e[j] = 1.0;
          const SexticCoeffs a = PaperSexticCoefficients(e);
          double sv = 0.0, sd = 0.0;
          for (int k = 0; k < 7; ++k) {
            sv += std::abs(a[k]) * std::pow(th, 6 - k);
            if (k < 6) sd += (6 - k) * std::abs(a[k]) * std::pow(th, 5 - k) * 3.141592653589793 / 180.0;
          }
          v[f][j] = sv;
          d[f][j] = sd;
        }
      }
    }
    std::vector<int> idx(nf, 0);
    for (int t = 0; t < b.size; ++t) {
      const double c = std::abs(m.coefficients()[b.offset + t]);
      double p = c;
      for (int f = 0; f < nf; ++f) p *= std::abs(v[f][idx[f]]);
      *s_val += p;
      for (int g = 0; g < nf; ++g) {
        double q = c;
        for (int f = 0; f < nf; ++f) q *= std::abs(f == g ? d[f][idx[f]] : v[f][idx[f]]);
        s_J[b.factors[g].variable] += q;
      }
      for (int f = nf - 1; f >= 0; --f) {
        if (++idx[f] < b.factors[f].basis.size()) break;
        idx[f] = 0;
      }
    }
  }
}

// Compares compiled Evaluate with EvaluateGeneric at in; returns the worst relative error.
double CompareAt(const Model& m, const double* in) {
  double J[kMaxVariables], Jg[kMaxVariables], sJ[kMaxVariables], s = 0.0;
  const double v = m.Evaluate(in, J), vg = m.EvaluateGeneric(in, Jg);
  const double v0 = m.Evaluate(in);  // value-only path
  Scales(m, in, &s, sJ);
  // Where every dB/dv vanishes (the sextics at theta = +-180 deg, f' = 0 by
  // Eq. 6-7) both paths round to eps times the derivative's own scale:
  // floor the Jacobian scale by Markov's inequality, |p'| <= n^2 / h max|p|
  // on an interval of half-width h (degree n <= 7 here, theta: 6 over 180 deg).
  const double length[4] = {0.5 * kZm / 49.0, 0.5 * kXm / 49.0, 180.0 / 36.0, 50.0 / 49.0};
  for (int k = 0; k < m.num_variables() && k < 4; ++k) sJ[k] += s / length[k];
  double worst = std::max(std::abs(v - vg), std::abs(v0 - vg)) / (s + 1e-300);
  for (int k = 0; k < m.num_variables(); ++k) {
    const double e = std::abs(J[k] - Jg[k]) / (sJ[k] + 1e-300);
    if (!(e <= worst)) worst = std::isfinite(e) ? std::max(worst, e) : e;  // NaN propagates
  }
  return worst;
}

// |z_r(compiled) - z_r(generic)| as a backward error: times the slope
// dz'/dz_r = 1 + d(dz)/dz at the root (the root's condition), relative to z'.
double ForwardError(const Model& m, const double* in, const ForwardResult& a, const ForwardResult& b) {
  double x[kMaxVariables], J[kMaxVariables];
  for (int k = 0; k < m.num_variables(); ++k) x[k] = in[k];
  x[kSlotZ] = b.z_r_mm;
  m.EvaluateGeneric(x, J);
  return std::abs(a.z_r_mm - b.z_r_mm) * std::abs(1.0 + J[kSlotZ]) / (1.0 + std::abs(in[kSlotZ]));
}

void Draw(std::mt19937_64& rng, double* in) {
  in[kSlotZ] = std::uniform_real_distribution<double>(0.0, kZm)(rng);
  in[kSlotX] = std::uniform_real_distribution<double>(0.0, kXm)(rng);
  in[kSlotTheta] = std::uniform_real_distribution<double>(-720.0, 720.0)(rng);
  in[3] = std::uniform_real_distribution<double>(0.0, 100.0)(rng);
}

}  // namespace

TEST(Compiled, RandomPolynomialModelsMatchGeneric) {
  std::mt19937_64 rng(libfit::test::Seed());
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  double worst = 0.0;
  for (int i = 0; i < models; ++i) {
    Model m = RandomPolyModel(rng, i % 2 == 0);
    ASSERT_FALSE(m.IsCompiled());  // coefficients() was written
    m.Compile();
    ASSERT_TRUE(m.IsCompiled());
    for (int s = 0; s < 20; ++s) {
      double in[4];
      Draw(rng, in);
      worst = std::max(worst, CompareAt(m, in));
    }
  }
  EXPECT_LT(worst, kRelTol);
}

TEST(Compiled, ActuallyDiffersFromGenericPathInRounding) {
  // Guards against the test comparing the generic path with itself: on the
  // paper model the two paths give bitwise different results somewhere.
  Model m = PaperModel(kXm, kZm, {{{1, 2, 3, 4}, {5, 6, 7, 8}, {9, 10, 11, 12.5}}});
  m.Compile();
  std::mt19937_64 rng(7);
  int differ = 0;
  for (int s = 0; s < 200; ++s) {
    double in[4];
    Draw(rng, in);
    differ += m.Evaluate(in) != m.EvaluateGeneric(in) ? 1 : 0;
  }
  EXPECT_GT(differ, 0);
}

TEST(Compiled, PaperModelNearWrapAndForward) {
  std::mt19937_64 rng(libfit::test::Seed() + 1);
  std::normal_distribution<double> N(0.0, 5.0);
  const int n = std::max(1, libfit::test::Sweeps() / 10);
  double worst = 0.0, worst_fwd = 0.0;
  for (int i = 0; i < n; ++i) {
    Deltas d;
    for (auto& r : d)
      for (double& x : r) x = N(rng);
    Model m = PaperModel(kXm, kZm, d);
    m.Compile();
    ASSERT_TRUE(m.IsCompiled());
    const double near[] = {-180.0, 180.0, std::nextafter(180.0, 0.0), std::nextafter(-180.0, 0.0),
                           -180.0 + 1e-9, 180.0 - 1e-9, 540.0, -540.0 + 1e-7};
    for (double th : near) {
      double in[3] = {std::uniform_real_distribution<double>(0.0, kZm)(rng),
                      std::uniform_real_distribution<double>(0.0, kXm)(rng), th};
      worst = std::max(worst, CompareAt(m, in));
      const double zr = in[kSlotZ];
      in[kSlotZ] = zr + m.EvaluateGeneric(in);
      const ForwardResult a = m.Forward(in), b = m.ForwardGeneric(in);
      if (a.status == ForwardStatus::kOk || b.status == ForwardStatus::kOk) {
        ASSERT_EQ(a.status, b.status);
        worst_fwd = std::max(worst_fwd, ForwardError(m, in, a, b));
      }
    }
  }
  EXPECT_LT(worst, kRelTol);
  EXPECT_LT(worst_fwd, kRelTol);
}

TEST(Compiled, ForwardMatchesGenericOnRandomQuadraticModels) {
  std::mt19937_64 rng(libfit::test::Seed() + 2);
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  double worst = 0.0;
  int ok = 0;
  for (int i = 0; i < models; ++i) {
    Model m = RandomPolyModel(rng, true);
    ASSERT_TRUE(m.QuadraticInZ());
    m.Compile();
    for (int s = 0; s < 20; ++s) {
      double in[4];
      Draw(rng, in);
      in[kSlotZ] += m.EvaluateGeneric(in);
      const ForwardResult a = m.Forward(in), b = m.ForwardGeneric(in);
      ASSERT_EQ(a.status, b.status);
      if (b.status != ForwardStatus::kOk) continue;
      ++ok;
      worst = std::max(worst, ForwardError(m, in, a, b));
    }
  }
  EXPECT_GT(ok, 0);
  EXPECT_LT(worst, kRelTol);
}

TEST(Compiled, MutationFallsBackUntilCompile) {
  Model m = PaperModel(kXm, kZm, {{{1, 2, 3, 4}, {5, 6, 7, 8}, {9, 10, 11, 12}}});
  m.Compile();
  const double in[3] = {1000.0, 2000.0, 45.0};
  const double before = m.Evaluate(in);
  std::vector<double>& c = m.coefficients();
  EXPECT_FALSE(m.IsCompiled());
  for (double& x : c) x *= 2.0;
  EXPECT_EQ(m.Evaluate(in), m.EvaluateGeneric(in));  // generic until recompiled
  EXPECT_NEAR(m.Evaluate(in), 2.0 * before, 1e-12 * std::abs(before));
  m.Compile();
  EXPECT_NEAR(m.Evaluate(in), 2.0 * before, 1e-12 * std::abs(before));
  // Copies compile themselves; the source stays as it was. (c, taken before
  // Compile(), must not be written any more: take the reference again.)
  m.coefficients()[0] += 1.0;
  const Model copy = m;
  EXPECT_TRUE(copy.IsCompiled());
  EXPECT_FALSE(m.IsCompiled());
  EXPECT_NEAR(copy.Evaluate(in), m.EvaluateGeneric(in), 1e-12 * std::abs(before));
  Model moved = std::move(m);
  EXPECT_TRUE(moved.IsCompiled());
  EXPECT_NEAR(moved.Evaluate(in), copy.EvaluateGeneric(in), 1e-12 * std::abs(before));
}

TEST(Compiled, DotAxisModelsMatchGeneric) {
  std::mt19937_64 rng(libfit::test::Seed() + 3);
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  double worst = 0.0, worst_fwd = 0.0;
  int fwd_ok = 0;
  for (int i = 0; i < models; ++i) {
    const bool zq = i % 2 == 0;
    Model m = RandomPolyModel(rng, zq, true);
    m.Compile();
    ASSERT_TRUE(m.IsCompiled());
    for (int s = 0; s < 20; ++s) {
      double in[4];
      Draw(rng, in);
      if (s % 5 == 0) in[3] = 25.0 * std::uniform_int_distribution<int>(0, 3)(rng);  // on an indicator level
      worst = std::max(worst, CompareAt(m, in));
      if (!m.QuadraticInZ()) continue;
      in[kSlotZ] += m.EvaluateGeneric(in);
      const ForwardResult a = m.Forward(in), b = m.ForwardGeneric(in);
      ASSERT_EQ(a.status, b.status);
      if (b.status != ForwardStatus::kOk) continue;
      ++fwd_ok;
      worst_fwd = std::max(worst_fwd, ForwardError(m, in, a, b));
    }
  }
  EXPECT_GT(fwd_ok, 0);
  EXPECT_LT(worst, kRelTol);
  EXPECT_LT(worst_fwd, kRelTol);
}

TEST(Compiled, NonPolynomialBlocksCompileAndNonFinitePropagates) {
  Model m = PaperModel(kXm, kZm, {{{1, 2, 3, 4}, {5, 6, 7, 8}, {9, 10, 11, 12}}});
  Block f;
  f.name = "fourier";
  f.factors = {{kSlotX, Basis::Power({1}, kXm)}, {kSlotTheta, Basis::Fourier(2)}};
  const int bi = m.AddBlock(f);
  for (int k = 0; k < m.blocks()[bi].size; ++k) m.coefficients()[m.blocks()[bi].offset + k] = 0.1 * (k + 1);
  m.Compile();
  std::mt19937_64 rng(3);
  double worst = 0.0;
  for (int s = 0; s < 100; ++s) {
    double in[4];
    Draw(rng, in);
    worst = std::max(worst, CompareAt(m, in));
  }
  EXPECT_LT(worst, kRelTol);
  // The compiled (dot axis) path is the one taken: it rounds differently.
  int differ = 0;
  for (int s = 0; s < 200; ++s) {
    double in4[4];
    Draw(rng, in4);
    differ += m.Evaluate(in4) != m.EvaluateGeneric(in4) ? 1 : 0;
  }
  EXPECT_GT(differ, 0);
  double in[3] = {1.0, std::nan(""), 0.0}, J[3];
  EXPECT_TRUE(std::isnan(m.Evaluate(in, J)));
  EXPECT_TRUE(std::isnan(J[0]));
  EXPECT_EQ(m.Forward(in).status, ForwardStatus::kNonFinite);
}

// General model: analytic Jacobian vs finite differences, design row vs
// Evaluate, compensable subset, forward kinematics (closed form and safeguarded
// Newton) with forward(inverse(z)) == z, non-invertible and non-finite cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "libfit/model/invertibility.hpp"
#include "libfit/model/model.hpp"
#include "libfit/model/paper.hpp"
#include "sweep.hpp"

using namespace libfit::model;

namespace {

constexpr double kXm = 2500.0, kZm = 3000.0;

struct Env {  // envelope of the random inputs
  std::vector<double> lo, hi;
  std::vector<bool> integer;  // categorical slot
};

Basis RandomBasis(int slot, bool z_quadratic_only, std::mt19937_64& rng) {
  auto pick = [&](int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng); };
  if (slot == kSlotTheta) {
    switch (pick(3)) {
      case 0: return Basis::PaperSextic();
      case 1: return Basis::PeriodicSpline(3 + pick(10));
      default: return Basis::Fourier(pick(4));
    }
  }
  if (slot == 4) return Basis::Indicator({0.0, 1.0, 2.0});  // arm id
  const double top = slot == kSlotX ? kXm : slot == kSlotZ ? kZm : 100.0;
  if (slot == kSlotZ && z_quadratic_only) {
    switch (pick(3)) {
      case 0: return Basis::Lagrange({0.0, 0.5 * top, top});
      case 1: return Basis::Chebyshev(1 + pick(3), 0.0, top);
      default: return Basis::Power({0, 1, 2}, top);
    }
  }
  switch (pick(5)) {
    case 0: return Basis::Power({1, 2, 3}, top);
    case 1: return Basis::Chebyshev(2 + pick(5), 0.0, top);
    case 2: return Basis::Lagrange({0.0, 0.3 * top, 0.7 * top, top});
    case 3: return Basis::CubicSpline({0.0, 0.25 * top, 0.6 * top, top});
    default: return Basis::Power({2}, top);
  }
}

// Random model over slots z, x, theta, T_mm (3), arm (4), with |dz| and |d dz/dz|
// scaled small enough for invertibility over the envelope (as real sag is).
Model RandomModel(std::mt19937_64& rng, bool z_quadratic_only, Env* env) {
  Model m;
  m.AddVariable("T_mm");
  m.AddVariable("arm");
  const int nblocks = std::uniform_int_distribution<int>(1, 3)(rng);
  for (int b = 0; b < nblocks; ++b) {
    Block blk;
    blk.name = std::to_string(b);
    blk.name.insert(blk.name.begin(), 'b');  // not "b" + ...: GCC 12 -Wrestrict false positive
    blk.compensable = b != 1;
    const int nf = std::uniform_int_distribution<int>(1, 3)(rng);
    std::vector<int> slots = {0, 1, 2, 3, 4};
    std::shuffle(slots.begin(), slots.end(), rng);
    for (int f = 0; f < nf; ++f) blk.factors.push_back({slots[f], RandomBasis(slots[f], z_quadratic_only, rng)});
    m.AddBlock(std::move(blk));
  }
  std::normal_distribution<double> N(0.0, 1.0);
  for (double& c : m.coefficients()) c = N(rng);
  env->lo = {0.0, 0.0, -720.0, 0.0, 0.0};
  env->hi = {kZm, kXm, 720.0, 100.0, 2.0};
  env->integer = {false, false, false, false, true};
  // scale: max |dz| <= 40 mm and max |d dz/dz| <= 0.4 over samples of the envelope
  double max_dz = 1e-300, max_jz = 1e-300;
  for (int s = 0; s < 400; ++s) {
    double in[5], J[5];
    for (int k = 0; k < 5; ++k) {
      in[k] = std::uniform_real_distribution<double>(env->lo[k], env->hi[k])(rng);
      if (env->integer[k]) in[k] = std::round(in[k]);
    }
    max_dz = std::max(max_dz, std::abs(m.Evaluate(in, J)));
    max_jz = std::max(max_jz, std::abs(J[kSlotZ]));
  }
  const double scale = std::min(40.0 / max_dz, 0.4 / max_jz);
  for (double& c : m.coefficients()) c *= scale;
  return m;
}

void Draw(const Env& env, std::mt19937_64& rng, double* in) {
  for (size_t k = 0; k < env.lo.size(); ++k) {
    in[k] = std::uniform_real_distribution<double>(env.lo[k], env.hi[k])(rng);
    if (env.integer[k]) in[k] = std::round(in[k]);
  }
}

}  // namespace

TEST(Model, ConstructionAndValidation) {
  Model m;
  EXPECT_EQ(m.num_variables(), 3);
  EXPECT_EQ(m.FindVariable("theta_deg"), kSlotTheta);
  EXPECT_EQ(m.FindVariable("payload_kg"), -1);
  EXPECT_EQ(m.AddVariable("payload_kg"), 3);
  EXPECT_EQ(m.AddVariable("payload_kg"), 3);
  EXPECT_THROW(Model({"x_mm", "z_mm", "theta_deg"}), std::invalid_argument);
  EXPECT_THROW(Model({"z_mm", "x_mm"}), std::invalid_argument);
  EXPECT_THROW(m.AddBlock(Block{}), std::invalid_argument);
  Block bad;
  bad.factors.push_back({7, Basis::Power({1}, 1.0)});
  EXPECT_THROW(m.AddBlock(bad), std::invalid_argument);
  Block empty_basis;
  empty_basis.factors.push_back({0, Basis{}});
  EXPECT_THROW(m.AddBlock(empty_basis), std::invalid_argument);
  Block ok;
  ok.factors = {{kSlotX, Basis::Power({1, 2}, 10.0)}, {kSlotTheta, Basis::Fourier(2)}};
  EXPECT_EQ(m.AddBlock(ok), 0);
  Block ok2;
  ok2.factors = {{3, Basis::Chebyshev(3, 0.0, 50.0)}};
  EXPECT_EQ(m.AddBlock(ok2), 1);
  EXPECT_EQ(m.blocks()[0].offset, 0);
  EXPECT_EQ(m.blocks()[0].size, 10);
  EXPECT_EQ(m.blocks()[1].offset, 10);
  EXPECT_EQ(m.num_coefficients(), 13);
  for (double c : m.coefficients()) EXPECT_EQ(c, 0.0);
  EXPECT_TRUE(m.QuadraticInZ());
}

TEST(Model, JacobianMatchesCentralDifferences) {
  std::mt19937_64 rng(libfit::test::Seed() + 10);
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  double worst = 0.0;
  for (int s = 0; s < models; ++s) {
    Env env;
    const Model m = RandomModel(rng, false, &env);
    for (int p = 0; p < 20; ++p) {
      double in[5], J[5];
      Draw(env, rng, in);
      const double dz = m.Evaluate(in, J);
      ASSERT_TRUE(std::isfinite(dz));
      for (int k = 0; k < 4; ++k) {  // slot 4 is categorical (J = 0)
        const double h = k == kSlotTheta ? 1e-4 : 1e-3;
        double a[5], b[5];
        std::copy(in, in + 5, a);
        std::copy(in, in + 5, b);
        a[k] += h;
        b[k] -= h;
        const double fd = (m.Evaluate(a) - m.Evaluate(b)) / (2 * h);
        const double scale = std::max(std::abs(J[k]), 40.0 / (k == kSlotTheta ? 360.0 : env.hi[k]));
        worst = std::max(worst, std::abs(fd - J[k]) / scale);
      }
      EXPECT_EQ(J[4], 0.0);
    }
  }
  EXPECT_LT(worst, 1e-6);
}

TEST(Model, DesignRowReproducesEvaluateAndMasks) {
  std::mt19937_64 rng(libfit::test::Seed() + 11);
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  for (int s = 0; s < models; ++s) {
    Env env;
    const Model m = RandomModel(rng, false, &env);
    std::vector<double> row(m.num_coefficients());
    bool mask[8];
    for (size_t b = 0; b < m.blocks().size(); ++b) mask[b] = m.blocks()[b].compensable;
    for (int p = 0; p < 20; ++p) {
      double in[5];
      Draw(env, rng, in);
      const double dz = m.Evaluate(in);
      m.DesignRow(in, row.data());
      double dot = 0.0, mag = 0.0;
      for (int k = 0; k < m.num_coefficients(); ++k) {
        dot += row[k] * m.coefficients()[k];
        mag += std::abs(row[k] * m.coefficients()[k]);
      }
      EXPECT_NEAR(dot, dz, 1e-13 * std::max(1.0, mag));
      // compensable-only evaluation equals the masked design row
      m.DesignRow(in, row.data(), mask);
      double dotc = 0.0;
      for (size_t b = 0; b < m.blocks().size(); ++b) {
        const Block& blk = m.blocks()[b];
        for (int t = 0; t < blk.size; ++t) {
          if (!mask[b]) {
            EXPECT_EQ(row[blk.offset + t], 0.0);
          }
          dotc += row[blk.offset + t] * m.coefficients()[blk.offset + t];
        }
      }
      double Jc[5], J[5];
      EXPECT_NEAR(m.EvaluateCompensable(in, Jc), dotc, 1e-13 * std::max(1.0, mag));
      m.Evaluate(in, J);
      bool all_comp = true;
      for (const Block& blk : m.blocks()) all_comp = all_comp && blk.compensable;
      if (all_comp) {
        for (int k = 0; k < 5; ++k) EXPECT_EQ(Jc[k], J[k]);
      }
    }
  }
}

void ForwardSweep(bool z_quadratic_only, int seed_offset) {
  std::mt19937_64 rng(libfit::test::Seed() + seed_offset);
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  int max_iter = 0, cases = 0;
  double worst = 0.0;
  for (int s = 0; s < models; ++s) {
    Env env;
    const Model m = RandomModel(rng, z_quadratic_only, &env);
    if (z_quadratic_only) {
      ASSERT_TRUE(m.QuadraticInZ());
    }
    for (int p = 0; p < 20; ++p) {
      double in[5];
      Draw(env, rng, in);
      const double z_r = in[kSlotZ];
      in[kSlotZ] = z_r + m.Evaluate(in);  // inverse kinematics (Eq. 9)
      const ForwardResult r = m.Forward(in);
      ASSERT_EQ(r.status, ForwardStatus::kOk) << "model " << s << " z_r " << z_r;
      ASSERT_LE(r.iterations, Model::kMaxForwardIterations);
      worst = std::max(worst, std::abs(r.z_r_mm - z_r));
      max_iter = std::max(max_iter, r.iterations);
      ++cases;
    }
  }
  EXPECT_LT(worst, 1e-9);
  std::printf("[ forward  ] %s: %d cases, max |z - forward(inverse(z))| = %.3g mm, max iterations %d\n",
              z_quadratic_only ? "quadratic-in-z models (closed form)" : "general models", cases, worst, max_iter);
}

TEST(Model, ForwardInvertsInverseQuadraticInZ) { ForwardSweep(true, 12); }
TEST(Model, ForwardInvertsInverseGeneral) { ForwardSweep(false, 13); }

// SolveMotorZ: z' - dz(z') = z_r, checked by evaluating dz at the returned
// z' (closed form for quadratic-in-z models, bracketed Newton otherwise).
void MotorSweep(bool z_quadratic_only, int seed_offset) {
  std::mt19937_64 rng(libfit::test::Seed() + seed_offset);
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  double worst = 0.0;
  int cases = 0;
  for (int s = 0; s < models; ++s) {
    Env env;
    const Model m = RandomModel(rng, z_quadratic_only, &env);
    for (int p = 0; p < 20; ++p) {
      double in[5];
      Draw(env, rng, in);
      const double z_r = in[kSlotZ];
      const ForwardResult r = m.SolveMotorZ(in);
      ASSERT_EQ(r.status, ForwardStatus::kOk) << "model " << s << " z_r " << z_r;
      in[kSlotZ] = r.z_r_mm;  // the motor command z'
      const double land = r.z_r_mm - m.EvaluateGeneric(in);
      worst = std::max(worst, std::abs(land - z_r));
      ++cases;
    }
  }
  EXPECT_LT(worst, 1e-9);
  std::printf("[ motor z  ] %s: %d cases, max |z' - dz(z') - z_r| = %.3g mm\n",
              z_quadratic_only ? "quadratic-in-z models" : "general models", cases, worst);
}

TEST(Model, SolveMotorZQuadraticInZ) { MotorSweep(true, 14); }
TEST(Model, SolveMotorZGeneral) { MotorSweep(false, 15); }

TEST(Model, ForwardGeneralPathIsUsedForNonQuadraticZ) {
  Model m;
  Block b;
  b.factors = {{kSlotZ, Basis::CubicSpline({0.0, 1000.0, 2000.0, 3000.0})}};
  m.AddBlock(b);
  EXPECT_FALSE(m.QuadraticInZ());
  m.coefficients() = {5.0, 12.0, 9.0, 20.0};
  int max_it = 0;
  for (double z : {-500.0, 0.0, 1234.5, 3000.0, 4200.0}) {
    double in[3] = {z, 0.0, 0.0};
    in[0] = z + m.Evaluate(in);
    const ForwardResult r = m.Forward(in);
    ASSERT_EQ(r.status, ForwardStatus::kOk);
    EXPECT_GE(r.iterations, 1);
    max_it = std::max(max_it, r.iterations);
    EXPECT_NEAR(r.z_r_mm, z, 1e-9);
  }
  EXPECT_GT(max_it, 1);  // the cubic pieces need Newton steps (the closed form takes exactly 1)
}

TEST(Model, ForwardReportsNonInvertible) {
  // dz = -2 z: dz'/dz_r = -1 everywhere. Closed-form path (B <= 0) ...
  Model lin;
  Block b;
  b.factors = {{kSlotZ, Basis::Power({1}, 1.0)}};
  lin.AddBlock(b);
  lin.coefficients()[0] = -2.0;
  double in[3] = {100.0, 0.0, 0.0};
  EXPECT_EQ(lin.Forward(in).status, ForwardStatus::kNotInvertible);
  // ... and the bracketed path (the same line as a 3-node natural spline).
  Model spl;
  Block s;
  s.factors = {{kSlotZ, Basis::CubicSpline({0.0, 1000.0, 2000.0})}};
  spl.AddBlock(s);
  spl.coefficients() = {0.0, -2000.0, -4000.0};
  ASSERT_FALSE(spl.QuadraticInZ());
  EXPECT_EQ(spl.Forward(in).status, ForwardStatus::kNotInvertible);
  // Det < 0: z + 0.01 z^2 = z' has no root for z' < -25.
  Model q;
  Block bq;
  bq.factors = {{kSlotZ, Basis::Power({2}, 1.0)}};
  q.AddBlock(bq);
  q.coefficients()[0] = 0.01;
  double in2[3] = {-30.0, 0.0, 0.0};
  EXPECT_EQ(q.Forward(in2).status, ForwardStatus::kNotInvertible);
  in2[0] = -20.0;
  const ForwardResult ok = q.Forward(in2);
  ASSERT_EQ(ok.status, ForwardStatus::kOk);
  EXPECT_NEAR(ok.z_r_mm + 0.01 * ok.z_r_mm * ok.z_r_mm, -20.0, 1e-12);
  EXPECT_GT(1.0 + 0.02 * ok.z_r_mm, 0.0);  // the root with positive slope
  // Non-monotone general map: z + 30 sin-like bump with slope < -1 somewhere;
  // a commanded z' whose only roots have dz'/dz_r <= 0 is reported.
  Model bump;
  Block bb;
  bb.factors = {{kSlotZ, Basis::CubicSpline({0.0, 10.0, 20.0, 30.0})}};
  bump.AddBlock(bb);
  bump.coefficients() = {0.0, 0.0, -40.0, -40.0};  // steep drop between 10 and 20 mm
  ASSERT_FALSE(bump.QuadraticInZ());
  int reported = 0, ok_count = 0;
  for (double zc = -20.0; zc <= 40.0; zc += 0.5) {
    double inb[3] = {zc, 0.0, 0.0};
    const ForwardResult r = bump.Forward(inb);
    EXPECT_LE(r.iterations, Model::kMaxForwardIterations);
    if (r.status == ForwardStatus::kOk) {
      ++ok_count;
      double J[3];
      inb[0] = r.z_r_mm;
      EXPECT_NEAR(r.z_r_mm + bump.Evaluate(inb, J), zc, 1e-9);
      EXPECT_GT(1.0 + J[kSlotZ], 0.0);
    } else {
      EXPECT_EQ(r.status, ForwardStatus::kNotInvertible);
      ++reported;
    }
  }
  EXPECT_GT(ok_count, 0);
  // The fold (slope 1 - 40/10 < 0 between 10 and 20 mm) is reported by the envelope check.
  EnvelopeGrid g{{0.0, 0.0, 0.0}, {30.0, 0.0, 0.0}, {301, 1, 1}};
  const InvertibilityReport inv = CheckInvertibility(bump, g);
  EXPECT_FALSE(inv.invertible);
  EXPECT_LT(inv.min_slope, -2.0);
  ASSERT_EQ(inv.at.size(), 3u);
  EXPECT_GT(inv.at[0], 10.0);
  EXPECT_LT(inv.at[0], 20.0);
  (void)reported;
}

TEST(Model, ForwardIterationBoundWithPoorNewtonSteps) {
  // Nearly flat stretch (dz'/dz_r down to ~1e-3 between 10 and 20 mm) next to steep
  // ones: Newton overshoots, the safeguard bisects, the bound must hold.
  Model m;
  Block b;
  b.factors = {{kSlotZ, Basis::CubicSpline({0.0, 10.0, 20.0, 30.0, 40.0})}};
  m.AddBlock(b);
  m.coefficients() = {0.0, 0.0, -1.0, -1.0, -1.0};
  EnvelopeGrid g{{-10.0, 0.0, 0.0}, {50.0, 0.0, 0.0}, {6001, 1, 1}};
  // scale the drop so that the steepest descent of dz is 0.999 mm/mm
  const double steepest = 1.0 - CheckInvertibility(m, g).min_slope;
  for (double& c : m.coefficients()) c *= 0.999 / steepest;
  const InvertibilityReport inv = CheckInvertibility(m, g);
  ASSERT_TRUE(inv.invertible) << inv.min_slope;
  int max_it = 0;
  double worst = 0.0;
  for (double z = -10.0; z <= 50.0; z += 0.0137) {
    double in[3] = {z, 0.0, 0.0};
    in[0] = z + m.Evaluate(in);
    const ForwardResult r = m.Forward(in);
    ASSERT_EQ(r.status, ForwardStatus::kOk) << z;
    max_it = std::max(max_it, r.iterations);
    worst = std::max(worst, std::abs(r.z_r_mm - z));
  }
  EXPECT_LE(max_it, Model::kMaxForwardIterations);
  // near the flat stretch z_r is ill-conditioned: |dz_r| = |dz'| / slope, slope >= min_slope
  EXPECT_LT(worst, 1e-11 / inv.min_slope + 1e-9);
  std::printf("[ forward  ] near-flat map (min slope %.2g): max iterations %d, max error %.3g mm\n", inv.min_slope, max_it,
              worst);
}

TEST(Model, EnvelopeCheckPassesRandomModels) {
  std::mt19937_64 rng(libfit::test::Seed() + 14);
  for (int s = 0; s < 20; ++s) {
    Env env;
    const Model m = RandomModel(rng, false, &env);
    EnvelopeGrid g{env.lo, env.hi, {17, 5, 19, 3, 3}};
    const InvertibilityReport r = CheckInvertibility(m, g);
    EXPECT_TRUE(r.invertible);
    EXPECT_GT(r.min_slope, 0.0);  // the models are scaled to |d dz/dz| <= 0.4 on random samples
    EXPECT_EQ(r.samples, 17LL * 5 * 19 * 3 * 3);
    // the reported minimum is the slope at the reported point
    double J[5];
    m.Evaluate(r.at.data(), J);
    EXPECT_EQ(1.0 + J[kSlotZ], r.min_slope);
  }
  Model m;
  std::string why;
  EXPECT_FALSE((EnvelopeGrid{{0.0}, {1.0}, {2}}).IsValid(m, &why));
  EXPECT_THROW(CheckInvertibility(m, EnvelopeGrid{{0, 0, 0}, {1, 1, 1}, {0, 1, 1}}), std::invalid_argument);
}

TEST(Model, NonFiniteInputs) {
  Model m;
  Block b;
  b.factors = {{kSlotX, Basis::Power({2}, 1000.0)}, {kSlotZ, Basis::Chebyshev(3, 0, 3000)},
               {kSlotTheta, Basis::PeriodicSpline(6)}};
  m.AddBlock(b);
  for (double& c : m.coefficients()) c = 1.0;
  m.AddVariable("unused");
  for (int slot = 0; slot < 3; ++slot)
    for (double bad : {NAN, INFINITY, -INFINITY}) {
      double in[4] = {100.0, 200.0, 30.0, 0.0}, J[4];
      in[slot] = bad;
      EXPECT_TRUE(std::isnan(m.Evaluate(in, J)));
      for (double j : J) EXPECT_TRUE(std::isnan(j));
      EXPECT_EQ(m.Forward(in).status, ForwardStatus::kNonFinite);
      std::vector<double> row(m.num_coefficients());
      m.DesignRow(in, row.data());  // entries that read the bad slot are NaN
      EXPECT_TRUE(std::isnan(row[0]));
    }
  double in[4] = {100.0, 200.0, 30.0, NAN};  // an unused slot does not matter
  EXPECT_TRUE(std::isfinite(m.Evaluate(in)));
  EXPECT_EQ(m.Forward(in).status, ForwardStatus::kOk);
}

// A horizontal block (Block::axis X or Y) is not part of dz: Evaluate (compiled
// and generic), its Jacobian, Forward and SolveMotorZ equal those of the model
// without it, and the sag's design row is zero on it; its own design row is
// the block's value, as a sag block of the same factors evaluates it.
TEST(Model, HorizontalBlocksAreInvisibleToTheSag) {
  std::mt19937_64 rng(libfit::test::Seed() + 21);
  const int models = std::max(1, libfit::test::Sweeps() / 20);
  for (int s = 0; s < models; ++s) {
    Env env;
    const Model sag = RandomModel(rng, s % 2 == 0, &env);
    Model m = sag;
    std::vector<Model> alone;  // per horizontal block: the same block as a sag block
    for (int axis : {kAxisX, kAxisY}) {
      Block h{axis == kAxisX ? "hx" : "hy", {{3, Basis::Chebyshev(3, 0.0, 100.0)}, {kSlotZ, Basis::Power({0, 1}, kZm)}},
              false, 0, 0};
      h.axis = axis;
      m.AddBlock(h);
      Block v = h;
      v.axis = kAxisSag;
      Model one(m.variables());
      one.AddBlock(v);
      std::normal_distribution<double> N(0.0, 0.1);
      for (double& c : one.coefficients()) c = N(rng);
      const Block& added = m.blocks().back();
      for (int k = 0; k < added.size; ++k) m.coefficients()[static_cast<std::size_t>(added.offset + k)] = one.coefficients()[static_cast<std::size_t>(k)];
      one.Compile();
      alone.push_back(one);
    }
    m.Compile();
    ASSERT_TRUE(m.HasHorizontal());
    ASSERT_FALSE(sag.HasHorizontal());
    EXPECT_EQ(m.QuadraticInZ(), sag.QuadraticInZ());
    std::vector<double> row(static_cast<std::size_t>(m.num_coefficients()));
    for (int p = 0; p < 20; ++p) {
      double in[5], J[5], Js[5];
      Draw(env, rng, in);
      // The same blocks and coefficients; the compiled paths may sum in
      // another order (the added blocks have no fixed kernel): rounding only.
      auto near = [](double a, double b) { EXPECT_NEAR(a, b, 1e-12 * std::max(1.0, std::abs(b))); };
      near(m.Evaluate(in, J), sag.Evaluate(in, Js));
      for (int k = 0; k < 5; ++k) near(J[k], Js[k]);
      EXPECT_EQ(m.EvaluateGeneric(in), sag.EvaluateGeneric(in));
      near(m.EvaluateCompensable(in), sag.EvaluateCompensable(in));
      const ForwardResult f = m.Forward(in), fs = sag.Forward(in);
      EXPECT_EQ(f.status, fs.status);
      if (f.status == ForwardStatus::kOk) {
        near(f.z_r_mm, fs.z_r_mm);
      }
      const ForwardResult g = m.SolveMotorZ(in), gs = sag.SolveMotorZ(in);
      EXPECT_EQ(g.status, gs.status);
      if (g.status == ForwardStatus::kOk) {
        near(g.z_r_mm, gs.z_r_mm);
      }
      m.DesignRow(in, row.data());
      for (std::size_t b = sag.blocks().size(); b < m.blocks().size(); ++b)
        for (int t = 0; t < m.blocks()[b].size; ++t) EXPECT_EQ(row[static_cast<std::size_t>(m.blocks()[b].offset + t)], 0.0);
      for (int a = 0; a < 2; ++a) {
        m.DesignRow(in, row.data(), nullptr, a == 0 ? kAxisX : kAxisY);
        double h = 0.0;
        for (int k = 0; k < m.num_coefficients(); ++k) h += row[static_cast<std::size_t>(k)] * m.coefficients()[static_cast<std::size_t>(k)];
        EXPECT_NEAR(h, alone[static_cast<std::size_t>(a)].Evaluate(in), 1e-12);
      }
    }
  }
}

TEST(Model, HorizontalBlockValidation) {
  Model m;
  Block h{"h", {{kSlotX, Basis::Power({1}, kXm)}}, false, 0, 0};
  h.axis = kAxisX;
  EXPECT_EQ(m.AddBlock(h), 0);
  Block comp = h;
  comp.compensable = true;  // a horizontal displacement is not a height the controller can raise
  EXPECT_THROW(m.AddBlock(comp), std::invalid_argument);
  Block bad = h;
  bad.axis = 3;
  EXPECT_THROW(m.AddBlock(bad), std::invalid_argument);
  Block base{"base", {{kSlotX, Basis::Power({2}, kXm)}}, true, 0, 0};
  m.AddBlock(base);
  Block scale{"s", {{kSlotZ, Basis::Power({1}, kZm)}, {kSlotX, Basis::Power({2}, kXm)}}, false, 0, 0};
  scale.scales = 1;
  scale.axis = kAxisY;
  EXPECT_THROW(m.AddBlock(scale), std::invalid_argument);
  Block of_h{"s", {{kSlotZ, Basis::Power({1}, kZm)}, {kSlotX, Basis::Power({1}, kXm)}}, false, 0, 0};
  of_h.scales = 0;  // a sag scaling the horizontal block 0
  EXPECT_THROW(m.AddBlock(of_h), std::invalid_argument);
}

// The fixed-kernel fast path too: the paper model plus a polynomial horizontal
// block (which compiles to a fixed kernel as well) evaluates, inverts and
// differentiates bit for bit as the paper model alone.
TEST(Model, HorizontalBlocksAreInvisibleOnTheFixedPath) {
  Deltas d{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) d[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] = 10.0 + i + 0.5 * j;
  Model paper = PaperModel(kXm, kZm, d);
  Model m = paper;
  Block h{"h", {{kSlotX, Basis::Power({1}, kXm)}, {kSlotZ, Basis::Power({0, 1}, kZm)}}, false, 0, 0};
  h.axis = kAxisY;
  const int b = m.AddBlock(h);
  for (int k = 0; k < m.blocks()[static_cast<std::size_t>(b)].size; ++k)
    m.coefficients()[static_cast<std::size_t>(m.blocks()[static_cast<std::size_t>(b)].offset + k)] = 0.3 + k;
  paper.Compile();
  m.Compile();
  std::mt19937_64 rng(libfit::test::Seed() + 23);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int p = 0; p < 200; ++p) {
    const double in[3] = {kZm * u(rng), kXm * u(rng), 360.0 * u(rng) - 180.0};
    double J[3], Jp[3];
    EXPECT_EQ(m.Evaluate(in), paper.Evaluate(in));
    EXPECT_EQ(m.Evaluate(in, J), paper.Evaluate(in, Jp));
    for (int k = 0; k < 3; ++k) EXPECT_EQ(J[k], Jp[k]);
    EXPECT_EQ(m.Forward(in).z_r_mm, paper.Forward(in).z_r_mm);
    EXPECT_EQ(m.SolveMotorZ(in).z_r_mm, paper.SolveMotorZ(in).z_r_mm);
  }
}

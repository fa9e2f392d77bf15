// The map between the model's coefficients and the fit's free parameters
// (fit::CoefficientTies): scaling blocks (Block::scales) and linear links
// (Block::links). Checked against its own definition in the model (the
// linked value is the weighted sum of its sources), central differences of
// the manifold's Plus, and the identity row . c = fold(row) . free.
#include <gtest/gtest.h>

#include <ceres/manifold.h>

#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>

#include "libfit/fit/ties.hpp"
#include "sweep.hpp"

namespace libfit::fit {
namespace {

using model::Basis;
using model::Block;
using model::kSlotTheta;
using model::kSlotX;
using model::kSlotZ;
using model::Link;

constexpr double kXm = 3697.0, kZm = 2400.0;

// A sag block, a block scaling it, a block with links to itself (and one held
// at zero), and a horizontal block linked to the third.
model::Model LinkedModel() {
  model::Model m;
  m.AddBlock({"sag", {{kSlotX, Basis::Power({2}, kXm)}, {kSlotZ, Basis::Power({0, 1}, kZm)}}, true, 0, 0});
  Block scale{"scale", {{kSlotZ, Basis::Power({1, 2}, kZm)}, {kSlotX, Basis::Power({2}, kXm)}, {kSlotZ, Basis::Power({0, 1}, kZm)}},
              true, 0, 0};
  scale.scales = 0;
  m.AddBlock(scale);
  Block tilt{"tilt", {{kSlotX, Basis::Power({0, 1}, kXm)}, {kSlotTheta, Basis::Fourier(1)}}, true, 0, 0};
  // (x/xm)^{0,1} (x) (1, cos, sin): cos0 = 0.23 cos1 + 0.01 sin1, sin0 = 0.23 sin1 - 0.01 cos1, x*1 = 0.
  tilt.links = {{1, -1, 4, 0.23}, {1, -1, 5, 0.01}, {2, -1, 5, 0.23}, {2, -1, 4, -0.01}, {3, -1, 4, 0.0}};
  m.AddBlock(tilt);
  Block lat{"tilt[x]", {{kSlotZ, Basis::Power({0, 1}, kZm)}}, false, 0, 0};
  lat.axis = model::kAxisX;
  lat.links = {{1, 2, 4, kZm / kXm}};
  m.AddBlock(lat);
  return m;
}

TEST(Ties, LinksAreTheWeightedSumsOfTheirSources) {
  const model::Model m = LinkedModel();
  const CoefficientTies t(m);
  EXPECT_TRUE(t.any());
  // 2 sag + 2 scales + 6 - 3 linked tilt + 2 - 1 linked lateral.
  EXPECT_EQ(t.tangent_size(), 2 + 2 + 3 + 1);
  std::mt19937_64 rng(libfit::test::Seed() + 71);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int rep = 0; rep < 50; ++rep) {
    std::vector<double> c(static_cast<std::size_t>(m.num_coefficients()));
    for (double& v : c) v = N(rng);
    const Eigen::VectorXd k = t.Scales(c.data());
    t.Apply(k, c.data());
    const int tilt = m.blocks()[2].offset, lat = m.blocks()[3].offset;
    EXPECT_DOUBLE_EQ(c[tilt + 1], 0.23 * c[tilt + 4] + 0.01 * c[tilt + 5]);
    EXPECT_DOUBLE_EQ(c[tilt + 2], 0.23 * c[tilt + 5] - 0.01 * c[tilt + 4]);
    EXPECT_EQ(c[tilt + 3], 0.0);
    EXPECT_DOUBLE_EQ(c[lat + 1], kZm / kXm * c[tilt + 4]);
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i) EXPECT_DOUBLE_EQ(c[m.blocks()[1].offset + 2 * j + i], k[j] * c[i]);
    // Free coefficients are kept, linked ones are not in the tangent.
    for (int a : {tilt + 1, tilt + 2, tilt + 3, lat + 1}) EXPECT_EQ(t.TangentOf(a), -1);
    for (int a : {tilt, tilt + 4, tilt + 5, lat}) EXPECT_GE(t.TangentOf(a), 0);
  }
}

TEST(Ties, PlusJacobianMatchesCentralDifferencesAndMinusInvertsPlus) {
  const model::Model m = LinkedModel();
  const CoefficientTies t(m);
  const std::unique_ptr<ceres::Manifold> man(t.NewManifold());
  const int n = t.ambient_size(), q = t.tangent_size();
  std::mt19937_64 rng(libfit::test::Seed() + 72);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int rep = 0; rep < 20; ++rep) {
    std::vector<double> x(static_cast<std::size_t>(n));
    for (double& v : x) v = N(rng);
    t.Apply(t.Scales(x.data()), x.data());
    const Eigen::MatrixXd P = t.PlusJacobian(x.data());
    const double h = 1e-6;
    for (int j = 0; j < q; ++j) {
      std::vector<double> d(static_cast<std::size_t>(q), 0.0), yp(x.size()), ym(x.size());
      d[static_cast<std::size_t>(j)] = h;
      ASSERT_TRUE(man->Plus(x.data(), d.data(), yp.data()));
      d[static_cast<std::size_t>(j)] = -h;
      ASSERT_TRUE(man->Plus(x.data(), d.data(), ym.data()));
      for (int a = 0; a < n; ++a)
        EXPECT_NEAR((yp[static_cast<std::size_t>(a)] - ym[static_cast<std::size_t>(a)]) / (2 * h), P(a, j), 1e-7) << a << ' ' << j;
    }
    std::vector<double> d(static_cast<std::size_t>(q)), y(x.size()), back(static_cast<std::size_t>(q));
    for (double& v : d) v = 0.1 * N(rng);
    ASSERT_TRUE(man->Plus(x.data(), d.data(), y.data()));
    ASSERT_TRUE(man->Minus(y.data(), x.data(), back.data()));
    for (int j = 0; j < q; ++j) EXPECT_NEAR(back[static_cast<std::size_t>(j)], d[static_cast<std::size_t>(j)], 1e-12);
  }
}

TEST(Ties, FoldedRowGivesTheSameValueOnTheFreeCoefficients) {
  const model::Model m = LinkedModel();
  const CoefficientTies t(m);
  std::mt19937_64 rng(libfit::test::Seed() + 73);
  std::normal_distribution<double> N(0.0, 1.0);
  for (int rep = 0; rep < 50; ++rep) {
    std::vector<double> c(static_cast<std::size_t>(m.num_coefficients())), row(c.size());
    for (double& v : c) v = N(rng);
    for (double& v : row) v = N(rng);
    const Eigen::VectorXd k = t.Scales(c.data());
    t.Apply(k, c.data());
    double full = 0.0;
    for (std::size_t a = 0; a < c.size(); ++a) full += row[a] * c[a];
    std::vector<double> folded = row;
    t.FoldTiedRow(k, folded.data());
    double free = 0.0;
    for (std::size_t a = 0; a < c.size(); ++a) {
      if (t.TangentOf(static_cast<int>(a)) < 0) {
        EXPECT_EQ(folded[a], 0.0) << a;
        continue;
      }
      free += folded[a] * c[a];
    }
    EXPECT_NEAR(free, full, 1e-12 * (1.0 + std::abs(full)));
  }
}

TEST(Ties, LinkValidation) {
  const model::Model base = LinkedModel();
  auto add = [&](Block b) {
    model::Model m = base;
    m.AddBlock(std::move(b));
  };
  const Block one{"one", {{kSlotX, Basis::Power({1, 2}, kXm)}}, true, 0, 0};
  auto with = [&](std::vector<Link> l) {
    Block b = one;
    b.links = std::move(l);
    return b;
  };
  EXPECT_NO_THROW(add(with({{0, -1, 1, 0.5}})));
  EXPECT_NO_THROW(add(with({{0, 2, 4, 0.5}})));                                    // an earlier block's free coefficient
  EXPECT_THROW(add(with({{0, 9, 0, 0.5}})), std::invalid_argument);               // no such block
  EXPECT_THROW(add(with({{2, -1, 0, 0.5}})), std::invalid_argument);              // coefficient out of range
  EXPECT_THROW(add(with({{0, -1, 2, 0.5}})), std::invalid_argument);              // source out of range
  EXPECT_THROW(add(with({{0, -1, 1, 0.5}, {1, -1, 0, 1.0}})), std::invalid_argument);  // a linked source
  EXPECT_THROW(add(with({{0, 2, 1, 0.5}})), std::invalid_argument);               // the earlier block's linked coefficient
  EXPECT_THROW(add(with({{0, 1, 0, 0.5}})), std::invalid_argument);               // a scaling block's coefficient
  EXPECT_THROW(add(with({{0, -1, 1, std::nan("")}})), std::invalid_argument);     // weight not finite
  Block scale{"s", {{kSlotZ, Basis::Power({1}, kZm)}, {kSlotX, Basis::Power({0, 1}, kXm)}, {kSlotTheta, Basis::Fourier(1)}},
              true, 0, 0};
  scale.scales = 2;  // the block with links
  EXPECT_THROW(add(scale), std::invalid_argument);
}

}  // namespace
}  // namespace libfit::fit

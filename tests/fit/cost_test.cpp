// The group cost's analytic Jacobians against numeric differentiation
// (ceres::GradientChecker, quaternion manifold; with horizontal blocks too) and
// SagOf against a direct root.
#include <gtest/gtest.h>

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>

#include <random>

#include "libfit/fit/cost.hpp"
#include "libfit/model/paper.hpp"
#include "sweep.hpp"

namespace libfit::fit {
namespace {

model::Model RandomPaper(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(5.0, 20.0);
  model::Deltas d{};
  for (auto& r : d)
    for (auto& v : r) v = u(rng);
  return model::PaperModel(3600.0, 2400.0, d);
}

// The paper model plus horizontal blocks (model::Block::axis) in X and Y: the
// cost then moves the reflector sideways too.
model::Model WithHorizontal(model::Model m, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int axis : {model::kAxisX, model::kAxisY}) {
    model::Block h{axis == model::kAxisX ? "hx" : "hy",
                   {{model::kSlotZ, model::Basis::Power({0, 1}, 2400.0)}, {model::kSlotTheta, model::Basis::Fourier(1)}},
                   false, 0, 0};
    h.axis = axis;
    const int b = m.AddBlock(h);
    for (int k = 0; k < m.blocks()[static_cast<std::size_t>(b)].size; ++k)
      m.coefficients()[static_cast<std::size_t>(m.blocks()[static_cast<std::size_t>(b)].offset + k)] = u(rng);
  }
  return m;
}

TEST(GroupCost, GradientCheck) {
  std::mt19937_64 rng(libfit::test::Seed());
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int n = std::min(libfit::test::Sweeps(), 200);
  for (int variant = 0; variant < 3; ++variant) {
    const bool implicit = variant == 1, horizontal = variant == 2;
    for (int k = 0; k < n; ++k) {
      model::Model m = horizontal ? WithHorizontal(RandomPaper(rng), rng) : RandomPaper(rng);
      const std::vector<double> in = {1200.0 + 1000.0 * u(rng), 1800.0 + 1700.0 * u(rng), 180.0 * u(rng)};
      const Eigen::Vector3d meas(5000 * u(rng), 5000 * u(rng), 1000 * u(rng));
      const Eigen::Vector3d w(1.0 / 0.01, 1.0 / 0.02, 1.0 / 0.015);
      GroupCost cost(&m, in, 500.0 * u(rng), in[1], in[2], meas, w, implicit);
      Eigen::Quaterniond q(Eigen::AngleAxisd(3.0 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng) + 2.0).normalized()));
      double qa[4] = {q.x(), q.y(), q.z(), q.w()};
      double t[3] = {1000 * u(rng), 1000 * u(rng), 500 * u(rng)};
      double off[2] = {850 + 10 * u(rng), 30 * u(rng)};
      std::vector<double> c = m.coefficients();
      std::vector<const double*> params = {qa, t, off, c.data()};
      ceres::EigenQuaternionManifold qm;
      std::vector<const ceres::Manifold*> manifolds = {&qm, nullptr, nullptr, nullptr};
      ceres::NumericDiffOptions nd;
      nd.relative_step_size = 1e-7;
      ceres::GradientChecker checker(&cost, &manifolds, nd);
      ceres::GradientChecker::ProbeResults results;
      checker.Probe(params.data(), 1e-6, &results);
      // Ceres' per-entry relative error is meaningless for entries that are
      // exactly 0 analytically (numeric noise ~1e-10 against 1e5 neighbours):
      // compare in the tangent space against the block's largest entry.
      ASSERT_EQ(results.local_jacobians.size(), 4u);
      for (std::size_t b = 0; b < 4; ++b) {
        const auto& a = results.local_jacobians[b];
        const auto& nd_j = results.local_numeric_jacobians[b];
        const double scale = std::max(a.cwiseAbs().maxCoeff(), 1e-300);
        EXPECT_LT((a - nd_j).cwiseAbs().maxCoeff(), 1e-6 * scale) << "block " << b << "\n" << a << "\n" << nd_j;
      }
    }
  }
}

TEST(SagOf, ImplicitSolvesTheForwardEquation) {
  std::mt19937_64 rng(libfit::test::Seed() + 1);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> scratch;
  for (int k = 0; k < std::min(libfit::test::Sweeps(), 500); ++k) {
    const model::Model m = RandomPaper(rng);
    const double in[3] = {2400.0 * u(rng), 3600.0 * u(rng), 360.0 * u(rng) - 180.0};
    const double sag = SagOf(m, in, m.coefficients().data(), nullptr, &scratch, true);
    const double zr[3] = {in[0] - sag, in[1], in[2]};
    EXPECT_NEAR(zr[0] + m.Evaluate(zr), in[0], 1e-9);
    EXPECT_DOUBLE_EQ(SagOf(m, in, m.coefficients().data(), nullptr, &scratch, false), m.Evaluate(in));
  }
}

}  // namespace
}  // namespace libfit::fit

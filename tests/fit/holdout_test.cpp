// The linearised fit and its hold-out against two independent methods: the
// Jacobian against central differences of the nonlinear residual, and the
// one-step fold refits against full nonlinear refits (Ceres) of every fold.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>

#include "libfit/fit/holdout.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/fit/linearized.hpp"
#include "libfit/model/kinematics.hpp"
#include "horizontal.hpp"
#include "refit_holdout.hpp"
#include "sim_case.hpp"
#include "sweep.hpp"

namespace libfit::fit {
namespace {

using test::MakeCase;
using test::TestScenario;

const test::SimCase& Shared() {
  static const test::SimCase c = [] {
    const std::uint64_t seed = libfit::test::Seed() + 211;
    return MakeCase(TestScenario(seed), seed);
  }();
  return c;
}

// Whitened residual of group g for perturbed parameters, written from the
// kinematics directly (not through the linearisation).
Eigen::Vector3d Residual(const FitProblem& p, const FitResult& f, int g, const Eigen::VectorXd& d, const Linearization& lin) {
  const DwellGroup& gr = p.groups[static_cast<std::size_t>(g)];
  int col = 0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (std::size_t s = 0; s < f.poses.size(); ++s) {
    if (!f.poses[s].observed) continue;
    if (static_cast<int>(s) == gr.station) {
      const Eigen::Vector3d w = d.segment<3>(col);
      const double a = w.norm();
      const Eigen::Matrix3d E = a > 0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
      R = E * f.poses[s].q.toRotationMatrix();
      t = f.poses[s].t_mm + d.segment<3>(col + 3);
    }
    col += 6;
  }
  const double r0 = f.r0_mm + d[col], e = f.e_mm + d[col + 1];
  // The fit's coefficient parameters are the free coefficients in model
  // order (no scaling blocks here); a linked one (Block::links) follows its
  // sources, applied here from the links themselves.
  model::Model m = f.model;
  std::vector<char> linked(static_cast<std::size_t>(m.num_coefficients()), 0);
  for (const auto& b : m.blocks())
    for (const auto& l : b.links) linked[static_cast<std::size_t>(b.offset + l.coefficient)] = 1;
  for (int k = 0, free = 0; k < m.num_coefficients(); ++k)
    if (!linked[static_cast<std::size_t>(k)]) m.coefficients()[static_cast<std::size_t>(k)] += d[lin.coef_offset + free++];
  std::vector<double> value(static_cast<std::size_t>(m.num_coefficients()), 0.0);
  for (const auto& b : m.blocks())
    for (const auto& l : b.links)
      value[static_cast<std::size_t>(b.offset + l.coefficient)] +=
          l.weight * m.coefficients()[static_cast<std::size_t>((l.block < 0 ? b.offset : m.blocks()[static_cast<std::size_t>(l.block)].offset) + l.source)];
  for (int k = 0; k < m.num_coefficients(); ++k)
    if (linked[static_cast<std::size_t>(k)]) m.coefficients()[static_cast<std::size_t>(k)] = value[static_cast<std::size_t>(k)];
  const std::vector<int> chmap = ModelChannelMap(p, m);
  std::vector<double> in(chmap.size());
  for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
  const double sag = m.Evaluate(in.data());
  const double th = gr.theta_deg * M_PI / 180.0;
  Eigen::Vector3d P;
  model::ReflectorPosition(gr.T_mm, gr.x_mm, std::cos(th), std::sin(th), gr.z_mm, r0, e, sag, P.data());
  // A horizontal block moves P along its axis by its value, evaluated here as
  // the same block would be as a sag (not through the fit's HorizontalOf).
  for (const auto& b : m.blocks())
    if (b.axis != model::kAxisSag) P[b.axis] += libfit::test::HorizontalAsSag(m, b, in.data());
  return (gr.mean_mm - R * P - t).cwiseQuotient(gr.sigma_mm);
}

void ExpectJacobianMatches(const model::Model& spec) {
  const auto& c = Shared();
  FitOptions o;
  const FitResult f = Fit(c.problem, spec, o);
  ASSERT_TRUE(f.summary.usable);
  const Linearization lin = Linearize(c.problem, f, o, WeightMode::kUnit);
  ASSERT_EQ(lin.num_params(), static_cast<int>(f.parameter_names.size()));
  double worst = 0.0;
  for (int i = 0; i < lin.num_groups(); i += 7) {
    const int g = lin.groups[static_cast<std::size_t>(i)];
    const Eigen::Vector3d r0 = Residual(c.problem, f, g, Eigen::VectorXd::Zero(lin.num_params()), lin);
    EXPECT_LT((r0 - lin.r.segment<3>(3 * i)).norm(), 1e-9);
    for (int k = 0; k < lin.num_params(); ++k) {
      const double h = k < lin.coef_offset && lin.param_station[static_cast<std::size_t>(k)] >= 0 && (k % 6) < 3 ? 1e-7 : 1e-4;
      Eigen::VectorXd d = Eigen::VectorXd::Zero(lin.num_params());
      d[k] = h;
      const Eigen::Vector3d rp = Residual(c.problem, f, g, d, lin);
      d[k] = -h;
      const Eigen::Vector3d rm = Residual(c.problem, f, g, d, lin);
      const Eigen::Vector3d fd = (rp - rm) / (2 * h);
      const double scale = std::max(1.0, fd.norm());
      const double e = (fd - lin.J.block<3, 1>(3 * i, k)).norm() / scale;
      worst = std::max(worst, e);
    }
  }
  std::printf("worst relative Jacobian error %.3g\n", worst);
  EXPECT_LT(worst, 1e-5);
}

TEST(Linearized, JacobianMatchesCentralDifferences) { ExpectJacobianMatches(PaperSpec(Shared().problem)); }

// With horizontal blocks (the lateral part of a tilt) the coefficient columns
// move the reflector in X and Y too.
TEST(Linearized, JacobianWithHorizontalBlocksMatchesCentralDifferences) {
  model::Model spec = PaperSpec(Shared().problem);
  for (int axis : {model::kAxisX, model::kAxisY}) {
    model::Block h{axis == model::kAxisX ? "hx" : "hy",
                   {{model::kSlotZ, model::Basis::Power({1}, 2400.0)}, {model::kSlotTheta, model::Basis::Fourier(1)}},
                   false, 0, 0};
    h.axis = axis;
    spec.AddBlock(h);
  }
  ExpectJacobianMatches(spec);
}

// With linked coefficients (a rigid tilt's lever and lateral part): the
// columns are the free coefficients', each with the linked ones it drives.
TEST(Linearized, JacobianWithLinkedCoefficientsMatchesCentralDifferences) {
  model::Model spec = PaperSpec(Shared().problem);
  const int first = static_cast<int>(spec.blocks().size());
  model::Block v{"tilt",
                 {{model::kSlotZ, model::Basis::Power({1}, 2400.0)},
                  {model::kSlotX, model::Basis::Power({0, 1}, 3697.0)},
                  {model::kSlotTheta, model::Basis::Fourier(1)}},
                 true, 0, 0};
  v.links = {{1, -1, 4, 0.23}, {1, -1, 5, 0.01}, {2, -1, 5, 0.23}, {2, -1, 4, -0.01}, {3, -1, 4, 0.0}};
  spec.AddBlock(v);
  model::Block h{"tilt[x]", {{model::kSlotZ, model::Basis::Power({1}, 2400.0)}, {model::kSlotTheta, model::Basis::Fourier(1)}},
                 false, 0, 0};
  h.axis = model::kAxisX;
  h.links = {{1, first, 4, 0.65}};
  spec.AddBlock(h);
  ExpectJacobianMatches(spec);

  // The screening columns of those blocks (SagColumns, what the diagnosis
  // tests a candidate with) are the linearisation's columns of their free
  // coefficients, the linked ones folded in.
  const auto& c = Shared();
  FitOptions o;
  const FitResult f = Fit(c.problem, spec, o);
  ASSERT_TRUE(f.summary.usable);
  const Linearization lin = Linearize(c.problem, f, o, WeightMode::kUnit);
  const Eigen::MatrixXd K = SagColumns(c.problem, f, lin, f.model, first);
  std::vector<int> cols;
  for (int k = f.model.blocks()[static_cast<std::size_t>(first)].offset; k < f.model.num_coefficients(); ++k)
    if (lin.tangent_of_coefficient[static_cast<std::size_t>(k)] >= 0) cols.push_back(lin.coef_offset + lin.tangent_of_coefficient[static_cast<std::size_t>(k)]);
  ASSERT_EQ(static_cast<int>(cols.size()), 3 + 2);  // tilt: 6 - 3 linked; tilt[x]: 3 - 1
  ASSERT_EQ(K.cols(), 5);
  const Eigen::Index rows = 3 * lin.num_groups();
  for (std::size_t j = 0; j < cols.size(); ++j) {
    const Eigen::VectorXd a = K.col(static_cast<Eigen::Index>(j)).head(rows), b = lin.J.col(cols[j]).head(rows);
    EXPECT_LT((a - b).norm(), 1e-9 * (1.0 + b.norm())) << "column " << j;
  }
}

// The vertical residual of the linearisation at the solution is the fit's own.
TEST(Linearized, VerticalResidualIsTheFits) {
  const auto& c = Shared();
  FitOptions o;
  const FitResult f = Fit(c.problem, PaperSpec(c.problem), o);
  const Linearization lin = Linearize(c.problem, f, o, WeightMode::kRobust);
  for (int i = 0; i < lin.num_groups(); ++i) {
    const int g = lin.groups[static_cast<std::size_t>(i)];
    const double v = lin.to_vertical[static_cast<std::size_t>(i)].dot(lin.r.segment<3>(3 * i)) / lin.sqrt_weight[i];
    EXPECT_NEAR(v, f.residuals[static_cast<std::size_t>(g)].vertical_mm, 1e-9);
  }
}

void ExpectMatchesRefit(const FitProblem& p, const HoldoutOptions& ho, const char* what) {
  FitOptions o;
  o.loss = LossKind::kNone;  // the refits' weights then equal the linearisation's
  const auto spec = PaperSpec(p);
  const FitResult f = Fit(p, spec, o);
  ASSERT_TRUE(f.summary.usable);
  const HoldoutResult a = CrossValidate(p, spec, o, f, ho);
  const HoldoutResult b = test::RefitCrossValidate(p, spec, o, f, ho);
  std::printf("%s: linear %d folds %d groups rms %.6f | refit %d folds %d groups rms %.6f\n", what, a.folds, a.groups,
              a.rms_mm, b.folds, b.groups, b.rms_mm);
  EXPECT_EQ(a.folds, b.folds);
  EXPECT_EQ(a.unidentifiable_folds, b.unidentifiable_folds);
  EXPECT_EQ(a.groups, b.groups);
  double worst = 0.0;
  for (int g = 0; g < p.num_groups(); ++g) {
    const double va = a.vertical_mm[static_cast<std::size_t>(g)], vb = b.vertical_mm[static_cast<std::size_t>(g)];
    EXPECT_EQ(std::isfinite(va), std::isfinite(vb)) << "group " << g;
    if (std::isfinite(va) && std::isfinite(vb)) worst = std::max(worst, std::abs(va - vb));
  }
  std::printf("  worst |linear - refit| per group %.3g mm\n", worst);
  // One Gauss-Newton step vs the converged refit: the rotations' second
  // order (measured ~1e-8 mm).
  EXPECT_LT(worst, 1e-6);
  if (b.groups > 0) {
    EXPECT_NEAR(a.rms_mm, b.rms_mm, 1e-4 * b.rms_mm);
  }
}

TEST(LinearHoldout, MatchesNonlinearRefitsBySweep) {
  HoldoutOptions ho;  // auto: sweeps
  ExpectMatchesRefit(Shared().problem, ho, "sweep");
}

TEST(LinearHoldout, MatchesNonlinearRefitsByPassAndTime) {
  HoldoutOptions ho;
  ho.kind = FoldKind::kPass;
  ExpectMatchesRefit(Shared().problem, ho, "pass");
  ho.kind = FoldKind::kTimeBlock;
  ExpectMatchesRefit(Shared().problem, ho, "time_block");
}

// Stations that both see every direction: a held-out station is registered
// on its own groups with the model fixed, in both methods.
TEST(LinearHoldout, MatchesNonlinearRefitsByStation) {
  const std::uint64_t seed = libfit::test::Seed() + 237;
  sim::Scenario s = TestScenario(seed);
  for (auto& st : s.stations) st.sector_half_width_deg = 180.0;
  const auto c = MakeCase(s, seed);
  HoldoutOptions ho;
  ho.kind = FoldKind::kStation;
  ExpectMatchesRefit(c.problem, ho, "station");
}

// Each station sees 3 of 4 directions: neither fold can identify the paper
// model, and both methods say so instead of predicting.
TEST(LinearHoldout, UnidentifiableFoldsAreCountedNotScored) {
  const auto& c = Shared();
  FitOptions o;
  const auto spec = PaperSpec(c.problem);
  const FitResult f = Fit(c.problem, spec, o);
  HoldoutOptions ho;
  ho.kind = FoldKind::kStation;
  const HoldoutResult h = CrossValidate(c.problem, spec, o, f, ho);
  EXPECT_EQ(h.folds, 2);
  EXPECT_EQ(h.unidentifiable_folds, 2);
  EXPECT_EQ(h.groups, 0);
  EXPECT_FALSE(h.notes.empty());
}

}  // namespace
}  // namespace libfit::fit

// Completion of a base block at the measured directions (CompletionCandidates):
// with N >= 5 directions a base a leave-one-direction-out fold chose (the
// paper's sextic, a low Fourier order) spans fewer than N functions of theta
// there. The completion adds the harmonics it lacks, low first, and no more:
// base + completion interpolates any values at the N directions (rank N,
// each function at least 10 % outside what comes before it), and no completion function lies in the base's span
// (no hold-out fold is singular). End to end (the blind dirs6 scenario):
// docs/validation.md.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "diag_case.hpp"
#include "libfit/diag/candidates.hpp"
#include "libfit/fit/identify.hpp"

namespace libfit::diag {
namespace {

const model::Basis* ThetaFactor(const model::Model& m) {
  for (const auto& f : m.blocks().front().factors)
    if (m.variables()[static_cast<std::size_t>(f.variable)] == "theta_deg") return &f.basis;
  return nullptr;
}

Eigen::MatrixXd AtDirections(const model::Basis& b, const std::vector<double>& dirs) {
  Eigen::MatrixXd M(static_cast<Eigen::Index>(dirs.size()), b.size());
  double v[model::kMaxBasisSize];
  for (std::size_t k = 0; k < dirs.size(); ++k) {
    b.Evaluate(dirs[k], v, nullptr);
    for (int j = 0; j < b.size(); ++j) M(static_cast<Eigen::Index>(k), j) = v[j];
  }
  return M;
}

// Relative rms left by a least-squares fit of g on the columns of A.
double Left(const Eigen::MatrixXd& A, const Eigen::VectorXd& g) {
  const Eigen::VectorXd c = A.completeOrthogonalDecomposition().solve(g);
  return (A * c - g).norm() / g.norm();
}

struct Case {
  std::vector<double> dirs;
  int base;  // index into DirectionSpecs (0: the paper's sextic)
};

TEST(Completion, BasePlusCompletionInterpolatesEveryDirection) {
  std::mt19937_64 rng(23);
  std::normal_distribution<double> n01;
  for (const Case& c : {Case{{-180.0, -120.0, -60.0, 0.0, 60.0, 120.0}, 0},      // six, paper
                        Case{{-180.0, -120.0, -60.0, 0.0, 60.0, 120.0}, 1},      // six, fourier1
                        Case{{-180.0, -108.0, -36.0, 36.0, 108.0}, 0},           // five, paper
                        Case{{-150.0, -100.0, -30.0, 20.0, 90.0, 160.0}, 0}}) {  // six, unequal
    sim::Scenario s = test::BaseScenario(19);
    s.program.theta_deg = c.dirs;
    const fit::FitProblem p = test::MakeProblem(s, 19);
    const std::vector<model::Model> specs = fit::DirectionSpecs(p);
    ASSERT_GT(specs.size(), static_cast<std::size_t>(c.base));
    const model::Model& base = specs[static_cast<std::size_t>(c.base)];
    const std::vector<Candidate> cs = CompletionCandidates(p, base, CandidateOptions{});
    ASSERT_FALSE(cs.empty()) << c.dirs.size() << " directions, base " << c.base;
    const Eigen::MatrixXd B = AtDirections(*ThetaFactor(base), c.dirs);
    const int nd = static_cast<int>(c.dirs.size());
    for (const Candidate& k : cs) {
      EXPECT_TRUE(k.compensable) << k.name;
      EXPECT_EQ(k.kind, "harmonics");
      const model::Basis& h = k.factors.front().second;
      ASSERT_EQ(h.kind(), model::BasisKind::kHarmonics) << k.name;
      EXPECT_LE(h.order(), 3) << k.name;
      const Eigen::MatrixXd H = AtDirections(h, c.dirs);
      Eigen::MatrixXd A(nd, B.cols() + H.cols());
      A << B, H;
      // Exactly what is missing: base + completion has rank N.
      EXPECT_EQ(A.colPivHouseholderQr().rank(), nd) << k.name;
      EXPECT_EQ(B.cols() + H.cols() - A.colPivHouseholderQr().rank(), B.cols() - B.colPivHouseholderQr().rank()) << k.name;
      for (int t = 0; t < 20; ++t) {
        Eigen::VectorXd g(nd);
        for (int i = 0; i < nd; ++i) g[i] = n01(rng);
        EXPECT_LT(Left(A, g), 1e-9) << k.name;
      }
      // No function of it in the base's span: in order, each has >= 10 %
      // of its norm outside the base and the functions before it.
      for (Eigen::Index j = 0; j < H.cols(); ++j)
        EXPECT_GE(Left(A.leftCols(B.cols() + j), H.col(j)), 0.1 - 1e-12) << k.name << " function " << j;
    }
    // The shapes: x^2 (unless only the Nyquist cosine is missing), x^2 (1, z/zm), the base's z.
    std::vector<std::string> names;
    for (const Candidate& k : cs) names.push_back(k.name.substr(k.name.find(")*") + 2));
    for (const char* want : {"(x/xm)^2", "(x/xm)^2*(1,z/zm)", "(x/xm)^2*sag(z)"})
      EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  }
}

TEST(Completion, SixDirectionsOnFourier2LackOnlyTheNyquistCosine) {
  sim::Scenario s = test::BaseScenario(20);
  s.program.theta_deg = {-180.0, -120.0, -60.0, 0.0, 60.0, 120.0};
  const fit::FitProblem p = test::MakeProblem(s, 20);
  const std::vector<model::Model> specs = fit::DirectionSpecs(p);
  const auto it = std::find_if(specs.begin(), specs.end(),
                               [](const model::Model& m) { return m.blocks().front().name.find("fourier2") != std::string::npos; });
  ASSERT_NE(it, specs.end());
  const std::vector<Candidate> cs = CompletionCandidates(p, *it, CandidateOptions{});
  ASSERT_FALSE(cs.empty());
  for (const Candidate& k : cs) {
    const model::Basis& h = k.factors.front().second;
    ASSERT_EQ(h.size(), 1) << k.name;
    EXPECT_EQ(h.params(), (std::vector<double>{3.0, -180.0})) << k.name;
    // cos3(theta)*(x/xm)^2 is BuildCandidates' already.
    EXPECT_NE(k.name, "cos{3@-180}(theta)*(x/xm)^2");
  }
}

TEST(Completion, FourDirectionsOnThePaperNeedNone) {
  sim::Scenario s = test::BaseScenario(21);
  const fit::FitProblem p = test::MakeProblem(s, 21);
  ASSERT_EQ(fit::DistinctLevels(p, p.FindChannel("theta_deg"), fit::kDirectionTolDeg), 4);
  EXPECT_TRUE(CompletionCandidates(p, fit::PaperSpec(p), CandidateOptions{}).empty());
}

}  // namespace
}  // namespace libfit::diag

// A sensor's function in a candidate (f(temp_C), its lags) is zero at the
// channel's median over the log and spans every polynomial of its degree
// without a constant there; exported, it adds no large offset (forced through
// 0 at 0 C, a function of a temperature at 21-27 C is extrapolated over 20 K).
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "diag_case.hpp"
#include "libfit/diag/candidates.hpp"
#include "libfit/fit/fit.hpp"
#include "libfit/fit/ties.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "sweep.hpp"

namespace libfit::diag {
namespace {

struct DriftCase {
  fit::FitProblem problem;
  double median_C = 0.0;
};

const DriftCase& Shared() {
  static const DriftCase c = [] {
    const std::uint64_t seed = libfit::test::Seed() + 631;
    sim::Scenario s = test::BaseScenario(seed);
    s.effects.drift.enabled = true;  // temp_C from 21 C, rising 6 C: 0.06 mm/C of height
    DriftCase out{test::MakeProblem(s, seed), 0.0};
    const int t = out.problem.FindChannel("temp_C");
    std::vector<double> v;
    for (int g = 0; g < out.problem.num_groups(); ++g)
      if (std::isfinite(out.problem.channel(g, t))) v.push_back(out.problem.channel(g, t));
    std::sort(v.begin(), v.end());
    out.median_C = v[v.size() / 2];
    return out;
  }();
  return c;
}

bool IsPlainFunction(const Candidate& c, const std::string& ch) {
  return c.name.size() > ch.size() + 3 && c.name.front() == 'f' && c.name.substr(c.name.size() - ch.size() - 2) == "(" + ch + ")";
}

TEST(Anchor, SensorFunctionsVanishAtTheMedianAndSpanPolynomials) {
  const DriftCase& dc = Shared();
  const fit::FitProblem& p = dc.problem;
  ASSERT_GT(dc.median_C, 20.0);
  const int it = p.FindChannel("temp_C");
  std::mt19937_64 rng(libfit::test::Seed() + 632);
  std::normal_distribution<double> N(0.0, 1.0);
  int tested = 0;
  for (const Candidate& c : BuildCandidates(p, CandidateOptions{})) {
    if (!IsPlainFunction(c, "temp_C")) continue;
    ++tested;
    EXPECT_FALSE(c.links.empty()) << c.name;
    const model::Model base = fit::PaperSpec(p);
    model::Model m = WithCandidate(base, c);
    const auto& b = m.blocks().back();
    const fit::CoefficientTies ties(m);
    const std::vector<int> chmap = fit::ModelChannelMap(p, m);
    std::vector<double> in(chmap.size()), row(static_cast<std::size_t>(m.num_coefficients()));
    // Zero at the median, whatever the free coefficients.
    for (int rep = 0; rep < 5; ++rep) {
      std::vector<double>& cf = m.coefficients();
      for (double& x : cf) x = 0.0;
      for (int k = 0; k < b.size; ++k) cf[static_cast<std::size_t>(b.offset + k)] = N(rng);
      ties.Apply(ties.Scales(cf.data()), cf.data());
      for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(0, chmap[k]);
      in[static_cast<std::size_t>(m.FindVariable("temp_C"))] = dc.median_C;
      EXPECT_NEAR(m.Evaluate(in.data()), 0.0, 1e-12) << c.name;
    }
    // Spans q(c) - q(median) for a random polynomial q of the candidate's degree.
    const int n = b.size - 1;
    std::vector<double> a(static_cast<std::size_t>(n));
    for (double& x : a) x = N(rng);
    auto q = [&](double t) {
      const double u = (t - 21.0) / 3.0;
      double v = 0.0, w = 1.0;
      for (int j = 0; j < n; ++j) v += a[static_cast<std::size_t>(j)] * (w *= u);
      return v;
    };
    Eigen::MatrixXd A(p.num_groups(), b.size);
    Eigen::VectorXd y(p.num_groups());
    for (int g = 0; g < p.num_groups(); ++g) {
      for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
      m.DesignRow(in.data(), row.data());
      ties.FoldTiedRow(ties.Scales(m.coefficients().data()), row.data());
      for (int k = 0; k < b.size; ++k) A(g, k) = row[static_cast<std::size_t>(b.offset + k)];
      y[g] = q(p.channel(g, it)) - q(dc.median_C);
    }
    const Eigen::VectorXd sol = A.colPivHouseholderQr().solve(y);
    EXPECT_LT((A * sol - y).norm(), 1e-8 * (1.0 + y.norm())) << c.name;
  }
  EXPECT_GE(tested, 2);
}

// The fitted sensor function exports heights of the size of the effect
// (0.06 mm/C over 6 C), not an offset extrapolated from 0 C.
TEST(Anchor, ExportedSensorFunctionHasNoLargeOffset) {
  const DriftCase& dc = Shared();
  const fit::FitProblem& p = dc.problem;
  for (const Candidate& c : BuildCandidates(p, CandidateOptions{})) {
    if (c.name != "f3(temp_C)") continue;
    const fit::FitResult f = fit::Fit(p, WithCandidate(fit::PaperSpec(p), c), fit::FitOptions{});
    ASSERT_TRUE(f.summary.usable);
    const model::Model exported = runtime::PruneModel(f.model);
    const std::vector<int> chmap = fit::ModelChannelMap(p, exported);
    std::vector<double> in(chmap.size());
    double worst = 0.0;
    for (int g = 0; g < p.num_groups(); ++g) {
      for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
      in[model::kSlotX] = 0.0;  // the paper block vanishes at x = 0: what is left is the sensor's function
      worst = std::max(worst, std::abs(exported.Evaluate(in.data())));
    }
    std::printf("f3(temp_C): largest |dz| at x = 0 over the log's temperatures %.4f mm\n", worst);
    EXPECT_LT(worst, 0.5);
    return;
  }
  FAIL() << "no f3(temp_C) candidate";
}

}  // namespace
}  // namespace libfit::diag

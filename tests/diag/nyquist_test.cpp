// Six equally spaced directions: a base model a leave-one-direction-out fold
// can choose holds harmonics 0-2 of theta (5 functions; a sixth leaves a
// fold singular), so harmonic 3 as the directions see it, cos 3 (theta -
// theta_1), alternating in sign, is offered by the diagnosis: one function,
// so no null direction between the directions (its sine vanishes at all
// of them). Fewer, an odd number or unequally spaced directions get no such
// candidate, nor do eight (cos 4 is above the highest harmonic offered).
// End to end (the blind generator's dirs6 scenario, whose sag has a third
// harmonic): docs/validation.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "diag_case.hpp"
#include "libfit/diag/candidates.hpp"
#include "libfit/fit/identify.hpp"

namespace libfit::diag {
namespace {

// Pointers into cs: a temporary would leave them dangling.
std::vector<const Candidate*> Cosines(std::vector<Candidate>&&) = delete;
std::vector<const Candidate*> Cosines(const std::vector<Candidate>& cs) {
  std::vector<const Candidate*> out;
  for (const auto& c : cs)
    if (c.name.rfind("cos", 0) == 0) out.push_back(&c);
  return out;
}

TEST(Nyquist, SixDirectionsAreOfferedTheThirdHarmonicTheySee) {
  sim::Scenario s = test::BaseScenario(17);
  s.program.theta_deg = {-180.0, -120.0, -60.0, 0.0, 60.0, 120.0};
  const fit::FitProblem p = test::MakeProblem(s, 17);
  ASSERT_EQ(fit::DistinctLevels(p, p.FindChannel("theta_deg"), fit::kDirectionTolDeg), 6);
  const std::vector<Candidate> cs = BuildCandidates(p, CandidateOptions{});
  const auto cos = Cosines(cs);
  std::vector<std::string> names;
  for (const Candidate* c : cos) names.push_back(c->name);
  // Alone, times x, x^2 (the sag's shape, which no base model holds) and
  // x^3, times (1, z/zm) and x^2 z/zm.
  for (const char* want : {"cos3(theta)", "cos3(theta)*(x/xm)^1", "cos3(theta)*(x/xm)^2", "cos3(theta)*(x/xm)^3",
                           "cos3(theta)*(1,z/zm)", "cos3(theta)*(x/xm)^2*(z/zm)"})
    EXPECT_NE(std::find(names.begin(), names.end(), want), names.end()) << want;
  for (const Candidate* c : cos) {
    EXPECT_TRUE(c->compensable) << c->name;
    for (const auto& [var, b] : c->factors) {
      if (var != "theta_deg") continue;
      ASSERT_EQ(b.kind(), model::BasisKind::kCosine) << c->name;
      ASSERT_EQ(b.size(), 1);
      for (int k = 0; k < 6; ++k) {
        double v[1];
        b.Evaluate(-180.0 + 60.0 * k, v, nullptr);
        EXPECT_NEAR(v[0], k % 2 == 0 ? 1.0 : -1.0, 1e-12) << c->name << " at direction " << k;
      }
    }
  }
}

TEST(Nyquist, ADirectionAt180JitteringAcrossTheWrapIsOneDirection) {
  sim::Scenario s = test::BaseScenario(17);
  s.program.theta_deg = {-180.0, -120.0, -60.0, 0.0, 60.0, 120.0};
  fit::FitProblem p = test::MakeProblem(s, 17);
  const int ith = p.FindChannel("theta_deg");
  int flipped = 0;
  for (int g = 0; g < p.num_groups(); ++g) {
    double& th = p.channels[static_cast<std::size_t>(g) * p.channel_names.size() + static_cast<std::size_t>(ith)];
    if (std::abs(model::WrapDeg(th) + 180.0) < 0.01) th = (flipped++ % 2 == 0) ? 179.99 : -179.99;
  }
  ASSERT_GE(flipped, 2);
  const std::vector<Candidate> cs = BuildCandidates(p, CandidateOptions{});  // Cosines points into it
  const auto cos = Cosines(cs);
  ASSERT_FALSE(cos.empty());
  EXPECT_EQ(cos.front()->name.rfind("cos3(theta)", 0), 0u) << cos.front()->name;
}

TEST(Nyquist, FourFiveEightOrUnequallySpacedDirectionsGetNone) {
  for (const std::vector<double>& dirs :
       {std::vector<double>{-90.0, 0.0, 90.0, 180.0}, std::vector<double>{-180.0, -108.0, -36.0, 36.0, 108.0},
        std::vector<double>{-180.0, -120.0, -60.0, 0.0, 45.0, 120.0},
        // eight: their cos 4 is above the candidates' highest harmonic (3)
        std::vector<double>{-180.0, -135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0}}) {
    sim::Scenario s = test::BaseScenario(18);
    s.program.theta_deg = dirs;
    const fit::FitProblem p = test::MakeProblem(s, 18);
    ASSERT_EQ(fit::DistinctLevels(p, p.FindChannel("theta_deg"), fit::kDirectionTolDeg), static_cast<int>(dirs.size()));
    const std::vector<Candidate> cs = BuildCandidates(p, CandidateOptions{});
    EXPECT_TRUE(Cosines(cs).empty()) << dirs.size() << " directions";
  }
}

}  // namespace
}  // namespace libfit::diag

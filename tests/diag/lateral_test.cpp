// The lateral part of an axis' tilt (Candidate::lateral): the candidates of
// the rail T offer it beside the vertical-only lever, as horizontal blocks
// (model::Block::axis X and Y) of the right shape that are never compensable,
// and the compensation file's model (runtime::PruneModel) leaves them out
// without changing dz. The fit's use of such blocks is tested against
// central differences and an injected displacement in tests/fit; the whole
// loop on blind rail_roll in Validation.QuickLoopMeetsTargets.
#include <gtest/gtest.h>

#include <random>
#include <string>

#include "diag_case.hpp"
#include "libfit/diag/candidates.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "sweep.hpp"

namespace libfit::diag {
namespace {

TEST(Lateral, RailTiltCandidatesCarryTheirSidewaysMove) {
  const std::uint64_t seed = libfit::test::Seed() + 601;
  sim::Scenario s = test::BaseScenario(seed);
  s.program.T_mm = {0.0, 950.0, 1900.0, 2850.0, 3800.0, 4750.0, 5700.0};
  s.program.x_steps = 4;
  const fit::FitProblem p = test::MakeProblem(s, seed);
  const std::vector<Candidate> cands = BuildCandidates(p, CandidateOptions{});
  int with_lateral = 0;
  for (const Candidate& c : cands) {
    const bool lever3d = c.name.size() > 8 && c.name.compare(c.name.size() - 8, 8, "*lever3d") == 0;
    EXPECT_EQ(lever3d, !c.lateral.empty()) << c.name;
    if (!lever3d) continue;
    ++with_lateral;
    EXPECT_EQ(c.channels.front(), "T_mm");
    // The vertical part is the lever candidate of the same function.
    const std::string lever = c.name.substr(0, c.name.size() - 2);
    bool found = false;
    for (const Candidate& d : cands) found = found || (d.name == lever && d.factors.size() == c.factors.size());
    EXPECT_TRUE(found) << lever;
    ASSERT_EQ(c.lateral.size(), 2u);
    EXPECT_EQ(c.lateral[0].axis, model::kAxisX);
    EXPECT_EQ(c.lateral[1].axis, model::kAxisY);
    for (const auto& l : c.lateral) {
      // The candidate's function of T (its factors before the lever's x and
      // theta), times the reflector's height (1, z/zm).
      ASSERT_EQ(l.factors.size(), c.factors.size() - 1);
      for (std::size_t k = 0; k + 1 < l.factors.size(); ++k) {
        EXPECT_EQ(l.factors[k].first, "T_mm");
        EXPECT_EQ(l.factors[k].second.size(), c.factors[k].second.size());
      }
      EXPECT_EQ(l.factors.back().first, "z_mm");
      EXPECT_EQ(l.factors.back().second.size(), 2);
    }

    model::Model base = fit::PaperSpec(p);
    const model::Model m = WithCandidate(base, c);
    ASSERT_EQ(m.blocks().size(), base.blocks().size() + 3);
    const auto& v = m.blocks()[base.blocks().size()];
    EXPECT_EQ(v.axis, model::kAxisSag);
    EXPECT_TRUE(v.compensable);
    for (int a = 0; a < 2; ++a) {
      const auto& h = m.blocks()[base.blocks().size() + 1 + static_cast<std::size_t>(a)];
      EXPECT_EQ(h.axis, a == 0 ? model::kAxisX : model::kAxisY);
      EXPECT_FALSE(h.compensable);
      EXPECT_EQ(h.name, LateralBlockName(c, c.lateral[static_cast<std::size_t>(a)]));
      EXPECT_EQ(h.name, c.name + (a == 0 ? "[x]" : "[y]"));
    }
    // Random coefficients: the exported model has no horizontal block and the same dz.
    model::Model mc = m;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> N(0.0, 1e-3);
    for (double& x : mc.coefficients()) x = N(rng);
    const model::Model exported = runtime::PruneModel(mc);
    EXPECT_FALSE(exported.HasHorizontal());
    EXPECT_EQ(exported.blocks().size(), base.blocks().size() + 1);
    const std::vector<int> chmap = fit::ModelChannelMap(p, mc), emap = fit::ModelChannelMap(p, exported);
    for (int g = 0; g < p.num_groups(); g += 5) {
      std::vector<double> in(chmap.size()), ein(emap.size());
      for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
      for (std::size_t k = 0; k < emap.size(); ++k) ein[k] = p.channel(g, emap[k]);
      // Evaluate, not EvaluateCompensable: the horizontal blocks are not in dz at all.
      EXPECT_NEAR(exported.Evaluate(ein.data()), mc.Evaluate(in.data()), 1e-12);
    }
  }
  EXPECT_GE(with_lateral, 3);  // f1..f6 of seven T levels
}

}  // namespace
}  // namespace libfit::diag

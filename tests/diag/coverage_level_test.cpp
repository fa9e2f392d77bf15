// The verdict's coverage checks every level of a categorical channel of the
// compensation (an indicator factor: fork, arm, payload class) at every
// measured direction. Arm 1 of a two-arm log with its rows at theta 90 deg
// invalid (its line of sight blocked there) is exported at theta 90 with the
// shape the other arm shows: not determined, named in the message and the
// next step, although the fit's covariance is as small as with every row.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "diag_case.hpp"
#include "libfit/diag/verdict.hpp"
#include "libfit/fit/noise.hpp"

namespace libfit::diag {
namespace {

Verdict VerdictOf(bool block_arm1_at_90, fit::FitProblem* problem_out) {
  sim::Scenario s = test::BaseScenario(41);
  s.program.passes = {sim::Pass{0.0, 0}, sim::Pass{0.0, 1}};
  s.effects.arm.enabled = true;
  s.effects.arm.scale = {1.0, 1.05};
  sim::SimOutput out = sim::Simulate(s, 41);
  const std::vector<double>* arm_id = out.log.Find("arm_id");
  EXPECT_NE(arm_id, nullptr);
  if (block_arm1_at_90 && arm_id)
    for (std::size_t i = 0; i < out.log.size(); ++i)
      if (std::abs(model::WrapDeg(out.log.theta_deg[i] - 90.0)) < 0.5 && (*arm_id)[i] == 1.0) {
        out.log.valid[i] = 0;
        out.log.X_mm[i] = out.log.Y_mm[i] = out.log.Z_mm[i] = std::nan("");
      }
  prep::AddDerivedChannels(out.log);
  std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(out.log, prep::ClassifyOptions{})};
  const fit::FitProblem p = fit::MakeFitProblem({out.log}, cls, fit::GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  // The paper's model plus the arm's own sag level, as the diagnosis adds it.
  model::Model spec = fit::PaperSpec(p);
  model::Block arm{"levels(arm_id)*(x/xm)^2",
                   {{spec.AddVariable("arm_id"), model::Basis::Indicator({1.0})},
                    {model::kSlotX, model::Basis::Power({2}, p.x_max_mm)}},
                   true, 0, 0};
  spec.AddBlock(arm);
  const fit::ModelFit m = fit::FitModel(p, spec, "paper+arm", fit::PipelineOptions{});
  EXPECT_TRUE(m.fit.summary.usable);
  const fit::NoiseFloor nf = fit::EstimateNoiseFloor(p, m.fit);
  *problem_out = p;
  return MakeVerdict(p, m, nf, fit::PipelineOptions{}.fit, {}, VerdictOptions{});
}

TEST(CoverageLevel, AnArmNotMeasuredAtADirectionIsNotDetermined) {
  fit::FitProblem p;
  const Verdict v = VerdictOf(true, &p);
  ASSERT_TRUE(v.coverage.computed);
  // Independent count: the directions each arm was measured at.
  const int ia = p.FindChannel("arm_id");
  std::set<long> all, arm1;
  for (int g = 0; g < p.num_groups(); ++g) {
    const long th = std::lround(model::WrapDeg(p.groups[static_cast<std::size_t>(g)].theta_deg));
    all.insert(th);
    if (p.channel(g, ia) == 1.0) arm1.insert(th);
  }
  ASSERT_EQ(all.size(), 4u);
  ASSERT_EQ(arm1.size(), 3u);
  ASSERT_EQ(arm1.count(90), 0u);
  EXPECT_EQ(v.coverage.level_channel, "arm_id");
  EXPECT_EQ(v.coverage.level_value, 1.0);
  ASSERT_EQ(v.coverage.level_missing_theta_deg.size(), 1u);
  EXPECT_NEAR(v.coverage.level_missing_theta_deg[0], 90.0, 1e-6);
  EXPECT_EQ(v.coverage.level_measured_theta_deg.size(), 3u);
  EXPECT_FALSE(v.coverage.determined);
  EXPECT_NE(v.message.find("extrapolated for arm_id = 1 at theta 90.0 deg"), std::string::npos) << v.message;
  if (v.explained) {
    EXPECT_NE(v.next_step.find("arm_id = 1 at theta 90.0 deg"), std::string::npos) << v.next_step;
  }
  const nlohmann::json j = ToJson(v);
  EXPECT_EQ(j["coverage"]["level_reach"]["channel"], "arm_id");
  EXPECT_EQ(j["coverage"]["determined"], false);
}

TEST(CoverageLevel, EveryArmAtEveryDirectionIsNotFlagged) {
  fit::FitProblem p;
  const Verdict v = VerdictOf(false, &p);
  ASSERT_TRUE(v.coverage.computed);
  EXPECT_TRUE(v.coverage.level_channel.empty());
  EXPECT_TRUE(ToJson(v)["coverage"]["level_reach"].is_null());
  // Determined as the covariance and the x reach say, not by the arm.
  EXPECT_EQ(v.coverage.determined, v.coverage.max_dz_sigma_mm <= v.coverage.limit_mm && v.coverage.x_extrapolation <= 2.0);
}

}  // namespace
}  // namespace libfit::diag

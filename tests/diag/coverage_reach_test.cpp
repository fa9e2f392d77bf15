// The verdict's coverage counts how far in x each measured direction was
// measured. A direction the tracker saw only at short x (the rows beyond
// 1100 mm at theta 90 deg marked invalid, as a blocked line of sight
// leaves them) is exported up to the log's x max by extrapolating the
// sag's (x/xm)^2 shape, which multiplies any misfit there by (3.0)^2 and
// more: not determined, whatever the covariance says, and the message and
// next step name the direction and the x it reached. The same log with every
// row kept reaches the end at every direction.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "diag_case.hpp"
#include "libfit/diag/verdict.hpp"
#include "libfit/fit/noise.hpp"

namespace libfit::diag {
namespace {

Verdict VerdictOf(bool block_long_x_at_90, double max_x_extrapolation, fit::FitProblem* problem_out = nullptr) {
  const sim::Scenario s = test::BaseScenario(31);
  sim::SimOutput out = sim::Simulate(s, 31);
  if (block_long_x_at_90)
    for (std::size_t i = 0; i < out.log.size(); ++i)
      if (std::abs(model::WrapDeg(out.log.theta_deg[i] - 90.0)) < 0.5 && out.log.x_mm[i] > 1100.0) {
        out.log.valid[i] = 0;
        out.log.X_mm[i] = out.log.Y_mm[i] = out.log.Z_mm[i] = std::nan("");
      }
  prep::AddDerivedChannels(out.log);
  std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(out.log, prep::ClassifyOptions{})};
  const fit::FitProblem p = fit::MakeFitProblem({out.log}, cls, fit::GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  const fit::PipelineResult r = fit::RunFit(p, fit::PipelineOptions{});
  EXPECT_TRUE(r.final_fit.fit.summary.usable);
  const fit::NoiseFloor nf = fit::EstimateNoiseFloor(p, r.final_fit.fit);
  VerdictOptions vo;
  vo.max_x_extrapolation = max_x_extrapolation;
  if (problem_out) *problem_out = p;
  return MakeVerdict(p, r.final_fit, nf, fit::PipelineOptions{}.fit, {}, vo);
}

TEST(CoverageReach, ADirectionMeasuredOnlyAtShortXIsNotDetermined) {
  fit::FitProblem p;
  const Verdict v = VerdictOf(true, 2.0, &p);
  ASSERT_TRUE(v.coverage.computed);
  // Independent count of the reach from the problem's groups.
  double reach90 = 0.0, xmax = 0.0;
  for (int g = 0; g < p.num_groups(); ++g) {
    const double x = p.channel(g, p.FindChannel("x_mm"));
    xmax = std::max(xmax, x);
    if (std::abs(model::WrapDeg(p.groups[static_cast<std::size_t>(g)].theta_deg - 90.0)) < 0.5) reach90 = std::max(reach90, x);
  }
  ASSERT_LE(reach90, 1100.0);
  ASSERT_GT(xmax, 3000.0);
  EXPECT_NEAR(std::abs(model::WrapDeg(v.coverage.x_extrapolation_theta_deg - 90.0)), 0.0, 0.5);
  EXPECT_NEAR(v.coverage.x_measured_max_mm, reach90, 1e-6);
  EXPECT_NEAR(v.coverage.x_envelope_max_mm, p.ranges.at("x_mm").second, 1e-9);
  EXPECT_NEAR(v.coverage.x_extrapolation, p.ranges.at("x_mm").second / reach90, 1e-9);
  EXPECT_FALSE(v.coverage.determined);
  EXPECT_NE(v.message.find("extrapolated at theta 90.0 deg"), std::string::npos) << v.message;
  EXPECT_NE(v.next_step.find("theta 90.0 deg out to x " + std::to_string(static_cast<int>(std::lround(v.coverage.x_envelope_max_mm))) + " mm"),
            std::string::npos)
      << v.next_step;
  const nlohmann::json j = ToJson(v);
  EXPECT_EQ(j["coverage"]["x_reach"]["limit"].get<double>(), 2.0);
  EXPECT_FALSE(j["coverage"]["determined"].get<bool>());
  // With a looser limit the same log is determined: its covariance alone
  // calls the extrapolated direction well determined.
  const Verdict loose = VerdictOf(true, 1.01 * v.coverage.x_extrapolation);
  EXPECT_LE(loose.coverage.max_dz_sigma_mm, loose.coverage.limit_mm);
  EXPECT_TRUE(loose.coverage.determined) << loose.message;
}

TEST(CoverageReach, EveryDirectionMeasuredToTheEndIsNotExtrapolated) {
  fit::FitProblem p;
  const Verdict v = VerdictOf(false, 2.0, &p);
  ASSERT_TRUE(v.coverage.computed);
  EXPECT_NEAR(v.coverage.x_extrapolation, 1.0, 0.01);
  EXPECT_EQ(v.message.find("extrapolated"), std::string::npos) << v.message;
  // The direction reported is a measured one, with what it reached.
  EXPECT_NEAR(v.coverage.x_measured_max_mm, v.coverage.x_envelope_max_mm / v.coverage.x_extrapolation, 1e-9);
  EXPECT_GT(v.coverage.x_measured_max_mm, 0.5 * p.ranges.at("x_mm").second);
  bool measured = false;
  for (const auto& g : p.groups)
    measured = measured || std::abs(model::WrapDeg(g.theta_deg - v.coverage.x_extrapolation_theta_deg)) < 0.05;
  EXPECT_TRUE(measured) << v.coverage.x_extrapolation_theta_deg;
}

// One direction across the wrap: the groups at 180 deg logged as 179.99
// (long x) and -179.99 (short x) are one direction that reaches the end.
TEST(CoverageReach, ADirectionAcrossTheWrapIsOneDirection) {
  const sim::Scenario s = test::BaseScenario(31);
  sim::SimOutput out = sim::Simulate(s, 31);
  prep::AddDerivedChannels(out.log);
  std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(out.log, prep::ClassifyOptions{})};
  fit::FitProblem p = fit::MakeFitProblem({out.log}, cls, fit::GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  const fit::PipelineResult r = fit::RunFit(p, fit::PipelineOptions{});
  ASSERT_TRUE(r.final_fit.fit.summary.usable);
  const int ix = p.FindChannel("x_mm"), ith = p.FindChannel("theta_deg");
  int shortx = 0, longx = 0;
  for (int g = 0; g < p.num_groups(); ++g) {
    auto& gr = p.groups[static_cast<std::size_t>(g)];
    if (std::abs(model::WrapDeg(gr.theta_deg + 180.0)) > 0.01) continue;
    const bool is_short = p.channel(g, ix) < 1200.0;
    gr.theta_deg = is_short ? -179.99 : 179.99;
    p.channels[static_cast<std::size_t>(g) * p.channel_names.size() + static_cast<std::size_t>(ith)] = gr.theta_deg;
    (is_short ? shortx : longx)++;
  }
  ASSERT_GT(shortx, 0);
  ASSERT_GT(longx, 0);
  const fit::NoiseFloor nf = fit::EstimateNoiseFloor(p, r.final_fit.fit);
  const Verdict v = MakeVerdict(p, r.final_fit, nf, fit::PipelineOptions{}.fit, {}, VerdictOptions{});
  ASSERT_TRUE(v.coverage.computed);
  EXPECT_LT(v.coverage.x_extrapolation, 1.5) << "theta " << v.coverage.x_extrapolation_theta_deg << " reached only "
                                             << v.coverage.x_measured_max_mm << " mm";
}

TEST(CoverageReach, OptionIsChecked) {
  VerdictOptions o;
  o.max_x_extrapolation = 0.9;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_NE(why.find("max_x_extrapolation"), std::string::npos);
}

}  // namespace
}  // namespace libfit::diag

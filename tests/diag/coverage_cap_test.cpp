// The verdict's coverage finds the largest exported |dz| over the envelope
// grid and compares it with the runtime's cap (runtime::CompensatorOptions::
// max_abs_dz_mm, 50 mm): beyond it a controller applies the cap, not the
// model, so the compensation is not what the report describes. The paper
// model's ~18 mm sag is well inside; the same model with its coefficients
// scaled by 3.5 (dz is linear in them) reaches ~63 mm and is not determined.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "diag_case.hpp"
#include "libfit/diag/verdict.hpp"
#include "libfit/fit/noise.hpp"
#include "libfit/runtime/compensator.hpp"

namespace libfit::diag {
namespace {

TEST(CoverageCap, LargestExportedDzAgainstTheRuntimeCap) {
  const sim::Scenario s = test::BaseScenario(37);
  const fit::FitProblem p = test::MakeProblem(s, 37);
  fit::ModelFit m = fit::FitModel(p, fit::PaperSpec(p), "paper", fit::PipelineOptions{});
  ASSERT_TRUE(m.fit.summary.usable);
  const fit::NoiseFloor nf = fit::EstimateNoiseFloor(p, m.fit);
  const Verdict v = MakeVerdict(p, m, nf, fit::PipelineOptions{}.fit, {}, VerdictOptions{});
  ASSERT_TRUE(v.coverage.computed);
  EXPECT_EQ(v.coverage.dz_cap_mm, runtime::CompensatorOptions{}.max_abs_dz_mm);
  // Independent: the model at every measured group's pose; the grid spans
  // the measured z and x ranges at the measured directions, so its largest
  // |dz| is at least that, and the sag's largest is at a corner the groups reach.
  const int iz = p.FindChannel("z_mm"), ix = p.FindChannel("x_mm");
  double at_groups = 0.0;
  std::vector<double> in(static_cast<std::size_t>(m.fit.model.num_variables()), 0.0);
  for (int g = 0; g < p.num_groups(); ++g) {
    in[model::kSlotZ] = p.channel(g, iz);
    in[model::kSlotX] = p.channel(g, ix);
    in[model::kSlotTheta] = p.groups[static_cast<std::size_t>(g)].theta_deg;
    at_groups = std::max(at_groups, std::abs(m.fit.model.EvaluateCompensable(in.data())));
  }
  ASSERT_GT(at_groups, 10.0);
  EXPECT_TRUE(v.coverage.determined) << v.message;
  EXPECT_GE(v.coverage.max_abs_dz_mm, at_groups * (1.0 - 1e-9));
  EXPECT_LE(v.coverage.max_abs_dz_mm, 1.05 * at_groups);
  EXPECT_NEAR(v.coverage.max_abs_dz_x_mm, p.ranges.at("x_mm").second, 1e-6);
  EXPECT_EQ(v.message.find("beyond the runtime's cap"), std::string::npos) << v.message;
  EXPECT_EQ(ToJson(v)["coverage"]["max_abs_dz"]["cap_mm"], 50.0);

  // dz is linear in the paper's coefficients: scaled, its largest scales.
  for (double& c : m.fit.model.coefficients()) c *= 3.5;
  const Verdict w = MakeVerdict(p, m, nf, fit::PipelineOptions{}.fit, {}, VerdictOptions{});
  ASSERT_TRUE(w.coverage.computed);
  EXPECT_NEAR(w.coverage.max_abs_dz_mm, 3.5 * v.coverage.max_abs_dz_mm, 1e-9 * w.coverage.max_abs_dz_mm);
  ASSERT_GT(w.coverage.max_abs_dz_mm, w.coverage.dz_cap_mm);
  EXPECT_FALSE(w.coverage.determined);
  EXPECT_NE(w.message.find("beyond the runtime's cap of 50.0000 mm"), std::string::npos) << w.message;
  EXPECT_EQ(ToJson(w)["coverage"]["determined"], false);
}

}  // namespace
}  // namespace libfit::diag

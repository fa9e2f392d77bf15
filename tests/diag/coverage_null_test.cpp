// The verdict's coverage counts what a rank-deficient fit cannot identify.
// A sensor that is constant per tracker station (probe_C: 20 degC while
// station 0 measures, 21 degC at station 1, to 1e-6 degC) makes a compensable term linear
// in it trade exactly against the stations' vertical offsets. The
// covariance's pseudo-inverse gives that combination no variance, and at the
// sensor's mean the term is a constant (the gauge), so a grid at the mean
// sees nothing; at the sensor's ends dz is whatever the solver left there.
// Second method: two fits started apart along the term fit the data alike
// and export different dz at the sensor's ends.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "diag_case.hpp"
#include "libfit/diag/candidates.hpp"
#include "libfit/diag/verdict.hpp"
#include "libfit/fit/noise.hpp"

namespace libfit::diag {
namespace {

fit::FitProblem ProbeProblem() {
  const sim::Scenario s = test::BaseScenario(5);
  sim::SimOutput out = sim::Simulate(s, 5);
  io::Channel probe{"probe_C", {}};
  for (std::size_t i = 0; i < out.log.size(); ++i)
    probe.values.push_back(20.0 + (out.log.station.empty() ? 0 : out.log.station[i]) +
                           1e-7 * static_cast<double>(i % 7));  // a hair from exact: the covariance still computes
  out.log.extra.push_back(probe);
  prep::AddDerivedChannels(out.log);
  std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(out.log, prep::ClassifyOptions{})};
  return fit::MakeFitProblem({out.log}, cls, fit::GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
}

TEST(CoverageNull, TermTradingAgainstTheStationsIsNotDetermined) {
  const fit::FitProblem p = ProbeProblem();
  ASSERT_GE(p.FindChannel("probe_C"), 0);
  fit::PipelineOptions po;
  const fit::PipelineResult base = fit::RunFit(p, po);
  Candidate c;
  c.name = "probe";
  c.kind = "offset";
  c.channels = {"probe_C"};
  c.factors = {{"probe_C", model::Basis::Power({1}, 21.0)}};
  const model::Model spec = WithCandidate(base.final_fit.spec, c);
  fit::FitResult a = fit::Fit(p, spec, po.fit, &base.final_fit.fit);
  ASSERT_TRUE(a.summary.usable) << a.summary.message;
  ASSERT_LT(a.observability.rank, static_cast<int>(a.parameter_names.size())) << "the probe must be collinear";
  ASSERT_GT(a.coefficient_null_directions.cols(), 0);

  fit::ModelFit mf;
  mf.name = "probe";
  mf.spec = spec;
  mf.fit = a;
  mf.holdout = fit::CrossValidate(p, spec, po.fit, a, po.holdout);
  const fit::NoiseFloor nf = fit::EstimateNoiseFloor(p, a);
  const Verdict v = MakeVerdict(p, mf, nf, po.fit, {}, VerdictOptions{});
  EXPECT_TRUE(v.coverage.computed);
  EXPECT_FALSE(v.coverage.determined) << ToJson(v).dump(1);
  EXPECT_GT(v.coverage.max_null_dz_mm, 1.0);  // unconstrained: nothing bounds it
  EXPECT_NE(v.message.find("not identifiable"), std::string::npos) << v.message;

  // The same model without the probe: full rank, nothing left out.
  EXPECT_EQ(base.final_fit.fit.coefficient_null_directions.cols(), 0);

  // Second method: start the probe's coefficient 1 mm away; the data are
  // fitted alike, dz at the probe's ends is not.
  fit::FitResult start = a;
  const int k = start.model.blocks().back().offset;
  start.model.coefficients()[static_cast<std::size_t>(k)] += 1.0;
  const fit::FitResult b = fit::Fit(p, spec, po.fit, &start);
  ASSERT_TRUE(b.summary.usable);
  EXPECT_NEAR(b.summary.chi2, a.summary.chi2, 1e-6 * a.summary.chi2 + 1e-9);
  const int iv = a.model.FindVariable("probe_C");
  ASSERT_GE(iv, 0);
  std::vector<double> in(static_cast<std::size_t>(a.model.num_variables()), 0.0);
  in[model::kSlotZ] = 1000.0;
  in[model::kSlotX] = 3000.0;
  auto dz_at = [&](const fit::FitResult& r, double probe) {
    in[static_cast<std::size_t>(iv)] = probe;
    return r.model.EvaluateCompensable(in.data());
  };
  // Differences between the sensor's ends remove the gauge (a constant).
  const double ends_a = dz_at(a, 21.0) - dz_at(a, 20.0), ends_b = dz_at(b, 21.0) - dz_at(b, 20.0);
  EXPECT_GT(std::abs(ends_a - ends_b), 0.01) << "the probe's term moved " << ends_a << " vs " << ends_b << " mm";
}

}  // namespace
}  // namespace libfit::diag

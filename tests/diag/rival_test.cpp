// A rival explanation the log cannot tell from the one chosen: a warm-up
// drift followed by the temperature sensor temp_C, and a second sensor,
// cab_temp_C, that reads the same temperature through the whole log (two
// sensors on one casting). Either sensor explains the drift equally well,
// but in operation they can read differently, and the two compensations
// then differ by the drift's slope times that difference: not determined,
// with the rival named and the difference at the ends of the sensors'
// ranges. Without the second sensor there is no rival.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "diag_case.hpp"
#include "libfit/diag/verdict.hpp"
#include "libfit/fit/noise.hpp"

namespace libfit::diag {
namespace {

constexpr double kMmPerC = 0.05;  // the drift's slope (Effects::Drift::mm_per_C)

struct Case {
  fit::FitProblem problem;
  DiagnosisResult diag;
  Verdict verdict;
};

Case RunCase(bool second_sensor, double rival_max_z = DiagnosisOptions{}.rival_max_z) {
  sim::Scenario s = test::BaseScenario(53);
  s.write_channels = {"temp_C"};
  s.effects.drift.enabled = true;
  s.effects.drift.tau_s = 500.0;
  s.effects.drift.mm_per_C = kMmPerC;
  sim::SimOutput out = sim::Simulate(s, 53);
  if (second_sensor) {
    const std::vector<double>* t = out.log.Find("temp_C");
    EXPECT_NE(t, nullptr);
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(0.0, 0.01);  // C: its own sensor noise
    std::vector<double> cab(*t);
    for (double& v : cab) v += noise(rng);
    out.log.extra.push_back({"cab_temp_C", cab});
    out.log.header.push_back("cab_temp_C");
  }
  prep::AddDerivedChannels(out.log);
  std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(out.log, prep::ClassifyOptions{})};
  Case c;
  c.problem = fit::MakeFitProblem({out.log}, cls, fit::GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  const fit::ModelFit base = fit::FitModel(c.problem, fit::PaperSpec(c.problem), "paper", fit::PipelineOptions{});
  DiagnosisOptions o;
  o.rival_max_z = rival_max_z;
  c.diag = Diagnose(c.problem, base, o);
  const fit::NoiseFloor nf = fit::EstimateNoiseFloor(c.problem, c.diag.final_fit.fit);
  c.verdict = MakeVerdict(c.problem, c.diag.final_fit, nf, fit::PipelineOptions{}.fit, {}, VerdictOptions{}, c.diag.rivals);
  return c;
}

bool OnSensor(const std::string& name, const std::string& sensor) { return name.find(sensor) != std::string::npos; }

TEST(Rival, TwoSensorsReadingTheSameTemperatureAreNotDetermined) {
  const Case c = RunCase(true);
  ASSERT_FALSE(c.diag.effects.empty());
  const std::string chosen = c.diag.effects.front().candidate.name;
  const bool on_temp = OnSensor(chosen, "(temp_C"), on_cab = OnSensor(chosen, "cab_temp_C");
  ASSERT_TRUE(on_temp || on_cab) << chosen;
  const Coverage::Rival& r = c.verdict.coverage.rival;
  ASSERT_FALSE(r.effect.empty()) << c.verdict.message;
  EXPECT_EQ(r.effect, chosen);
  EXPECT_TRUE(OnSensor(r.rival, on_temp ? "cab_temp_C" : "(temp_C")) << r.rival;
  EXPECT_LT(r.z, DiagnosisOptions{}.rival_max_z);
  EXPECT_FALSE(c.verdict.coverage.determined);
  EXPECT_NE(c.verdict.message.find("the log fits a rival as well: '" + r.rival + "'"), std::string::npos) << c.verdict.message;
  // Closed form: on the grid one sensor moves to an end of its range while
  // the other stays at its mean, so the two models differ by the slope times
  // (end - mean); the four one-sensor slices cancel in the gauge's constant
  // and have no plane. The largest is at the end farther from the mean.
  const int it = c.problem.FindChannel("temp_C");
  double mean = 0.0;
  int n = 0;
  for (int g = 0; g < c.problem.num_groups(); ++g)
    if (c.diag.final_fit.fit.residuals[static_cast<std::size_t>(g)].active) mean += c.problem.channel(g, it), ++n;
  mean /= n;
  const auto range = c.problem.ranges.at("temp_C");
  const double expected_mm = kMmPerC * std::max(range.second - mean, mean - range.first);
  std::printf("  chosen '%s', rival '%s' (z %.2f): max difference %.4f mm, closed form %.4f mm\n", chosen.c_str(),
              r.rival.c_str(), r.z, r.max_diff_mm, expected_mm);
  EXPECT_NEAR(r.max_diff_mm, expected_mm, 0.25 * expected_mm) << "range " << range.first << " .. " << range.second;
  EXPECT_GT(r.max_diff_mm, VerdictOptions{}.coverage_limit_mm);
  const nlohmann::json j = ToJson(c.verdict);
  EXPECT_EQ(j["coverage"]["rival"]["rival"], r.rival);
  EXPECT_EQ(j["coverage"]["determined"], false);
  EXPECT_EQ(c.diag.diagnosis_json["rivals"].size(), c.diag.rivals.size());
}

// The drift over time explains the same log as well, but t_s is no rival:
// the selection ranks it below the sensor and it does not recur in operation.
TEST(Rival, OneSensorHasNoRival) {
  const Case c = RunCase(false);
  ASSERT_FALSE(c.diag.effects.empty());
  bool t_s_accepted = false;
  for (const auto& h : c.diag.diagnosis_json["rounds"][0]["holdouts"])
    t_s_accepted = t_s_accepted || (h["accepted"].get<bool>() && OnSensor(h["name"].get<std::string>(), "(t_s)"));
  EXPECT_TRUE(t_s_accepted) << "the exclusion of t_s is not exercised";
  EXPECT_TRUE(c.diag.rivals.empty());
  EXPECT_TRUE(c.verdict.coverage.rival.effect.empty()) << c.verdict.message;
  EXPECT_TRUE(ToJson(c.verdict)["coverage"]["rival"].is_null());
  EXPECT_TRUE(c.verdict.coverage.determined) << c.verdict.message;
}

// Off, the same two-sensor log is determined: the rival is what the first
// test's verdict turns on.
TEST(Rival, OffWithZeroMaxZ) {
  const Case c = RunCase(true, 0.0);
  EXPECT_TRUE(c.diag.rivals.empty());
  EXPECT_TRUE(c.verdict.coverage.rival.effect.empty());
  EXPECT_TRUE(c.verdict.coverage.determined) << c.verdict.message;
}

}  // namespace
}  // namespace libfit::diag

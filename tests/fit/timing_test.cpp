// The time base and the settle window in the fit, against simulated truth:
//  - the same program at 50 Hz, at 800 Hz with 1 ms stamps and at 1000 Hz
//    gives the same dwell groups (within a few) and deltas that agree within
//    their standard errors;
//  - a lightly damped fork (zeta 0.03) gets a longer settle window and a
//    warning, and its deltas come closer to the truth than with the fixed 1.5 s.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/model/paper.hpp"
#include "sim_case.hpp"
#include "sweep.hpp"

namespace libfit::fit {
namespace {

struct RateRun {
  FitProblem problem;
  FitResult fit;
};

RateRun FitAt(const sim::Scenario& s, std::uint64_t seed, double quantum_s, const prep::ClassifyOptions& co = {}) {
  sim::SimOutput out = sim::Simulate(s, seed);
  if (quantum_s > 0)
    for (double& t : out.log.t_s) t = std::round(t / quantum_s) * quantum_s;
  prep::AddDerivedChannels(out.log);
  prep::ClassifySummary cs;
  const auto cls = prep::ClassifySamples(out.log, co, &cs);
  RateRun r;
  r.problem = MakeFitProblem({out.log}, {cls}, GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  SetClassification(&r.problem, {cs});
  r.fit = Fit(r.problem, PaperSpec(r.problem), FitOptions{});
  return r;
}

// A short program (12 (z, theta) cells, arm out and back in 3 steps) so the
// 1 kHz logs stay small.
sim::Scenario ShortProgram(std::uint64_t seed, double rate_hz) {
  sim::Scenario s = test::TestScenario(seed);
  s.program.z_mm = {0.0, 0.5 * s.robot.z_max_mm, s.robot.z_max_mm};
  s.program.x_steps = 3;
  s.program.dwell_s = 3.5;
  s.program.station_change_s = 5.0;
  s.program.sample_rate_hz = rate_hz;
  return s;
}

TEST(FitTiming, SameGroupsAndDeltasAtAnyRate) {
  const std::uint64_t seed = libfit::test::Seed() + 61;
  struct Case {
    double rate_hz, quantum_s;
  } cases[] = {{50.0, 0.0}, {800.0, 1e-3}, {1000.0, 0.0}};
  std::vector<RateRun> runs;
  for (const Case& c : cases) runs.push_back(FitAt(ShortProgram(seed, c.rate_hz), seed, c.quantum_s));
  const sim::Scenario truth = ShortProgram(seed, 50.0);
  for (std::size_t k = 0; k < runs.size(); ++k) {
    const RateRun& r = runs[k];
    ASSERT_TRUE(r.fit.summary.usable) << r.fit.summary.message;
    const prep::ClassifySummary& cs = r.problem.counts.classification.at(0);
    std::printf("%.0f Hz (quantum %.3g s): period %.6g s, %d groups, %zu relock rows, %zu breaks, settle %.3f s (%s)\n",
                cases[k].rate_hz, cs.time_base.quantum_s, cs.time_base.period_s, r.problem.num_groups(), cs.relock,
                cs.beam_breaks, cs.settle.window_s, cs.settle.basis.c_str());
    EXPECT_NEAR(cs.time_base.period_s, 1.0 / cases[k].rate_hz, 1e-3 / cases[k].rate_hz);
    EXPECT_TRUE(r.problem.counts.warnings.empty()) << r.problem.counts.warnings.front();
    EXPECT_LE(cs.relock, 3 * cs.beam_breaks);  // re-lock rows only after real breaks
    EXPECT_NEAR(r.problem.num_groups(), runs[0].problem.num_groups(), 3) << cases[k].rate_hz;
    EXPECT_NEAR(cs.settle.window_s, runs[0].problem.counts.classification[0].settle.window_s, 0.3);
    const model::Deltas d = model::PaperDeltas(r.fit.model);
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 4; ++j) {
        const double t = truth.robot.deltas_mm[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
        EXPECT_LE(std::abs(d[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] - t),
                  4.0 * r.fit.CoefficientStdError(i * 4 + j))
            << cases[k].rate_hz << " Hz delta_" << i + 1 << j + 1;
      }
  }
  // Pairwise: the deltas agree within their combined standard errors.
  for (std::size_t a = 0; a < runs.size(); ++a)
    for (std::size_t b = a + 1; b < runs.size(); ++b) {
      const model::Deltas da = model::PaperDeltas(runs[a].fit.model), db = model::PaperDeltas(runs[b].fit.model);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 4; ++j) {
          const double sa = runs[a].fit.CoefficientStdError(i * 4 + j), sb = runs[b].fit.CoefficientStdError(i * 4 + j);
          EXPECT_LE(std::abs(da[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] -
                             db[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)]),
                    3.0 * std::hypot(sa, sb))
              << cases[a].rate_hz << " vs " << cases[b].rate_hz << " Hz delta_" << i + 1 << j + 1;
        }
    }
}

double DeltaRmsError(const sim::Scenario& s, const FitResult& r) {
  const model::Deltas d = model::PaperDeltas(r.model);
  double ss = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      const double e = d[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] -
                       s.robot.deltas_mm[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      ss += e * e;
    }
  return std::sqrt(ss / 12.0);
}

TEST(FitTiming, LightlyDampedForkGetsItsSettleWindow) {
  const std::uint64_t seed = libfit::test::Seed() + 62;
  sim::Scenario s = test::TestScenario(seed);
  s.robot.vibration.damping = 0.03;
  s.program.sample_rate_hz = 25.0;
  const RateRun data = FitAt(s, seed, 0.0);
  prep::ClassifyOptions fixed;
  fixed.settle_from_data = false;
  const RateRun old = FitAt(s, seed, 0.0, fixed);
  ASSERT_TRUE(data.fit.summary.usable && old.fit.summary.usable);
  const prep::SettleEstimate& e = data.problem.counts.classification[0].settle;
  // zeta omega = 0.03 x 2 pi 3 Hz = 0.565 1/s; the 4 s dwells are too short.
  EXPECT_NEAR(e.decay_per_s, 0.03 * 2 * M_PI * 3.0, 0.15);
  EXPECT_EQ(e.basis, "dwell-limited");
  EXPECT_GT(e.needed_s, s.program.dwell_s);
  EXPECT_GT(e.window_s, 2.5);
  ASSERT_FALSE(data.problem.counts.warnings.empty());
  EXPECT_NE(data.problem.counts.warnings[0].find("shorter than the structure needs"), std::string::npos);
  const double err_data = DeltaRmsError(s, data.fit), err_fixed = DeltaRmsError(s, old.fit);
  std::printf("zeta 0.03: window %.2f s (needed %.2f s): delta rms error %.4f mm; fixed 1.5 s: %.4f mm\n", e.window_s,
              e.needed_s, err_data, err_fixed);
  EXPECT_LT(err_data, 0.5 * err_fixed);
}

TEST(FitTiming, ImplausibleAccountingWarns) {
  const std::uint64_t seed = libfit::test::Seed() + 63;
  const sim::Scenario s = ShortProgram(seed, 50.0);
  sim::SimOutput out = sim::Simulate(s, seed);
  // A logger that drops 3 rows in every 50: real gaps, each followed by re-lock rows.
  io::Log log = out.log;
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < log.size(); ++i)
    if (i % 50 < 47) keep.push_back(i);
  auto pick = [&](auto& v) {
    if (v.size() != out.log.size()) return;
    auto w = v;
    v.clear();
    for (std::size_t i : keep) v.push_back(w[i]);
  };
  pick(log.t_s), pick(log.z_mm), pick(log.theta_deg), pick(log.x_mm), pick(log.T_mm), pick(log.X_mm);
  pick(log.Y_mm), pick(log.Z_mm), pick(log.station), pick(log.valid), pick(log.comp_mm), pick(log.line);
  for (auto& c : log.extra) pick(c.values);
  // Encoder noise of 1 um on z and a pose tolerance below it: every row its own group.
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> enc(-1, 1);
  for (double& z : log.z_mm) z += 1e-3 * enc(rng);
  prep::AddDerivedChannels(log);
  prep::ClassifySummary cs;
  const auto cls = prep::ClassifySamples(log, prep::ClassifyOptions{}, &cs);
  GroupingOptions go;
  go.pose_tol_mm = 1e-4;
  FitProblem p = MakeFitProblem({log}, {cls}, go, s.robot.x_max_mm, s.robot.z_max_mm);
  SetClassification(&p, {cs});
  const double measured = static_cast<double>(cs.total - cs.no_measurement);
  ASSERT_GT(static_cast<double>(cs.relock), kMaxRelockFraction * measured);  // 3 of 50 rows
  ASSERT_EQ(p.counts.warnings.size(), 3u);
  const char* expect[] = {"are re-lock rows after", "much shorter than the settle window", "dwell groups from"};
  for (int k = 0; k < 3; ++k) {
    EXPECT_NE(p.counts.warnings[static_cast<std::size_t>(k)].find(expect[k]), std::string::npos)
        << p.counts.warnings[static_cast<std::size_t>(k)];
    EXPECT_NE(p.counts.warnings[static_cast<std::size_t>(k)].find("sample period 0.02 s (50 Hz), time-stamp quantum 0.02 s"),
              std::string::npos)
        << p.counts.warnings[static_cast<std::size_t>(k)];
  }
  // The same log with its rows and a sane tolerance: no warning.
  io::Log whole = out.log;
  prep::AddDerivedChannels(whole);
  const auto cw = prep::ClassifySamples(whole, prep::ClassifyOptions{}, &cs);
  FitProblem q = MakeFitProblem({whole}, {cw}, GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  SetClassification(&q, {cs});
  EXPECT_TRUE(q.counts.warnings.empty()) << q.counts.warnings.front();
}

}  // namespace
}  // namespace libfit::fit

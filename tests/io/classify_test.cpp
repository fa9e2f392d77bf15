// Sample classification against a synthetic truth computed analytically from
// the motion program (cycloidal moves: the exact times the axis speed crosses
// the threshold) and the known beam breaks.
#include "libfit/io/classify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sweep.hpp"
#include "synth.hpp"

namespace libfit::io {
namespace {

using synth::Axes;
using synth::Break;
using synth::Program;

// Combined log sampled at rate_hz from the program; rows in a break are
// valid = 0 (or absent when drop_rows).
Log CombinedLog(const Program& p, double rate_hz, const std::vector<Break>& breaks) {
  Log log;
  log.path = "combined.csv";
  log.has_T = log.has_valid = true;
  synth::Geometry g;
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    if (t > p.t_end) break;
    bool valid = true, drop = false;
    for (const Break& b : breaks)
      if (t >= b.t0 && t < b.t1) {
        if (b.drop_rows) drop = true;
        else valid = false;
      }
    if (drop) continue;
    Axes a;
    p.At(t, &a, nullptr);
    double X[3];
    g.Tracker(a, 0, X);
    log.t_s.push_back(t);
    log.z_mm.push_back(a.z), log.theta_deg.push_back(a.theta), log.x_mm.push_back(a.x), log.T_mm.push_back(a.T);
    log.comp_mm.push_back(0);
    log.X_mm.push_back(valid ? X[0] : NAN), log.Y_mm.push_back(valid ? X[1] : NAN), log.Z_mm.push_back(valid ? X[2] : NAN);
    log.valid.push_back(valid ? 1 : 0);
    log.station.push_back(0);
    log.line.push_back(k + 2);
  }
  return log;
}

// Moving window of a cycloidal move: speed V (1 - cos 2 pi u) > thr for
// u in (ua, 1 - ua), cos(2 pi ua) = 1 - thr / V; union over the axes.
bool MovingWindow(const synth::Move& m, const ClassifyOptions& o, double* t_a, double* t_b) {
  const double dur = m.t1 - m.t0;
  double ua = 1.0;
  const double d[4] = {m.to.z - m.from.z, m.to.theta - m.from.theta, m.to.x - m.from.x, m.to.T - m.from.T};
  const double thr[4] = {o.velocity_threshold_mm_s, o.velocity_threshold_deg_s, o.velocity_threshold_mm_s,
                         o.velocity_threshold_mm_s};
  for (int k = 0; k < 4; ++k) {
    const double V = std::abs(d[k]) / dur;
    if (thr[k] >= 2 * V) continue;
    ua = std::min(ua, std::acos(1 - thr[k] / V) / (2 * M_PI));
  }
  if (ua >= 0.5) return false;
  *t_a = m.t0 + ua * dur, *t_b = m.t1 - ua * dur;
  return true;
}

struct Truth {
  std::vector<SampleClass> cls;
  std::vector<double> boundaries;  // times where the dynamic truth switches
  std::size_t breaks = 0;
};

Truth ComputeTruth(const Log& log, const Program& p, const ClassifyOptions& o, double rate_hz) {
  Truth tr;
  std::vector<std::pair<double, double>> dyn;  // [start, end + settle]
  for (const synth::Move& m : p.moves) {
    double a, b;
    if (MovingWindow(m, o, &a, &b)) {
      dyn.push_back({a, b + o.settle_s});
      tr.boundaries.push_back(a);
      tr.boundaries.push_back(b + o.settle_s);
    }
  }
  long since = -1;
  double t_break = 0;
  for (std::size_t i = 0; i < log.size(); ++i) {
    const double t = log.t_s[i];
    const bool measured = log.valid[i] == 1;
    const bool gap = i > 0 && t - log.t_s[i - 1] > 1.5 / rate_hz + 1e-9;
    if (measured && i > 0 && (log.valid[i - 1] == 0 || gap)) since = 0, t_break = t, ++tr.breaks;
    SampleClass c = SampleClass::kSettled;
    if (!measured) {
      c = SampleClass::kNoMeasurement;
      since = -1;
    } else if (since >= 0 && (since < o.relock_samples || t - t_break < o.relock_s)) {
      c = SampleClass::kRelock;
      ++since;
    } else {
      since = -1;
      for (const auto& [a, b] : dyn)
        if (t > a && t <= b) c = SampleClass::kDynamic;
    }
    tr.cls.push_back(c);
  }
  return tr;
}

void CheckAgainstTruth(const ClassifyOptions& o, std::uint64_t seed) {
  const double rate = 100;
  std::mt19937_64 rng(seed);
  const Program p = Program::Random(rng, 20, 1.0, 4.0);
  // Breaks in dwells and during motion, as valid = 0 rows and as missing rows.
  const std::vector<Break> breaks = {{p.moves[3].t1 + 0.3, p.moves[3].t1 + 0.8, false},
                                     {p.moves[7].t0 + 0.2, p.moves[7].t0 + 0.5, false},
                                     {p.moves[11].t1 + 0.6, p.moves[11].t1 + 0.9, true},
                                     {p.moves[15].t1 + 2.5, p.moves[15].t1 + 2.6, false}};
  const Log log = CombinedLog(p, rate, breaks);
  ClassifySummary s;
  const std::vector<SampleClass> got = ClassifySamples(log, o, &s);
  const Truth truth = ComputeTruth(log, p, o, rate);
  ASSERT_EQ(got.size(), log.size());
  std::size_t mismatches = 0, counts[4] = {0, 0, 0, 0};
  for (std::size_t i = 0; i < got.size(); ++i) {
    ++counts[static_cast<int>(got[i])];
    if (got[i] == truth.cls[i]) continue;
    // Only a sample next to an analytic switch time may differ (the discrete
    // velocity crosses the threshold within a sample of the analytic one).
    double near = INFINITY;
    for (double b : truth.boundaries) near = std::min(near, std::abs(log.t_s[i] - b));
    EXPECT_LE(near, 2.0 / rate) << "row " << i << " t " << log.t_s[i] << " got " << ToString(got[i]) << " truth "
                                << ToString(truth.cls[i]);
    EXPECT_TRUE(got[i] == SampleClass::kDynamic || got[i] == SampleClass::kSettled) << "row " << i;
    ++mismatches;
  }
  EXPECT_LE(mismatches, truth.boundaries.size() * 2);
  EXPECT_EQ(s.total, log.size());
  EXPECT_EQ(s.settled, counts[0]);
  EXPECT_EQ(s.no_measurement, counts[1]);
  EXPECT_EQ(s.dynamic, counts[2]);
  EXPECT_EQ(s.relock, counts[3]);
  EXPECT_EQ(s.count(SampleClass::kDynamic), s.dynamic);
  EXPECT_EQ(s.beam_breaks, truth.breaks);
  EXPECT_EQ(s.beam_breaks, 4u);
  EXPECT_GT(s.settled, log.size() / 5);
  EXPECT_GT(s.dynamic, log.size() / 5);
  EXPECT_GT(s.relock, 0u);
  EXPECT_GE(s.motion_segments, 20u);
}

// The truth is computed with the fixed window settle_s; the window estimated
// from the ring-down is tested in settle_test.cpp.
TEST(Classify, MatchesSyntheticTruthDefaults) {
  ClassifyOptions o;
  o.settle_from_data = false;
  const int cases = std::max(1, libfit::test::Sweeps() / 500);
  for (int c = 0; c < cases; ++c) CheckAgainstTruth(o, libfit::test::Seed() + static_cast<std::uint64_t>(c));
}

TEST(Classify, MatchesSyntheticTruthOtherOptions) {
  ClassifyOptions o;
  o.settle_from_data = false;
  o.settle_s = 0.4;
  o.relock_samples = 0;
  o.relock_s = 0.15;
  o.velocity_threshold_mm_s = 5;
  o.velocity_threshold_deg_s = 0.5;
  CheckAgainstTruth(o, libfit::test::Seed() + 99);
  o.relock_samples = 7;
  o.relock_s = 0;
  CheckAgainstTruth(o, libfit::test::Seed() + 100);
}

TEST(Classify, SimpleSequenceExact) {
  // 10 Hz; x moves between rows 3 and 5; a break at rows 8-9; settle 0.35 s.
  Log log;
  log.t_s = {0, .1, .2, .3, .4, .5, .6, .7, .8, .9, 1.0, 1.1, 1.2, 1.3};
  log.x_mm = {0, 0, 0, 0, 10, 20, 20, 20, 20, 20, 20, 20, 20, 20};
  const std::size_t n = log.t_s.size();
  log.z_mm.assign(n, 100), log.theta_deg.assign(n, 5), log.T_mm.assign(n, 0), log.comp_mm.assign(n, 0);
  log.X_mm.assign(n, 1), log.Y_mm.assign(n, 2), log.Z_mm.assign(n, 3);
  log.valid.assign(n, 1), log.station.assign(n, 0);
  log.valid[8] = log.valid[9] = 0;
  ClassifyOptions o;
  o.settle_s = 0.35;
  o.settle_from_data = false;
  o.relock_samples = 2;
  const auto c = ClassifySamples(log, o);
  using S = SampleClass;
  // Central differences: rows 3, 4, 5 move (|v| = 50, 100, 50 mm/s); row 6 has v = 0.
  const std::vector<S> expect = {S::kSettled, S::kSettled, S::kSettled, S::kDynamic, S::kDynamic, S::kDynamic,
                                 S::kDynamic, S::kDynamic, S::kNoMeasurement, S::kNoMeasurement, S::kRelock,
                                 S::kRelock, S::kSettled, S::kSettled};
  // Row 5 (t 0.5) is the last moving row: dynamic while t - 0.5 <= 0.35 (rows 6, 7).
  ASSERT_EQ(c.size(), expect.size());
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(c[i], expect[i]) << "row " << i << " " << ToString(c[i]);
  EXPECT_STREQ(ToString(S::kRelock), "relock");
  EXPECT_STREQ(ToString(S::kNoMeasurement), "no_measurement");
}

TEST(Classify, InvalidOptionsAndLogs) {
  ClassifyOptions o;
  o.settle_s = -1;
  std::string err;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_EQ(err, "ClassifyOptions::settle_s must be finite and >= 0");
  Log log;
  log.t_s = {0, 1};
  EXPECT_THROW(ClassifySamples(log, {}), std::invalid_argument);
}

}  // namespace
}  // namespace libfit::io

// Sample classification against a synthetic truth computed analytically from
// the motion program (cycloidal moves: the exact times the axis speed crosses
// the threshold) and the known beam breaks.
#include "libfit/prep/classify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "libfit/io/error.hpp"
#include "sweep.hpp"
#include "synth.hpp"

namespace libfit::prep {
namespace {

using namespace libfit::io;  // the logs prepared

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
  EXPECT_EQ(s.motion_segments, truth.boundaries.size() / 2);  // one per move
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

// The same program logged with exact stamps and with stamps rounded,
// repeated or jittered: the same beam breaks, no extra re-lock rows, and the
// classes differ only within a few quanta of where the exact log's change.
void CheckStampsDoNotMatter(double rate_hz, double quantum_s, double jitter_s, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Program p = Program::Random(rng, 20, 2.0, 4.0);
  const std::vector<Break> breaks = {{p.moves[3].t1 + 0.3, p.moves[3].t1 + 0.8, false},
                                     {p.moves[9].t1 + 0.6, p.moves[9].t1 + 0.9, true},
                                     {p.moves[15].t1 + 1.5, p.moves[15].t1 + 1.7, true}};
  ClassifyOptions o;
  o.settle_from_data = false;
  const Log exact = CombinedLog(p, rate_hz, breaks);
  ClassifySummary se;
  const auto ce = ClassifySamples(exact, o, &se);
  Log log = exact;
  std::normal_distribution<double> jit(0.0, jitter_s > 0 ? jitter_s : 1.0);
  for (double& t : log.t_s) {
    if (jitter_s > 0) t += jit(rng);
    if (quantum_s > 0) t = std::round(t / quantum_s) * quantum_s;
  }
  std::sort(log.t_s.begin(), log.t_s.end());
  // Encoder noise of +-1 um on z: a dwell must not look like motion.
  std::uniform_int_distribution<int> enc(-1, 1);
  for (double& z : log.z_mm) z += 1e-3 * enc(rng);
  ClassifySummary s;
  const auto c = ClassifySamples(log, o, &s);
  EXPECT_EQ(s.beam_breaks, 3u);
  EXPECT_EQ(s.beam_breaks, se.beam_breaks);
  EXPECT_EQ(s.time_gaps, 2u);
  EXPECT_EQ(s.relock, se.relock);
  EXPECT_EQ(s.motion_segments, se.motion_segments);
  EXPECT_NEAR(s.time_base.period_s, 1.0 / rate_hz, 1e-3 / rate_hz);
  std::vector<double> switches;
  for (std::size_t i = 1; i < ce.size(); ++i)
    if (ce[i] != ce[i - 1]) switches.push_back(exact.t_s[i]);
  const double near_s = 2 * s.span_s + 2 * std::max(quantum_s, 4 * jitter_s) + 2.0 / rate_hz;
  std::size_t off = 0;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i] == ce[i]) continue;
    ++off;
    double near = INFINITY;
    for (double b : switches) near = std::min(near, std::abs(exact.t_s[i] - b));
    EXPECT_LE(near, near_s) << "row " << i << " got " << ToString(c[i]) << " exact " << ToString(ce[i]);
  }
  EXPECT_LT(off, c.size() / 50);
}

TEST(Classify, RoundedStamps800HzAt1ms) { CheckStampsDoNotMatter(800.0, 1e-3, 0.0, 21); }
TEST(Classify, RepeatedStamps2kHzAt1ms) { CheckStampsDoNotMatter(2000.0, 1e-3, 0.0, 22); }
TEST(Classify, JitteredStamps1kHz) { CheckStampsDoNotMatter(1000.0, 0.0, 50e-6, 23); }
TEST(Classify, JitteredAndRounded500Hz) { CheckStampsDoNotMatter(500.0, 1e-3, 100e-6, 24); }

// Synthetic 200 Hz log of a stop-and-go program (moves up to 15 m/s).
Log FastLog() {
  std::mt19937_64 rng(31);
  return CombinedLog(Program::Random(rng, 10, 2.0, 3.0), 200.0, {});
}

std::string Refusal(const Log& log) {
  try {
    ClassifySamples(log, ClassifyOptions{});
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), log.path);
    EXPECT_GT(e.line(), 0);
    EXPECT_EQ(e.column(), 1);  // t_s
    return e.detail();
  }
  return "";
}

TEST(Classify, TimeThatCannotBeSecondsIsRefused) {
  Log log = FastLog();
  log.header = {"t_s", "z_mm", "theta_deg", "x_mm", "T_mm", "X_mm", "Y_mm", "Z_mm", "station", "valid"};
  Log same = log;
  for (double& t : same.t_s) t = 5.0;
  EXPECT_NE(Refusal(same).find("t_s does not advance: all"), std::string::npos) << Refusal(same);
  Log ns = log;
  for (double& t : ns.t_s) t *= 1e9;
  const std::string m_ns = Refusal(ns);
  EXPECT_NE(m_ns.find("not a sample time in seconds"), std::string::npos) << m_ns;
  EXPECT_NE(m_ns.find("nanoseconds"), std::string::npos) << m_ns;
  Log ms = log;
  for (double& t : ms.t_s) t *= 1e3;  // 5 "s" per row: the period alone passes, the speeds do not
  const std::string m_ms = Refusal(ms);
  EXPECT_NE(m_ms.find("t_s is not in seconds: the axes move at most"), std::string::npos) << m_ms;
  EXPECT_NE(m_ms.find("milliseconds"), std::string::npos) << m_ms;
  EXPECT_EQ(Refusal(log), "");
}

TEST(Classify, StalledStampsWhileMovingAreDynamic) {
  Log log = FastLog();
  log.header = {"t_s"};
  // The clock holds through the middle of the 5th move.
  std::mt19937_64 rng(31);
  const Program p = Program::Random(rng, 10, 2.0, 3.0);
  const double t0 = 0.5 * (p.moves[4].t0 + p.moves[4].t1);
  std::size_t first = 0, count = 0;
  for (std::size_t i = 0; i < log.size(); ++i)
    if (log.t_s[i] > t0 && log.t_s[i] < t0 + 0.5) {
      if (count++ == 0) first = i;
    }
  ASSERT_GT(count, 10u);
  for (std::size_t i = first; i < first + count; ++i) log.t_s[i] = log.t_s[first];
  ClassifyOptions o;
  o.settle_from_data = false;
  ClassifySummary s;
  const auto c = ClassifySamples(log, o, &s);
  for (std::size_t i = first; i < first + count; ++i) EXPECT_EQ(c[i], SampleClass::kDynamic) << i;
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("t_s does not advance while the axes move"), std::string::npos) << s.warnings[0];
  EXPECT_NE(s.warnings[0].find(":" + std::to_string(log.line[first]) + ":1:"), std::string::npos) << s.warnings[0];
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
}  // namespace libfit::prep

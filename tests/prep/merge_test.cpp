// Clock offset recovered from synthetic tracker/controller logs with a known
// offset (<= 1 tracker sample period), checked also against an independent
// brute-force search; interpolation never crosses a gap.
#include "libfit/prep/merge.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "libfit/io/error.hpp"
#include "libfit/io/reader.hpp"
#include "sweep.hpp"
#include "synth.hpp"

namespace libfit::prep {
namespace {

using namespace libfit::io;  // the logs prepared

using synth::Axes;
using synth::Break;
using synth::Geometry;
using synth::Program;

// Second method: brute force over a uniform offset grid, minimising the mean
// squared difference between the tracker speed and the controller speed
// computed with the true kinematics (a different objective and speed model
// from the library's correlation). Returns the best offset.
double BruteForceOffset(const Log& tr, const Log& ct, const Geometry& g, double lo, double hi, double step) {
  // Controller reflector path in the tracker frame, at the controller rows.
  std::vector<std::array<double, 3>> P(ct.size());
  for (std::size_t j = 0; j < ct.size(); ++j) {
    Axes a;
    a.z = ct.z_mm[j], a.theta = ct.theta_deg[j], a.x = ct.x_mm[j], a.T = ct.T_mm[j];
    g.Tracker(a, 0, P[j].data());
  }
  auto cost_at = [&](double d) {
    double cost = 0;
    long n = 0;
    std::size_t j = 1;
    auto pos = [&](double t, double out[3]) {
      if (t < ct.t_s.front() || t > ct.t_s.back()) return false;
      while (j + 1 < ct.size() && ct.t_s[j] < t) ++j;
      const double w = (t - ct.t_s[j - 1]) / (ct.t_s[j] - ct.t_s[j - 1]);
      for (int k = 0; k < 3; ++k) out[k] = P[j - 1][k] + w * (P[j][k] - P[j - 1][k]);
      return true;
    };
    for (std::size_t i = 1; i < tr.size(); ++i) {
      if (!tr.measured(i) || !tr.measured(i - 1)) continue;
      const double dt = tr.t_s[i] - tr.t_s[i - 1];
      double a[3], b[3];
      if (!pos(tr.t_s[i - 1] + d, a) || !pos(tr.t_s[i] + d, b)) continue;
      const double st = std::hypot(tr.X_mm[i] - tr.X_mm[i - 1], tr.Y_mm[i] - tr.Y_mm[i - 1], tr.Z_mm[i] - tr.Z_mm[i - 1]) / dt;
      const double sc = std::hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]) / dt;
      cost += (st - sc) * (st - sc);
      ++n;
    }
    return n > 100 ? cost / static_cast<double>(n) : INFINITY;
  };
  double best = NAN, best_cost = INFINITY;
  for (long k = 0; lo + static_cast<double>(k) * step <= hi; ++k) {
    const double d = lo + static_cast<double>(k) * step;
    const double c = cost_at(d);
    if (c < best_cost) best_cost = c, best = d;
  }
  return best;
}

struct Scenario {
  double tracker_hz, controller_hz, offset_s, tracker_clock_s;
};

TEST(Merge, ClockOffsetRecoveredWithinOneSamplePeriodAndMatchesBruteForce) {
  const Scenario scenarios[] = {
      {100, 250, 3.2137, 0.0},        // tracker slower than the controller
      {50, 1000, -1.7311, 12.5},      // negative offset, fast controller
      {200, 100, 0.00731, 1.7e9},     // epoch-sized tracker clock, sub-sample offset
  };
  const int cases = std::max(1, libfit::test::Sweeps() / 2000);  // --sweeps=N for more seeds
  const Geometry g;
  for (int c = 0; c < cases; ++c)
    for (const Scenario& sc : scenarios) {
      std::mt19937_64 rng(libfit::test::Seed() + static_cast<std::uint64_t>(c) * 7919);
      const Program p = Program::Random(rng, 14);
      const std::vector<Break> breaks = {{10.0, 10.7, false}, {25.0, 25.4, true}};
      // The tracker starts before and ends after the controller; ringing and noise only it sees.
      const double tracker_clock = sc.tracker_clock_s;
      const double ctrl_clock = tracker_clock + sc.offset_s;
      const Log tr = synth::TrackerLog(p, g, sc.tracker_hz, tracker_clock, 0.0, p.t_end, 0.03, breaks, rng);
      const Log ct = synth::ControllerLog(p, sc.controller_hz, ctrl_clock, 2.0, p.t_end - 1.0);
      MergeSummary s;
      const double est = EstimateClockOffset(tr, ct, {}, &s);
      const double period = 1.0 / sc.tracker_hz;
      EXPECT_LE(std::abs(est - sc.offset_s), period)
          << "case " << c << " rate " << sc.tracker_hz << ": est " << est << " true " << sc.offset_s;
      // The uncertainty is honest: the error is within a few sigma.
      EXPECT_GT(s.offset_sigma_s, 0.0);
      EXPECT_LT(s.offset_sigma_s, period);
      EXPECT_LE(std::abs(est - sc.offset_s), 5 * s.offset_sigma_s + period / 100);
      // The reflector offsets fitted on the way (truth r0 = 350, e = 40 mm).
      EXPECT_TRUE(s.offsets_fitted);
      EXPECT_NEAR(s.r0_mm, g.r0, 10.0);
      EXPECT_NEAR(s.e_mm, g.e, 10.0);
      EXPECT_GT(s.correlation, 0.9);
      EXPECT_NEAR(s.tracker_period_s, period, 1e-6 * period + 1e-9 * std::abs(tracker_clock));
      EXPECT_EQ(s.tracker_gaps, 2u);
      std::printf("rate %g/%g Hz offset %.6f: estimate %.6f +- %.6f s (error %.4f periods), corr %.3f\n",
                  sc.tracker_hz, sc.controller_hz, sc.offset_s, est, s.offset_sigma_s,
                  (est - sc.offset_s) / period, s.correlation);
      // Second method: every period over +-10 s, then a tenth of a period around the best.
      const double bf0 = BruteForceOffset(tr, ct, g, sc.offset_s - 10.0, sc.offset_s + 10.0, period);
      const double bf = BruteForceOffset(tr, ct, g, bf0 - 2 * period, bf0 + 2 * period, period / 10);
      EXPECT_LE(std::abs(bf - sc.offset_s), period) << "brute force " << bf;
      EXPECT_LE(std::abs(bf - est), period) << "brute force " << bf << " vs " << est;
      // Search range honoured: excluding the true offset cannot find it.
      MergeOptions narrow;
      narrow.offset_min_s = sc.offset_s + 3;
      narrow.offset_max_s = sc.offset_s + 8;
      try {
        const double far = EstimateClockOffset(tr, ct, narrow);
        EXPECT_GE(far, narrow.offset_min_s);
        EXPECT_LE(far, narrow.offset_max_s);
      } catch (const InputError&) {
        // refused for low correlation: also correct
      }
    }
}

// A stop-and-go program that repeats itself (a grid run twice): a partial
// overlap of two repetitions matches as well as the truth, locally; the full
// overlap must win, and the ambiguity is reported.
TEST(Merge, RepetitiveProgramStillFindsTheFullOverlap) {
  std::mt19937_64 rng(libfit::test::Seed() + 5);
  Program block = Program::Random(rng, 8);
  // Close the block: a last move back to the start, then repeat it 3 times.
  synth::Move back{block.t_end, block.t_end + 2.0, block.moves.back().to, block.moves.front().from};
  block.moves.push_back(back);
  const double period_s = back.t1 + 2.0 - block.moves.front().t0;
  Program p;
  for (int r = 0; r < 3; ++r)
    for (synth::Move m : block.moves) {
      m.t0 += r * period_s, m.t1 += r * period_s;
      p.moves.push_back(m);
    }
  p.t_end = p.moves.back().t1 + 3.0;
  const Geometry g;
  const double offset = -4.321;
  const Log tr = synth::TrackerLog(p, g, 20, 1000.0, 0.0, p.t_end, 0.02, {}, rng);
  const Log ct = synth::ControllerLog(p, 20, 1000.0 + offset, 0.0137, p.t_end);
  MergeSummary s;
  const double est = EstimateClockOffset(tr, ct, {}, &s);
  EXPECT_LE(std::abs(est - offset), 1.0 / 20) << s.message;
  EXPECT_GT(s.ambiguity, 0.4) << s.message;  // the repetition one block away scores ~2/3
  EXPECT_LT(s.ambiguity, 0.9) << s.message;
}

// Independent check of the interpolation rule: with the offset given, every
// merged row is interpolated iff both bracketing tracker samples are measured,
// on one station, and at most 1.5 periods apart; values are linear.
TEST(Merge, InterpolatesOnlyInsideContinuousMeasurement) {
  std::mt19937_64 rng(libfit::test::Seed());
  const Program p = Program::Random(rng, 8);
  const Geometry g;
  const std::vector<Break> breaks = {{5.0, 5.5, false}, {9.0, 9.33, true}, {14.0, 14.013, true}};
  Log tr = synth::TrackerLog(p, g, 100, 0.0, 0.0, p.t_end, 0.02, breaks, rng);
  // A station change inside the log: no interpolation across it.
  for (std::size_t i = 0; i < tr.size(); ++i)
    if (tr.t_s[i] > 20.0) tr.station[i] = 1;
  const double offset = 0.4567;
  const Log ct = synth::ControllerLog(p, 333, offset, -1.0, p.t_end + 1.0);
  MergeOptions o;
  o.offset_s = offset;
  MergeSummary s;
  const Log m = MergeLogs(tr, ct, o, &s);
  ASSERT_EQ(m.size(), ct.size());
  EXPECT_FALSE(s.estimated);
  EXPECT_EQ(m.t_s, ct.t_s);
  EXPECT_EQ(m.z_mm, ct.z_mm);
  EXPECT_EQ(m.line, ct.line);
  std::size_t interp = 0, gap = 0, outside = 0;
  for (std::size_t j = 0; j < m.size(); ++j) {
    const double tau = ct.t_s[j] - offset;
    const auto it = std::upper_bound(tr.t_s.begin(), tr.t_s.end(), tau);
    bool ok;
    double X = NAN;
    if (tau < tr.t_s.front() || tau > tr.t_s.back()) {
      ok = false;
      ++outside;
    } else {
      const std::size_t b = static_cast<std::size_t>(it - tr.t_s.begin());
      const std::size_t a = b - 1;
      if (tr.t_s[a] == tau) {
        ok = tr.measured(a);
        X = tr.X_mm[a];
      } else {
        ok = tr.measured(a) && tr.measured(b) && tr.station[a] == tr.station[b] &&
             tr.t_s[b] - tr.t_s[a] <= 1.5 * 0.01 + 1e-12;
        const double w = (tau - tr.t_s[a]) / (tr.t_s[b] - tr.t_s[a]);
        X = tr.X_mm[a] + w * (tr.X_mm[b] - tr.X_mm[a]);
      }
      if (!ok) ++gap;
    }
    ASSERT_EQ(m.measured(j), ok) << "row " << j << " tau " << tau;
    if (ok) {
      ++interp;
      EXPECT_NEAR(m.X_mm[j], X, 1e-9);
      EXPECT_EQ(m.valid[j], 1);
    } else {
      EXPECT_EQ(m.valid[j], 0);
      EXPECT_TRUE(std::isnan(m.X_mm[j]));
    }
  }
  EXPECT_EQ(s.interpolated, interp);
  EXPECT_EQ(s.missing_gap, gap);
  EXPECT_EQ(s.missing_outside, outside);
  EXPECT_EQ(s.interpolated + s.missing_gap + s.missing_outside, s.rows);
  EXPECT_GT(gap, 270u);      // >= (0.5 + 0.33) s x 333 Hz in the breaks, plus the station change
  EXPECT_GT(outside, 600u);  // a second each side at 333 Hz
  EXPECT_EQ(s.tracker_gaps, 4u);
  EXPECT_EQ(m.metadata.at("clock_offset_s"), "0.4567");
  EXPECT_EQ(m.metadata.at("tracker_file"), "tracker.csv");
  for (const char* h : {"X_mm", "Y_mm", "Z_mm", "valid", "station"})
    EXPECT_NE(std::find(m.header.begin(), m.header.end(), h), m.header.end()) << h;
}

TEST(Merge, EndToEndFromCsvText) {
  // Read both kinds from text, merge, and get the reflector back at the true positions.
  std::mt19937_64 rng(libfit::test::Seed() + 3);
  const Program p = Program::Random(rng, 10);
  const Geometry g;
  const Log tr = synth::TrackerLog(p, g, 100, 0.0, 0.0, p.t_end, 0.0, {}, rng, 0.0);
  const Log ct = synth::ControllerLog(p, 100, 2.345, 0.5, p.t_end - 0.5);
  auto csv = [](const Log& l, bool tracker) {
    std::string s = tracker ? "# robot_id: R1\nt_s,X_mm,Y_mm,Z_mm,valid,temp_C\n" : "t_s,z_mm,theta_deg,x_mm,T_mm\n";
    char buf[256];
    for (std::size_t i = 0; i < l.size(); ++i) {
      if (tracker)
        std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%d,%.17g\n", l.t_s[i], l.X_mm[i], l.Y_mm[i],
                      l.Z_mm[i], l.valid[i], 20 + 0.01 * l.t_s[i]);
      else
        std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g,%.17g\n", l.t_s[i], l.z_mm[i], l.theta_deg[i],
                      l.x_mm[i], l.T_mm[i]);
      s += buf;
    }
    return s;
  };
  ReadOptions rt, rc;
  rt.kind = LogKind::kTracker;
  rc.kind = LogKind::kController;
  const Log t = ParseLog(csv(tr, true), "tracker.csv", rt);
  const Log c = ParseLog(csv(ct, false), "controller.csv", rc);
  MergeSummary s;
  const Log m = MergeLogs(t, c, {}, &s);
  EXPECT_LE(std::abs(s.offset_s - 2.345), 0.01);
  EXPECT_EQ(m.metadata.at("robot_id"), "R1");
  ASSERT_NE(m.Find("temp_C"), nullptr);
  EXPECT_GT(s.interpolated, c.size() * 9 / 10);
  double worst = 0;
  for (std::size_t j = 0; j < m.size(); ++j) {
    if (!m.measured(j)) continue;
    Axes a;
    a.z = m.z_mm[j], a.theta = m.theta_deg[j], a.x = m.x_mm[j], a.T = m.T_mm[j];
    double X[3];
    g.Tracker(a, 0, X);
    worst = std::max(worst, std::hypot(m.X_mm[j] - X[0], m.Y_mm[j] - X[1], m.Z_mm[j] - X[2]));
    EXPECT_NEAR((*m.Find("temp_C"))[j], 20 + 0.01 * (m.t_s[j] - s.offset_s), 1e-6);
  }
  // Linear interpolation of a motion at <= ~2 m/s with the offset error: small.
  EXPECT_LT(worst, 2.0 * 0.01 * 2500.0);
}

TEST(Merge, NoCommonMotionIsAnInputError) {
  std::mt19937_64 rng(1);
  Program still;  // no moves
  still.t_end = 30;
  const Geometry g;
  const Log tr = synth::TrackerLog(still, g, 100, 0, 0, 30, 0.01, {}, rng);
  const Log ct = synth::ControllerLog(still, 100, 1.0, 0, 30);
  try {
    EstimateClockOffset(tr, ct, {});
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot estimate the clock offset"), std::string::npos) << e.what();
  }
  Log not_tracker = ct;
  try {
    MergeLogs(not_tracker, ct, {});
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()),
              "controller.csv: not a tracker log (needs t_s, X_mm, Y_mm, Z_mm and at least 2 rows)");
  }
  MergeOptions bad;
  bad.gap_factor = 0.5;
  std::string err;
  EXPECT_FALSE(bad.IsValid(&err));
  EXPECT_THROW(MergeLogs(tr, ct, bad), std::invalid_argument);
}

}  // namespace
}  // namespace libfit::prep

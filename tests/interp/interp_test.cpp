// The interpolator on the paper's path (Section 4.1, Table 2) and its
// online behaviour: exactness of the dual method, override, pause/resume,
// validation, independent acc/dec/overlap, the overlap tuner.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>

#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/path_error.hpp"
#include "libfit/interp/tuner.hpp"
#include "programs.hpp"
#include "sweep.hpp"

namespace li = libfit::interp;
using li::testing::PaperProgram;

namespace {

// Independent distance to the paper path (lines x/y = const, two quarter circles).
double PaperDistance(double x, double y) {
  auto seg = [](double px, double py, double ax, double ay, double bx, double by) {
    const double dx = bx - ax, dy = by - ay;
    const double t = std::clamp(((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0);
    return std::hypot(px - ax - t * dx, py - ay - t * dy);
  };
  auto arc = [](double px, double py, double cx, double cy, double a0, double a1) {
    const double a = std::atan2(py - cy, px - cx);
    if (a >= a0 && a <= a1) return std::fabs(std::hypot(px - cx, py - cy) - 700.0);
    const double d0 = std::hypot(px - cx - 700.0 * std::cos(a0), py - cy - 700.0 * std::sin(a0));
    const double d1 = std::hypot(px - cx - 700.0 * std::cos(a1), py - cy - 700.0 * std::sin(a1));
    return std::min(d0, d1);
  };
  return std::min({seg(x, y, 540, 1110, -50, 1110), arc(x, y, -50, 410, M_PI / 2, M_PI),
                   seg(x, y, -750, 410, -750, -410), arc(x, y, -50, -410, -M_PI, -M_PI / 2),
                   seg(x, y, -50, -1110, 540, -1110)});
}

struct RunResult {
  li::PathErrorStats all, outside;
  double outside_indep_max = 0.0;  // independent distance outside overlap windows
  double cycle_s = 0.0;
  li::JointSetpoint last;
  long ticks = 0;
  bool status_ok = true;
  double max_backstep_mm = 0.0;
};

RunResult Execute(li::Interpolator& ip, const std::function<void(long, li::Interpolator&)>& hook = {},
            bool paper_geometry = true) {
  RunResult r;
  const auto geo = ip.geometry();
  li::JointSetpoint sp = ip.StartSetpoint();
  for (long n = 0;; ++n) {
    if (hook) hook(n, ip);
    const li::Status st = ip.Tick(&sp);
    if (st != li::Status::kWorking && st != li::Status::kFinished) r.status_ok = false;
    if (!sp.ptp) {
      double sd = 0.0;
      if (li::PathDistance(geo, sp.tcp.x_mm, sp.tcp.y_mm, &sd) >= 0.0) {
        r.all.Add(sd);
        if (sp.segment_prev < 0) {
          r.outside.Add(sd);
          if (paper_geometry) r.outside_indep_max = std::max(r.outside_indep_max, PaperDistance(sp.tcp.x_mm, sp.tcp.y_mm));
        }
      }
    }
    ++r.ticks;
    if (st != li::Status::kWorking || n > 10000000) break;
  }
  r.cycle_s = sp.t_s;
  r.last = sp;
  return r;
}

double EndError(const li::Interpolator& ip, const li::JointSetpoint& sp) {
  const auto& segs = ip.program().segments;
  const li::Pose& end = segs.back().to;
  return std::hypot(sp.tcp.x_mm - end.x_mm, sp.tcp.y_mm - end.y_mm);
}

}  // namespace

TEST(Interp, Table2DualVsSingleOnThePaperPath) {
  li::Interpolator single, dual;
  li::PlanError e;
  ASSERT_TRUE(single.Load(PaperProgram(), li::Method::kSingle, &e)) << e.Format();
  ASSERT_TRUE(dual.Load(PaperProgram(), li::Method::kDual, &e)) << e.Format();
  const RunResult s = Execute(single), d = Execute(dual);
  ASSERT_TRUE(s.status_ok && d.status_ok);
  const double red_max = 1.0 - d.all.max_abs_mm / s.all.max_abs_mm;
  const double red_pp = 1.0 - d.all.PeakToPeak() / s.all.PeakToPeak();
  const double red_rms = 1.0 - d.all.Rms() / s.all.Rms();
  std::printf("Table 2  single: Emax %.3f  p-p %.3f  rms %.3f mm  T %.3f s\n", s.all.max_abs_mm, s.all.PeakToPeak(),
              s.all.Rms(), s.cycle_s);
  std::printf("         dual:   Emax %.3f  p-p %.3f  rms %.3f mm  T %.3f s\n", d.all.max_abs_mm, d.all.PeakToPeak(),
              d.all.Rms(), d.cycle_s);
  std::printf("         reduction: Emax %.1f %%  p-p %.1f %%  rms %.1f %%\n", 100 * red_max, 100 * red_pp, 100 * red_rms);
  EXPECT_GE(red_max, 0.85);
  EXPECT_GE(red_pp, 0.85);
  EXPECT_GE(red_rms, 0.85);
  EXPECT_LE(std::fabs(s.cycle_s - d.cycle_s), 0.001 + 1e-12);
  // The conventional method is off the path outside the overlaps too (paper Fig. 11c).
  EXPECT_GT(s.outside.max_abs_mm, 10.0);
  EXPECT_LT(EndError(single, s.last), 1e-6);
}

TEST(Interp, DualIsExactOutsideOverlapWindows) {
  li::Interpolator ip;
  li::PlanError e;
  ASSERT_TRUE(ip.Load(PaperProgram(), li::Method::kDual, &e)) << e.Format();
  const RunResult d = Execute(ip);
  EXPECT_GT(d.outside.samples, 1000);
  EXPECT_LE(d.outside.max_abs_mm, 1e-6);
  EXPECT_LE(d.outside_indep_max, 1e-6);
  EXPECT_LT(EndError(ip, d.last), 1e-6);
  EXPECT_NEAR(d.last.tcp.phi_deg, 270.0, 1e-9);
  EXPECT_NEAR(d.cycle_s, ip.plan().cycle_time_s, 1e-12);
}

TEST(Interp, OverrideAndPauseKeepThePath) {
  std::mt19937_64 rng(libfit::test::Seed() + 11);
  const int runs = std::max(3, libfit::test::Sweeps() / 400);
  for (int c = 0; c < runs; ++c) {
    li::Interpolator ip;
    li::PlanError e;
    ASSERT_TRUE(ip.Load(PaperProgram(), li::Method::kDual, &e));
    // Random events: override changes, pause and resume.
    std::vector<std::pair<long, double>> events;  // (step, pct), pct < 0: pause, pct > 1000: resume
    long t = 0;
    for (int k = 0; k < 12; ++k) {
      t += std::uniform_int_distribution<long>(50, 900)(rng);
      const int kind = std::uniform_int_distribution<int>(0, 2)(rng);
      if (kind == 0) events.push_back({t, -1.0});
      else if (kind == 1) events.push_back({t, 2000.0});
      else events.push_back({t, std::uniform_real_distribution<double>(0.0, 150.0)(rng)});
    }
    events.push_back({t + 1000, 2000.0});
    events.push_back({t + 1001, 100.0});
    std::size_t next = 0;
    const RunResult d = Execute(ip, [&](long n, li::Interpolator& i) {
      while (next < events.size() && events[next].first == n) {
        const double v = events[next].second;
        if (v < 0) i.Pause();
        else if (v > 1000) i.Resume();
        else ASSERT_TRUE(i.SetOverride(v));
        ++next;
      }
    });
    ASSERT_TRUE(d.status_ok);
    EXPECT_LE(d.outside.max_abs_mm, 1e-6) << "run " << c;
    EXPECT_LE(d.outside_indep_max, 1e-6) << "run " << c;
    EXPECT_LT(EndError(ip, d.last), 1e-6);
    EXPECT_LE(ip.override_pct(), ip.plan().max_override_pct + 1e-12);
  }
}

TEST(Interp, PauseRampsDownThroughTheFilterAndResumes) {
  li::Interpolator ip;
  li::PlanError e;
  ASSERT_TRUE(ip.Load(PaperProgram(), li::Method::kDual, &e));
  li::JointSetpoint sp, prev;
  const long m = 800;  // dec ramp in samples
  for (long n = 0; n < 1500; ++n) ip.Tick(&prev);  // inside LP1/CP1 at cruise
  ip.Pause();
  long moving = 0;
  double max_err = 0.0;
  const auto geo = ip.geometry();
  for (long n = 0; n < 3 * m; ++n) {
    ASSERT_EQ(ip.Tick(&sp), li::Status::kWorking);
    const double step = std::hypot(sp.tcp.x_mm - prev.tcp.x_mm, sp.tcp.y_mm - prev.tcp.y_mm);
    if (step > 1e-12) moving = n + 1;
    if (sp.segment_prev < 0) max_err = std::max(max_err, li::PathDistance(geo, sp.tcp.x_mm, sp.tcp.y_mm));
    prev = sp;
  }
  // Comes to rest after the dec ramp (plus a running overlap), not instantly, then stays.
  EXPECT_GT(moving, m / 2);
  EXPECT_LE(moving, 2 * m);
  EXPECT_LE(max_err, 1e-6);
  ip.Resume();
  ip.Tick(&sp);
  ip.Tick(&sp);
  EXPECT_GT(std::hypot(sp.tcp.x_mm - prev.tcp.x_mm, sp.tcp.y_mm - prev.tcp.y_mm), 0.0);
  // The first step after resuming is the first step of the acc ramp: tiny.
  EXPECT_LT(std::hypot(sp.tcp.x_mm - prev.tcp.x_mm, sp.tcp.y_mm - prev.tcp.y_mm), 0.05);
}

TEST(Interp, SingleNeedsAccEqualDecEqualOverlap) {
  li::Program p = PaperProgram();
  p.segments[2].dec_s = 0.5;
  p.segments[2].overlap_s = 0.5;  // (0.8 would reach back into CP1: a dual-method error)
  li::Interpolator ip;
  li::PlanError e;
  EXPECT_FALSE(ip.Load(p, li::Method::kSingle, &e));
  EXPECT_EQ(e.segment, 2);
  EXPECT_EQ(e.field, "dec_s");
  EXPECT_NE(e.message.find("dual"), std::string::npos) << e.message;
  EXPECT_FALSE(ip.loaded());
  li::JointSetpoint sp;
  EXPECT_EQ(ip.Tick(&sp), li::Status::kNotLoaded);
  // The dual method takes it and stays exact.
  ASSERT_TRUE(ip.Load(p, li::Method::kDual, &e)) << e.Format();
  const RunResult d = Execute(ip);
  EXPECT_LE(d.outside_indep_max, 1e-6);
  EXPECT_LT(EndError(ip, d.last), 1e-6);
}

TEST(Interp, IndependentAccDecOverlapAndSecondOrder) {
  std::mt19937_64 rng(libfit::test::Seed() + 5);
  const int runs = std::max(4, libfit::test::Sweeps() / 200);
  for (int c = 0; c < runs; ++c) {
    li::Program p = PaperProgram();
    p.filter_order = 1 + c % 2;
    for (std::size_t i = 0; i < p.segments.size(); ++i) {
      auto& s = p.segments[i];
      s.acc_s = std::uniform_real_distribution<double>(0.05, 0.8)(rng);
      s.dec_s = std::uniform_real_distribution<double>(0.05, 0.8)(rng);
      if (c % 3 == 0) {
        s.overlap_s = 0.0;
        s.overlap_mm = std::uniform_real_distribution<double>(0.0, 300.0)(rng);
      } else {
        s.overlap_s = std::uniform_real_distribution<double>(0.0, 0.6)(rng);
      }
      s.speed_mm_s = std::uniform_real_distribution<double>(300.0, 1000.0)(rng);
    }
    li::Interpolator ip;
    li::PlanError e;
    ASSERT_TRUE(ip.Load(p, li::Method::kDual, &e)) << e.Format();
    const RunResult d = Execute(ip);
    ASSERT_TRUE(d.status_ok);
    EXPECT_LE(d.outside_indep_max, 1e-6) << "run " << c;
    EXPECT_LT(EndError(ip, d.last), 1e-6);
    // The next segment starts when the previous one has overlap_samples - 1
    // moving samples left; without overlap, on the sample after it stopped.
    const auto& sg = ip.plan().segments;
    for (std::size_t i = 0; i + 1 < sg.size(); ++i) {
      const long o = sg[i].overlap_samples;
      const long expect = o <= 1 ? sg[i].end_step + 1 : sg[i].end_step - o + 2;
      EXPECT_EQ(sg[i + 1].start_step, expect) << "run " << c << " junction " << i + 1 << " overlap " << o;
      EXPECT_EQ(sg[i].end_step - sg[i].start_step + 1, sg[i].duration_steps) << "run " << c << " segment " << i + 1;
    }
  }
}

TEST(Interp, ValidationNamesTheSegment) {
  li::PlanError e;
  {
    li::Program p = PaperProgram();
    p.segments[0].overlap_s = 3.0;
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_EQ(e.segment, 0);
    EXPECT_EQ(e.field, "overlap_s");
    EXPECT_NE(e.message.find("longer"), std::string::npos) << e.message;
  }
  {
    li::Program p = PaperProgram();
    p.segments[2].to.x_mm = -2500.0;  // beyond the reach
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_EQ(e.segment, 2);
    EXPECT_NE(e.message.find("unreachable"), std::string::npos) << e.message;
  }
  {
    // A line whose wrist point passes over the base axis (q2 = 180 deg).
    li::Program p = PaperProgram();
    p.start = {-400.0, 450.0, 90.0, 0.0};
    p.segments = {li::testing::Lp(400.0, 450.0, 90.0, 200.0, 0.2)};
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_EQ(e.segment, 0);
    EXPECT_NE(e.message.find("singularity"), std::string::npos) << e.message;
  }
  {
    li::Program p = PaperProgram();
    p.robot.joint_max[0] = 150.0;  // the path needs up to ~190 deg/s on joint 1
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_GE(e.segment, 0);
    EXPECT_NE(e.message.find("joint 1 speed"), std::string::npos) << e.message;
    EXPECT_NE(e.message.find("exceeds joint_max"), std::string::npos) << e.message;
  }
  {
    // Segments shorter than the overlap: a third segment would have to start.
    li::Program p = PaperProgram(2500.0);
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_NE(e.message.find("at most two segments"), std::string::npos) << e.message;
  }
  {
    li::Program p = PaperProgram();
    p.segments[1].via_x_mm = 0.5 * (-50.0 - 750.0);  // via on the chord: collinear
    p.segments[1].via_y_mm = 0.5 * (1110.0 + 410.0);
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_EQ(e.segment, 1);
    EXPECT_EQ(e.field, "via");
  }
  {
    // A PTP into the other elbow, then an LP: the LP would jump configuration.
    li::Program p = PaperProgram();
    li::SegmentSpec ptp;
    ptp.type = li::SegmentType::kPtp;
    ptp.to_joints = {60.0, -40.0, 70.0, 0.0};
    ptp.acc_s = ptp.dec_s = 0.2;
    p.segments.insert(p.segments.begin(), ptp);
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_EQ(e.segment, 1);
    EXPECT_NE(e.message.find("configuration"), std::string::npos) << e.message;
  }
  {
    li::Program p = PaperProgram();
    p.segments[3].acc_s = std::nan("");
    li::Interpolator ip;
    EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
    EXPECT_EQ(e.segment, 3);
    EXPECT_EQ(e.field, "acc_s");
  }
}

TEST(Interp, OverrideRejectsNaNAndClamps) {
  li::Interpolator ip;
  li::PlanError e;
  ASSERT_TRUE(ip.Load(PaperProgram(), li::Method::kDual, &e));
  EXPECT_FALSE(ip.SetOverride(std::nan("")));
  EXPECT_DOUBLE_EQ(ip.override_pct(), 100.0);
  EXPECT_TRUE(ip.SetOverride(1e9));
  EXPECT_DOUBLE_EQ(ip.override_pct(), ip.plan().max_override_pct);
  EXPECT_LE(ip.plan().max_override_pct, 150.0);
  EXPECT_TRUE(ip.SetOverride(-5.0));
  EXPECT_DOUBLE_EQ(ip.override_pct(), 0.0);
  // At 0 % nothing moves.
  li::JointSetpoint a, b;
  ip.Tick(&a);
  for (int i = 0; i < 100; ++i) ip.Tick(&b);
  EXPECT_EQ(a.q, b.q);
}

TEST(Interp, OptimalContinuousMotionVsStopAtEveryJunction) {
  li::Program stops = li::testing::GlassProgram();
  for (auto& s : stops.segments) s.overlap_s = 0.0;
  li::Interpolator ip;
  li::PlanError e;
  ASSERT_TRUE(ip.Load(stops, li::Method::kDual, &e)) << e.Format();
  const double t_stop = ip.plan().cycle_time_s;
  li::Program tuned = li::testing::GlassProgram();
  li::TuneOptions opt;
  opt.default_tol_mm = 5.0;
  li::TuneSummary sum;
  ASSERT_TRUE(li::TuneOverlaps(&tuned, opt, &sum, &e)) << e.Format();
  ASSERT_TRUE(ip.Load(tuned, li::Method::kDual, &e)) << e.Format();
  const double t_opt = ip.plan().cycle_time_s;
  EXPECT_NEAR(sum.cycle_time_s, t_opt, 1e-9);
  for (const auto& j : sum.junctions) {
    // Measured again, independently of the tuner's bookkeeping.
    const double dev = li::JunctionDeviation(tuned, j.segment);
    EXPECT_LE(dev, j.tol_mm + 1e-9) << "junction after segment " << j.segment + 1;
    if (j.tol_mm == 0.0) {
      EXPECT_LE(j.overlap_s, 0.0);
    }
    // Longest: a slightly longer overlap breaks the tolerance (unless at the segment limit).
    if (j.tol_mm > 0.0 && j.overlap_mm >= 0.0) {
      li::Program more = tuned;
      more.segments[j.segment].overlap_mm = j.overlap_mm + 2.0 * opt.length_resolution_mm;
      const double dev_more = li::JunctionDeviation(more, j.segment);
      const double len = ip.plan().segments[j.segment].geometry.length;
      if (j.overlap_mm + 2.0 * opt.length_resolution_mm < len) {
        EXPECT_GT(dev_more, j.tol_mm * 0.999);
      }
    }
  }
  const double reduction = 1.0 - t_opt / t_stop;
  std::printf("glass transfer: stop at every junction %.3f s, tuned continuous %.3f s, reduction %.1f %%\n", t_stop,
              t_opt, 100.0 * reduction);
  EXPECT_GT(reduction, 0.05);
}

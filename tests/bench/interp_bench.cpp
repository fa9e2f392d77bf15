// Interpolator cost per tick (single and dual) and a side-by-side with Orocos
// KDL (Path_RoundedComposite + VelocityProfile_Trap + Trajectory_Segment) on
// the same geometry, in the same process. Figures are printed as ratios.
//
//   build-interp/tests/bench/interp_bench --benchmark_min_time=0.2
//
// Compensator in the loop: the same ticks with the runtime
// Compensator (tests/consumer/comp.json, exact inverse) behind the
// LoopCompensator adapter of deflect interp --comp, against the same
// interpolator without it, in the same process (BM_Tick*Comp, and the
// "comp/plain" latency ratios printed first).
//
// Geometry: the first three segments of data/paths/paper_lp_cp.json
// (LP 590 mm, CP quarter arc R 700 mm, LP 820 mm), phi constant 90 deg,
// 1000 mm/s, ramps 0.8 s (KDL: max acceleration 1000 / 0.8 mm/s^2).
// (a) tangent LP-CP-LP: KDL's rounded composite with radius 700 is exactly
//     this geometry; ours runs each segment with its own filter and tunes
//     the overlaps to the corner tolerance.
// (b) sharp 90 deg LP-LP corner: KDL rounds it with the largest radius whose
//     measured deviation is within tol (bisection), ours overlaps the two LPs
//     within tol (the tuner).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <vector>

#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/path_error.hpp"
#include "libfit/interp/tuner.hpp"
#include "libfit/runtime/compensator.hpp"
#include "../../apps/loop_compensator.hpp"

#ifdef LIBFIT_HAVE_KDL
#include <kdl/path_roundedcomposite.hpp>
#include <kdl/rotational_interpolation_sa.hpp>
#include <kdl/trajectory_segment.hpp>
#include <kdl/velocityprofile_trap.hpp>
#endif

namespace li = libfit::interp;

namespace {

constexpr double kV = 1000.0, kRamp = 0.8, kTs = 0.001;

li::SegmentSpec Seg(li::SegmentType t, double x, double y, double vx = 0, double vy = 0) {
  li::SegmentSpec s;
  s.type = t;
  s.to = {x, y, 90.0, 0.0};
  s.via_x_mm = vx;
  s.via_y_mm = vy;
  s.speed_mm_s = kV;
  s.acc_s = s.dec_s = s.overlap_s = kRamp;
  return s;
}

li::Program Base() {
  li::Program p;
  p.robot.link_mm = {700.0, 700.0, 450.0};
  p.robot.joint_max = {210.0, 210.0, 250.0, 0.0};
  p.start = {540.0, 1110.0, 90.0, 0.0};
  return p;
}

// (a) LP-CP-LP, tangent.
li::Program Tangent() {
  li::Program p = Base();
  const double h = 700.0 * std::sqrt(0.5);
  p.segments = {Seg(li::SegmentType::kLp, -50.0, 1110.0),
                Seg(li::SegmentType::kCp, -750.0, 410.0, -50.0 - h, 410.0 + h),
                Seg(li::SegmentType::kLp, -750.0, -410.0)};
  return p;
}

// (b) LP-LP with a sharp corner at (-750, 1110).
li::Program Corner() {
  li::Program p = Base();
  p.segments = {Seg(li::SegmentType::kLp, -750.0, 1110.0), Seg(li::SegmentType::kLp, -750.0, -410.0)};
  return p;
}

struct Latency {
  double mean_ns = 0, p99_ns = 0, max_ns = 0;
  long ticks = 0;
};

Latency MeasureTicks(li::Interpolator& ip, int runs) {
  std::vector<double> ns;
  li::JointSetpoint sp;
  for (int r = 0; r < runs; ++r) {
    ip.Restart();
    for (;;) {
      const auto t0 = std::chrono::steady_clock::now();
      const li::Status st = ip.Tick(&sp);
      const auto t1 = std::chrono::steady_clock::now();
      ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
      if (st != li::Status::kWorking) break;
    }
  }
  Latency l;
  l.ticks = static_cast<long>(ns.size());
  for (double v : ns) l.mean_ns += v / ns.size();
  std::sort(ns.begin(), ns.end());
  l.p99_ns = ns[static_cast<std::size_t>(0.99 * (ns.size() - 1))];
  l.max_ns = ns.back();
  return l;
}

struct Motion {
  double cycle_s = 0, max_dev_mm = 0;
};

Motion RunOurs(const li::Program& p, li::Method m) {
  li::Interpolator ip;
  li::PlanError e;
  if (!ip.Load(p, m, &e)) {
    std::fprintf(stderr, "load failed: %s\n", e.Format().c_str());
    std::exit(1);
  }
  const auto geo = ip.geometry();
  Motion r;
  li::JointSetpoint sp;
  for (;;) {
    const li::Status st = ip.Tick(&sp);
    r.max_dev_mm = std::max(r.max_dev_mm, li::PathDistance(geo, sp.tcp.x_mm, sp.tcp.y_mm));
    if (st != li::Status::kWorking) break;
  }
  r.cycle_s = sp.t_s;
  return r;
}

#ifdef LIBFIT_HAVE_KDL
// KDL trajectory over waypoints, rounded with radius_mm (units: mm, s).
struct Kdl {
  std::unique_ptr<KDL::Trajectory_Segment> traj;
  KDL::Path* path_ = nullptr;
  KDL::VelocityProfile* prof_ = nullptr;
  // Trajectory_Segment::Pos(t) = path->Pos(profile->Pos(t)); the path length is
  // clamped because KDL asserts s <= length + 1e-12 (absolute, meant for m; we use mm).
  KDL::Frame Pos(double t) const {
    return path_->Pos(std::min(prof_->Pos(t), path_->PathLength()));
  }
  Kdl(const std::vector<std::pair<double, double>>& pts, double radius_mm) {
    auto* path = new KDL::Path_RoundedComposite(radius_mm, 1.0, new KDL::RotationalInterpolation_SingleAxis());
    for (const auto& [x, y] : pts) path->Add(KDL::Frame(KDL::Rotation::RotZ(M_PI / 2), KDL::Vector(x, y, 0.0)));
    path->Finish();
    auto* prof = new KDL::VelocityProfile_Trap(kV, kV / kRamp);
    prof->SetProfile(0.0, path->PathLength());
    traj = std::make_unique<KDL::Trajectory_Segment>(path, prof);
    path_ = path;
    prof_ = prof;
  }
};

Motion RunKdl(Kdl& k, const std::vector<li::SegmentGeometry>& geo) {
  Motion r;
  const double d = k.traj->Duration();
  for (long n = 0; n * kTs <= d + kTs; ++n) {
    const KDL::Frame f = k.Pos(std::min(d, n * kTs));
    r.max_dev_mm = std::max(r.max_dev_mm, li::PathDistance(geo, f.p.x(), f.p.y()));
  }
  r.cycle_s = std::ceil(d / kTs - 1e-9) * kTs;
  return r;
}
#endif

li::Interpolator* g_single = nullptr;
li::Interpolator* g_dual = nullptr;
li::Interpolator* g_single_comp = nullptr;
li::Interpolator* g_dual_comp = nullptr;

void TickLoop(benchmark::State& state, li::Interpolator* ip) {
  li::JointSetpoint sp;
  for (auto _ : state) {
    if (ip->Tick(&sp) != li::Status::kWorking) ip->Restart();
    benchmark::DoNotOptimize(sp);
  }
}
void BM_TickSingleComp(benchmark::State& state) { TickLoop(state, g_single_comp); }
void BM_TickDualComp(benchmark::State& state) { TickLoop(state, g_dual_comp); }
BENCHMARK(BM_TickSingleComp);
BENCHMARK(BM_TickDualComp);

void BM_TickSingle(benchmark::State& state) {
  li::JointSetpoint sp;
  for (auto _ : state) {
    if (g_single->Tick(&sp) != li::Status::kWorking) g_single->Restart();
    benchmark::DoNotOptimize(sp);
  }
}
BENCHMARK(BM_TickSingle);

void BM_TickDual(benchmark::State& state) {
  li::JointSetpoint sp;
  for (auto _ : state) {
    if (g_dual->Tick(&sp) != li::Status::kWorking) g_dual->Restart();
    benchmark::DoNotOptimize(sp);
  }
}
BENCHMARK(BM_TickDual);

#ifdef LIBFIT_HAVE_KDL
Kdl* g_kdl = nullptr;
void BM_KdlSamplePlusIk(benchmark::State& state) {
  li::ScaraKinematics kin({700.0, 700.0, 450.0}, 1);
  li::Joints q{0.0, 90.0, 0.0, 0.0};
  const double d = g_kdl->traj->Duration();
  double t = 0.0;
  for (auto _ : state) {
    const KDL::Frame f = g_kdl->Pos(t);
    double a, b, c, w;
    f.M.GetQuaternion(a, b, c, w);
    const double phi = 2.0 * std::atan2(c, w) * 180.0 / M_PI;
    kin.Inverse({f.p.x(), f.p.y(), phi, f.p.z()}, q, &q);
    benchmark::DoNotOptimize(q);
    t += kTs;
    if (t > d - 1e-9) t = 0.0;
  }
}
BENCHMARK(BM_KdlSamplePlusIk);
#endif

}  // namespace

int main(int argc, char** argv) {
  li::PlanError e;
  static li::Interpolator single, dual;
  if (!single.Load(Tangent(), li::Method::kSingle, &e) || !dual.Load(Tangent(), li::Method::kDual, &e)) {
    std::fprintf(stderr, "load failed: %s\n", e.Format().c_str());
    return 1;
  }
  g_single = &single;
  g_dual = &dual;
  // The runtime compensator in the loop, as deflect interp --comp runs it.
  static libfit::runtime::Compensator comp;
  libfit::runtime::LoadError le;
  if (comp.LoadPath(LIBFIT_SOURCE_DIR "/tests/consumer/comp.json", {}, &le) != libfit::runtime::LoadStatus::kOk) {
    std::fprintf(stderr, "comp load failed: %s\n", le.message.c_str());
    return 1;
  }
  static deflect::LoopCompensator loop(&comp);
  static li::Interpolator single_comp, dual_comp;
  single_comp.SetCompensator(&loop);
  dual_comp.SetCompensator(&loop);
  if (!single_comp.Load(Tangent(), li::Method::kSingle, &e) || !dual_comp.Load(Tangent(), li::Method::kDual, &e)) {
    std::fprintf(stderr, "load (comp) failed: %s\n", e.Format().c_str());
    return 1;
  }
  g_single_comp = &single_comp;
  g_dual_comp = &dual_comp;
  {
    // Interleaved, best of 5 mean per method: plain vs compensated.
    double ps = 1e30, pd = 1e30, cs = 1e30, cd = 1e30;
    for (int r = 0; r < 5; ++r) {
      ps = std::min(ps, MeasureTicks(single, 6).mean_ns);
      cs = std::min(cs, MeasureTicks(single_comp, 6).mean_ns);
      pd = std::min(pd, MeasureTicks(dual, 6).mean_ns);
      cd = std::min(cd, MeasureTicks(dual_comp, 6).mean_ns);
    }
    std::printf("compensator in the loop (tests/consumer/comp.json, exact inverse), mean ns/tick, best of 5:\n");
    std::printf("  single: plain %.1f  comp %.1f  comp/plain %.2f  (+%.1f ns)\n", ps, cs, cs / ps, cs - ps);
    std::printf("  dual:   plain %.1f  comp %.1f  comp/plain %.2f  (+%.1f ns)\n", pd, cd, cd / pd, cd - pd);
  }
  const Latency ls = MeasureTicks(single, 30), ld = MeasureTicks(dual, 30);
  std::printf("tick latency (steady_clock, %ld ticks each, includes ~20 ns clock overhead)\n", ls.ticks);
  std::printf("  single: mean %.0f ns  p99 %.0f ns  max %.0f ns\n", ls.mean_ns, ls.p99_ns, ls.max_ns);
  std::printf("  dual:   mean %.0f ns  p99 %.0f ns  max %.0f ns   dual/single mean %.2f\n", ld.mean_ns, ld.p99_ns,
              ld.max_ns, ld.mean_ns / ls.mean_ns);

#ifdef LIBFIT_HAVE_KDL
  {
    // Same clock around one KDL sample + the same SCARA IK (a tick's work in KDL terms).
    const std::vector<std::pair<double, double>> wp = {{540.0, 1110.0}, {-750.0, 1110.0}, {-750.0, -410.0}};
    Kdl k(wp, 700.0);
    li::ScaraKinematics kin({700.0, 700.0, 450.0}, 1);
    li::Joints q{0.0, 90.0, 0.0, 0.0};
    std::vector<double> ns;
    const double d = k.traj->Duration();
    for (int r = 0; r < 30; ++r) {
      for (double t = 0.0; t <= d; t += kTs) {
        const auto t0 = std::chrono::steady_clock::now();
        const KDL::Frame f = k.Pos(t);
        kin.Inverse({f.p.x(), f.p.y(), 90.0, f.p.z()}, q, &q);
        const auto t1 = std::chrono::steady_clock::now();
        benchmark::DoNotOptimize(q);
        ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
      }
    }
    double mean = 0.0;
    for (double v : ns) mean += v / ns.size();
    std::sort(ns.begin(), ns.end());
    std::printf("  KDL Pos + IK: mean %.0f ns  p99 %.0f ns  max %.0f ns   dual/KDL mean %.2f  single/KDL mean %.2f\n",
                mean, ns[static_cast<std::size_t>(0.99 * (ns.size() - 1))], ns.back(), ld.mean_ns / mean,
                ls.mean_ns / mean);
  }
#endif
  const Motion ms = RunOurs(Tangent(), li::Method::kSingle), md = RunOurs(Tangent(), li::Method::kDual);
  std::printf("(a) LP-CP-LP, acc = dec = overlap = 0.8 s\n");
  std::printf("  single: cycle %.3f s  max deviation %.3f mm\n", ms.cycle_s, ms.max_dev_mm);
  std::printf("  dual:   cycle %.3f s  max deviation %.3f mm\n", md.cycle_s, md.max_dev_mm);
#ifdef LIBFIT_HAVE_KDL
  const std::vector<std::pair<double, double>> wp_a = {{540.0, 1110.0}, {-750.0, 1110.0}, {-750.0, -410.0}};
  static Kdl kdl_a(wp_a, 700.0);
  g_kdl = &kdl_a;
  const auto geo_a = dual.geometry();
  const Motion ka = RunKdl(kdl_a, geo_a);
  std::printf("  KDL:    cycle %.3f s  max deviation %.2e mm (rounded composite = the programmed geometry)\n",
              ka.cycle_s, ka.max_dev_mm);
#endif
  for (double tol : {1.0, 5.0}) {
    for (int geom = 0; geom < 2; ++geom) {
      li::Program p = geom == 0 ? Tangent() : Corner();
      li::TuneOptions opt;
      opt.default_tol_mm = tol;
      li::TuneSummary sum;
      if (!li::TuneOverlaps(&p, opt, &sum, &e)) {
        std::fprintf(stderr, "tune failed: %s\n", e.Format().c_str());
        return 1;
      }
      const Motion mt = RunOurs(p, li::Method::kDual);
      std::printf("%s tol %.1f mm: dual tuned cycle %.3f s, max deviation %.3f mm", geom == 0 ? "(a) LP-CP-LP" : "(b) LP-LP corner",
                  tol, mt.cycle_s, mt.max_dev_mm);
#ifdef LIBFIT_HAVE_KDL
      li::Interpolator probe;
      probe.Load(geom == 0 ? Tangent() : Corner(), li::Method::kDual, &e);
      double r = 700.0;
      if (geom == 1) {
        // Largest rounding radius whose measured deviation stays within tol.
        double lo = 0.0, hi = 600.0;
        for (int it = 0; it < 40; ++it) {
          const double mid = 0.5 * (lo + hi);
          Kdl km(wp_a, mid);
          (RunKdl(km, probe.geometry()).max_dev_mm <= tol ? lo : hi) = mid;
        }
        r = lo;
      }
      Kdl k(wp_a, r);
      const Motion mk = RunKdl(k, probe.geometry());
      std::printf(" | KDL r %.1f mm: cycle %.3f s, max deviation %.3f mm | cycle ours/KDL %.3f", r, mk.cycle_s,
                  mk.max_dev_mm, mt.cycle_s / mk.cycle_s);
#endif
      std::printf("\n");
    }
  }
  std::fflush(stdout);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

// Tick() allocates nothing: global operator new is replaced in this executable
// and counts while the ticks run (dual, single, override, pause, compensation,
// and the runtime Compensator behind deflect interp --comp's adapter).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "../../apps/loop_compensator.hpp"
#include "libfit/interp/interpolator.hpp"
#include "libfit/runtime/compensator.hpp"
#include "programs.hpp"

namespace {
std::atomic<long> g_allocations{0};
std::atomic<bool> g_counting{false};
}  // namespace

void* operator new(std::size_t n) {
  if (g_counting.load()) ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  if (g_counting.load()) ++g_allocations;
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace li = libfit::interp;

namespace {

struct Comp final : li::ZCompensator {
  bool Inverse(double z, double x, double th, double* out) noexcept override { return Preview(z, x, th, out); }
  bool Preview(double z, double x, double th, double* out) const noexcept override {
    *out = z + 1e-6 * x * x * (1.0 + 0.1 * std::cos(th * M_PI / 180.0));
    return true;
  }
};

long CountTicks(li::Interpolator& ip) {
  li::JointSetpoint sp;
  long ticks = 0;
  g_allocations = 0;
  g_counting = true;
  for (long n = 0; n < 100000; ++n) {
    if (n == 700) ip.SetOverride(40.0);
    if (n == 1500) ip.Pause();
    if (n == 2600) ip.Resume();
    if (n == 3000) ip.SetOverride(100.0);
    ++ticks;
    if (ip.Tick(&sp) != li::Status::kWorking) break;
  }
  g_counting = false;
  EXPECT_GT(ticks, 1000);
  return g_allocations.load();
}

}  // namespace

TEST(InterpAlloc, CounterSeesAllocations) {
  g_allocations = 0;
  g_counting = true;
  auto* v = new std::vector<int>(100);
  g_counting = false;
  delete v;
  EXPECT_GE(g_allocations.load(), 2);  // the replacement is active
}

TEST(InterpAlloc, TickAllocatesNothing) {
  for (auto m : {li::Method::kDual, li::Method::kSingle}) {
    li::Interpolator ip;
    li::PlanError e;
    ASSERT_TRUE(ip.Load(li::testing::PaperProgram(), m, &e)) << e.Format();
    EXPECT_EQ(CountTicks(ip), 0) << li::ToString(m);
    ip.Restart();
    EXPECT_EQ(CountTicks(ip), 0) << li::ToString(m) << " after Restart";
  }
  {
    li::Interpolator ip;
    li::PlanError e;
    ASSERT_TRUE(ip.Load(li::testing::GlassProgram(), li::Method::kDual, &e)) << e.Format();
    EXPECT_EQ(CountTicks(ip), 0) << "glass transfer (PTP + LP)";
  }
  {
    li::Program p;
    p.robot.type = li::RobotType::kCylindrical;
    p.robot.r0_mm = 350.0;
    p.robot.e_mm = 25.0;
    p.robot.x_max_mm = 1800.0;
    p.start = {0.0, 700.0, 90.0, 500.0};
    p.segments = {li::testing::Lp(0.0, 1800.0, 90.0, 800.0, 0.4), li::testing::Lp(900.0, 1800.0, 90.0, 800.0, 0.4)};
    Comp comp;
    li::Interpolator ip;
    ip.SetCompensator(&comp);
    li::PlanError e;
    ASSERT_TRUE(ip.Load(p, li::Method::kDual, &e)) << e.Format();
    EXPECT_EQ(CountTicks(ip), 0) << "with compensation";
  }
}

TEST(InterpAlloc, RuntimeCompensatorInTheLoopAllocatesNothing) {
  // deflect interp --comp's loop: SCARA model inputs, the runtime Compensator
  // (exact inverse and Eq. 9, rate limited) behind LoopCompensator. The paper
  // path leaves the file's theta envelope (-90..180 deg): the clamp path runs too.
  for (bool eq9 : {false, true}) {
    for (auto policy : {libfit::runtime::EnvelopePolicy::kClamp}) {
      libfit::runtime::CompensatorOptions opt;
      opt.eq9 = eq9;
      opt.envelope_policy = policy;
      opt.max_step_dz_mm = 0.05;
      libfit::runtime::Compensator comp;
      libfit::runtime::LoadError le;
      ASSERT_EQ(comp.LoadPath(LIBFIT_SOURCE_DIR "/tests/consumer/comp.json", opt, &le),
                libfit::runtime::LoadStatus::kOk)
          << le.message;
      deflect::LoopCompensator loop(&comp);
      for (auto m : {li::Method::kDual, li::Method::kSingle}) {
        li::Interpolator ip;
        ip.SetCompensator(&loop);
        li::PlanError e;
        ASSERT_TRUE(ip.Load(li::testing::PaperProgram(), m, &e)) << e.Format();
        EXPECT_EQ(CountTicks(ip), 0) << li::ToString(m) << " eq9 " << eq9;
        EXPECT_GT(loop.last().dz_mm, 0.0);  // the compensator ran
      }
    }
  }
}

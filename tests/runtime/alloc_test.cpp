// Proves the per-cycle calls allocate nothing: this executable replaces the
// global operator new/delete with counting versions; Inverse() and Forward()
// over many poses (in and out of the envelope, NaN, capped, rate limited),
// and Step() of the lag filter, must leave the counter unchanged, while
// Load() is seen to allocate.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>

#include "fixtures.hpp"
#include "libfit/export/comp_file_writer.hpp"
#include "libfit/runtime/compensator.hpp"
#include "sweep.hpp"

namespace {
std::atomic<long> g_allocations{0};
}  // namespace

// The replacements pair malloc with free; GCC 12 sees operator new inlined
// against free and warns (-Wmismatched-new-delete) although the pair matches.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n == 0 ? 1 : n);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace libfit::runtime {
namespace {

using exporter::SerializeCompFile;

TEST(RuntimeAllocations, PerCycleCallsAllocateNothing) {
  for (const int variant : {0, 1, 2, 3}) {  // paper / general model, Eq. 9 / exact motor-z inverse
    const bool general = variant % 2 == 1;
    const CompFile f = general ? testing::GeneralComp() : testing::PaperComp();
    const std::string text = SerializeCompFile(f);
    CompensatorOptions o;
    o.max_abs_dz_mm = 3.0;     // some calls capped
    o.max_step_dz_mm = 0.5;    // some calls rate limited
    o.eq9 = variant < 2;
    Compensator c;
    const long before_load = g_allocations.load();
    LoadError e;
    ASSERT_EQ(c.Load(text, o, &e), LoadStatus::kOk) << e.Format();
    EXPECT_GT(g_allocations.load(), before_load);  // the counter works; Load allocates

    // Poses prepared before counting.
    std::mt19937_64 rng(test::Seed());
    const int n = test::Sweeps() * 5;
    std::vector<std::array<double, 5>> poses(static_cast<std::size_t>(n));
    for (auto& p : poses) {
      p = {std::uniform_real_distribution<double>(-300.0, 2500.0)(rng),
           std::uniform_real_distribution<double>(-100.0, 1700.0)(rng),
           std::uniform_real_distribution<double>(-720.0, 720.0)(rng),
           std::uniform_real_distribution<double>(-10.0, 200.0)(rng), static_cast<double>(rng() % 3)};
      if (rng() % 50 == 0) p[rng() % 5] = std::numeric_limits<double>::quiet_NaN();
      if (rng() % 50 == 0) p[rng() % 5] = -std::numeric_limits<double>::infinity();
    }
    std::array<int, 8> status_count{};
    volatile double sink = 0.0;  // keeps the calls from being optimised away
    const long before = g_allocations.load();
    for (const auto& p : poses) {
      const InverseResult r = c.Inverse(p[0], p[1], p[2], p.data() + 3);
      const ForwardResult fw = c.Forward(r.z_cmd_mm, p[1], p[2], p.data() + 3);
      sink = r.dz_mm + fw.z_mm;
      ++status_count[static_cast<std::size_t>(static_cast<int>(r.status) + 4)];
    }
    const long after = g_allocations.load();
    const double last = sink;
    static_cast<void>(last);
    EXPECT_EQ(after - before, 0) << (general ? "general" : "paper") << " model, eq9 " << o.eq9;
    // The sweep exercised the interesting paths.
    EXPECT_GT(status_count[4 + static_cast<int>(Status::kOk)], 0);
    EXPECT_GT(status_count[4 + static_cast<int>(Status::kLimited)], 0);
    EXPECT_GT(status_count[4 + static_cast<int>(Status::kNonFinite)], 0);
    std::printf("%s%s: %d inverse+forward calls, %ld allocations (ok %d, limited %d, non-finite %d)\n",
                general ? "general" : "paper", o.eq9 ? " (Eq. 9)" : " (exact)", n, after - before,
                status_count[4], status_count[5], status_count[2]);
  }
}

// LagFilter::kCompensator: Step (finite, NaN and inf readings, bad dt) then
// Inverse and Forward on the filter's state, every cycle.
TEST(RuntimeAllocations, LagFilterStepAllocatesNothing) {
  for (const bool eq9 : {false, true}) {
    CompensatorOptions o;
    o.lag_filter = LagFilter::kCompensator;
    o.max_step_dz_mm = 0.5;
    o.eq9 = eq9;
    Compensator c;
    LoadError e;
    ASSERT_EQ(c.Load(SerializeCompFile(testing::TempLagComp()), o, &e), LoadStatus::kOk) << e.Format();
    ASSERT_EQ(c.lag_channels().size(), 2u);
    std::mt19937_64 rng(test::Seed() + 17);
    const int n = test::Sweeps() * 5;
    // z, x, theta, then the channels: raw temp_C, arm_id, raw temp_C; dt_s.
    std::vector<std::array<double, 7>> cycles(static_cast<std::size_t>(n));
    for (auto& p : cycles) {
      const double temp_C = std::uniform_real_distribution<double>(18.0, 40.0)(rng);
      p = {std::uniform_real_distribution<double>(-300.0, 2500.0)(rng),
           std::uniform_real_distribution<double>(-100.0, 1700.0)(rng),
           std::uniform_real_distribution<double>(-720.0, 720.0)(rng),
           temp_C, static_cast<double>(1 + rng() % 2), temp_C,
           std::uniform_real_distribution<double>(0.0, 5.0)(rng)};
      if (rng() % 40 == 0) p[3 + 2 * (rng() % 2)] = std::numeric_limits<double>::quiet_NaN();
      if (rng() % 40 == 0) p[5] = std::numeric_limits<double>::infinity();
      if (rng() % 60 == 0) p[6] = rng() % 2 ? -1.0 : std::numeric_limits<double>::quiet_NaN();
    }
    std::array<int, 8> step_count{};
    volatile double sink = 0.0;
    const long before = g_allocations.load();
    for (const auto& p : cycles) {
      const StepResult s = c.Step(p[6], p.data() + 3);
      const InverseResult r = c.Inverse(p[0], p[1], p[2], p.data() + 3);
      const ForwardResult fw = c.Forward(r.z_cmd_mm, p[1], p[2], p.data() + 3);
      sink = r.dz_mm + fw.z_mm + c.lag_state(0);
      ++step_count[static_cast<std::size_t>(static_cast<int>(s.status) + 4)];
    }
    c.Reset();
    c.ResetLags();
    const long after = g_allocations.load();
    const double last = sink;
    static_cast<void>(last);
    EXPECT_EQ(after - before, 0) << "eq9 " << eq9;
    EXPECT_GT(step_count[4 + static_cast<int>(Status::kOk)], 0);
    EXPECT_GT(step_count[4 + static_cast<int>(Status::kLimited)], 0);    // a reading held
    EXPECT_GT(step_count[4 + static_cast<int>(Status::kNonFinite)], 0);  // a bad dt refused
    std::printf("lag filter%s: %d step+inverse+forward cycles, %ld allocations\n", eq9 ? " (Eq. 9)" : " (exact)", n,
                after - before);
  }
}

}  // namespace
}  // namespace libfit::runtime

// Planning limits (program.hpp kMaxFilterTaps, kMaxProgramSamples): Load
// simulates every sample of the program and its filters hold every ramp, so a
// program beyond them is a PlanError naming the segment and the field, refused
// before it is simulated. Found by fuzz_path_file: a 1e7-sample LP (1 s at
// 0.1 us) took 26 s to load, a 100000 s ramp ran out of memory
// (tests/fuzz/corpus/path_file/regress_slow_segment.json, regress_long_ramp.json).
#include <gtest/gtest.h>

#include <string>

#include "libfit/interp/interpolator.hpp"
#include "programs.hpp"

namespace li = libfit::interp;
namespace lt = libfit::interp::testing;

namespace {

// The paper's SCARA, one 100 mm LP from (1000, 500) along -x.
li::Program OneLine(double speed_mm_s, double ramp_s, double ts) {
  li::Program p;
  p.robot.link_mm = {700.0, 700.0, 450.0};
  p.sample_time_s = ts;
  p.start = {1000.0, 500.0, 0.0, 0.0};
  p.segments = {lt::Lp(900.0, 500.0, 0.0, speed_mm_s, ramp_s)};
  p.segments[0].overlap_s = 0.0;
  return p;
}

li::PlanError Refusal(const li::Program& p) {
  li::PlanError e;
  li::Interpolator ip;
  EXPECT_FALSE(ip.Load(p, li::Method::kDual, &e));
  EXPECT_FALSE(ip.loaded());
  return e;
}

bool Has(const std::string& s, const std::string& what) { return s.find(what) != std::string::npos; }

TEST(PlanLimits, AProgramLongerThanTheLimitIsRefused) {
  // 100 mm at 100 mm/s: 1 s, i.e. 1e7 samples at 0.1 us, 10 x kMaxProgramSamples.
  const li::PlanError e = Refusal(OneLine(100.0, 0.0, 1e-7));
  EXPECT_EQ(e.segment, 0);
  EXPECT_EQ(e.field, "speed_mm_s");
  EXPECT_TRUE(Has(e.message, "1e+07 samples")) << e.message;
  EXPECT_TRUE(Has(e.message, "1e+06 samples")) << e.message;
}

TEST(PlanLimits, TheLimitIsOnTheWholeProgram) {
  // Two LPs of 0.6 x kMaxProgramSamples each: the first plans, the second is refused.
  const double ts = 1e-6;  // 100 mm at 100 / 0.6 mm/s = 0.6 s = 6e5 samples
  li::Program p = OneLine(100.0 / 0.6, 0.0, ts);
  p.segments.push_back(lt::Lp(1000.0, 500.0, 0.0, 100.0 / 0.6, 0.0));
  const li::PlanError e = Refusal(p);
  EXPECT_EQ(e.segment, 1);
  EXPECT_EQ(e.field, "speed_mm_s");
  // One of them alone loads and runs its 6e5 samples.
  p.segments.pop_back();
  li::Interpolator ip;
  li::PlanError ok;
  ASSERT_TRUE(ip.Load(p, li::Method::kDual, &ok)) << ok.Format();
  EXPECT_GE(ip.plan().total_steps, 600000);
  EXPECT_LE(ip.plan().total_steps, li::kMaxProgramSamples);
}

TEST(PlanLimits, ARampLongerThanTheFilterIsRefused) {
  const double ts = 1e-3;
  for (const char* field : {"acc_s", "dec_s"}) {
    li::Program p = OneLine(100.0, 0.1, ts);
    double& v = std::string(field) == "acc_s" ? p.segments[0].acc_s : p.segments[0].dec_s;
    v = (li::kMaxFilterTaps + 1) * ts;
    const li::PlanError e = Refusal(p);
    EXPECT_EQ(e.segment, 0) << field;
    EXPECT_EQ(e.field, field);
    EXPECT_TRUE(Has(e.message, "a ramp has at most 100000 samples (100 s)")) << e.message;
  }
  li::Program p = OneLine(100.0, 0.1, ts);
  p.segments.push_back(lt::Lp(1000.0, 500.0, 0.0, 100.0, 0.1));
  p.segments[0].overlap_s = 1e9;  // used: the next segment starts that long before this one ends
  const li::PlanError e = Refusal(p);
  EXPECT_EQ(e.field, "overlap_s");
}

TEST(PlanLimits, ARampAtTheLimitPlans) {
  // acc = dec = kMaxFilterTaps samples: the filter holds it, and the 100 mm at
  // 10 mm/s, a rate rectangle of 1e4 samples through an m-tap moving average,
  // last 1e4 + m - 1 samples at 1 ms.
  const double ts = 1e-3;
  li::Program p = OneLine(10.0, li::kMaxFilterTaps * ts, ts);
  li::Interpolator ip;
  li::PlanError e;
  ASSERT_TRUE(ip.Load(p, li::Method::kDual, &e)) << e.Format();
  EXPECT_EQ(ip.plan().segments[0].acc.taps[0], li::kMaxFilterTaps);
  EXPECT_NEAR(ip.plan().segments[0].duration_steps, 10000 + li::kMaxFilterTaps - 1, 2);
}

TEST(PlanLimits, TooManySegmentsAreRefusedBeforeTheyAreWalked) {
  li::Program p = OneLine(100.0, 0.0, 1e-3);
  for (int k = 0; k < li::kMaxSegments; ++k)  // back and forth: kMaxSegments + 1 in all
    p.segments.push_back(lt::Lp(k % 2 ? 900.0 : 1000.0, 500.0, 0.0, 100.0, 0.0));
  const li::PlanError e = Refusal(p);
  EXPECT_EQ(e.segment, -1);
  EXPECT_EQ(e.field, "segments");
  EXPECT_TRUE(Has(e.message, "10001 segments, at most 10000")) << e.message;
}

TEST(PlanLimits, ValuesThePlanDoesNotUseAreNotLimited) {
  // jerk_s with filter_order 1, overlap_s of the last segment: ignored, so not refused.
  li::Program p = OneLine(100.0, 0.1, 1e-3);
  p.segments[0].jerk_s = 1e9;
  p.segments[0].overlap_s = 1e9;
  li::Interpolator ip;
  li::PlanError e;
  EXPECT_TRUE(ip.Load(p, li::Method::kDual, &e)) << e.Format();
}

}  // namespace

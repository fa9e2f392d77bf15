// The compensator's own first-order lag filter (LagFilter::kCompensator):
// the filtered state against the closed form of a step response, Inverse and
// Forward on it against the caller computing the lagged value
// (LagFilter::kCaller), and the state's life cycle: Load resets it, Reset()
// keeps it, ResetLags() clears it, no state -> kNonFinite, a NaN reading
// holds (kFlagSensorHeld), a bad dt is refused with the state unchanged.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "../../apps/loop_compensator.hpp"
#include "fixtures.hpp"
#include "libfit/export/comp_file_writer.hpp"
#include "libfit/runtime/compensator.hpp"
#include "sweep.hpp"

namespace libfit::runtime {
namespace {

using testing::TempLagComp;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTauFast_s = 600.0, kTauSlow_s = 1200.0;

CompensatorOptions Opts(LagFilter who) {
  CompensatorOptions o;
  o.lag_filter = who;
  return o;
}

// Channels array of TempLagComp: temp_C:lag600s, arm_id, temp_C:lag1200s.
struct Channels {
  double v[3];
};
Channels Raw(double temp_C, double arm = 1.0) { return {{temp_C, arm, temp_C}}; }

// Step response of y' = (x - y) / tau from y = x0, x = x1 from t = 0.
double Closed(double x0, double x1, double t_s, double tau_s) { return x1 + (x0 - x1) * std::exp(-t_s / tau_s); }

TEST(LagFilter, BindsLaggedChannelsAtLoad) {
  for (const LagFilter who : {LagFilter::kCaller, LagFilter::kCompensator}) {
    Compensator c;
    LoadError e;
    ASSERT_EQ(c.Load(exporter::SerializeCompFile(TempLagComp()), Opts(who), &e), LoadStatus::kOk) << e.Format();
    EXPECT_EQ(c.channel_names(), (std::vector<std::string>{"temp_C:lag600s", "arm_id", "temp_C:lag1200s"}));
    ASSERT_EQ(c.lag_channels().size(), 2u);
    EXPECT_EQ(c.lag_channels()[0].channel, 0);
    EXPECT_EQ(c.lag_channels()[0].source, "temp_C");
    EXPECT_EQ(c.lag_channels()[0].tau_s, kTauFast_s);
    EXPECT_EQ(c.lag_channels()[1].channel, 2);
    EXPECT_EQ(c.lag_channels()[1].source, "temp_C");
    EXPECT_EQ(c.lag_channels()[1].tau_s, kTauSlow_s);
    EXPECT_TRUE(std::isnan(c.lag_state(0)));
    EXPECT_TRUE(std::isnan(c.lag_state(2)));  // out of range
  }
  Compensator p;  // no lagged channel
  ASSERT_EQ(p.Load(testing::GeneralComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  EXPECT_TRUE(p.lag_channels().empty());
  const Channels none{{50.0, 1.0, 0.0}};
  EXPECT_EQ(p.Step(0.001, none.v).status, Status::kOk);
  EXPECT_EQ(p.Inverse(1000.0, 700.0, 30.0, none.v).status, Status::kOk);
}

// Step input 20 -> 27.5 degC at t = 0, cycles of random length (0.5 .. 1.5 ms,
// some 0 and some 2 s), one hour: both states follow the closed form, each
// with its own tau.
TEST(LagFilter, StepResponseMatchesClosedForm) {
  Compensator c;
  ASSERT_EQ(c.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  const double x0 = 20.0, x1 = 27.5;
  Channels ch = Raw(x0);
  StepResult r = c.Step(123.0, ch.v);  // first Step: starts at the reading, dt ignored
  ASSERT_EQ(r.status, Status::kOk);
  EXPECT_EQ(c.lag_state(0), x0);
  EXPECT_EQ(c.lag_state(1), x0);
  ch = Raw(x1);
  std::mt19937_64 rng(test::Seed());
  std::uniform_real_distribution<double> cycle(0.0005, 0.0015);
  double t = 0.0, worst = 0.0;
  long steps = 0;
  while (t < 3600.0) {
    const std::uint64_t k = rng() % 1000;
    const double dt = k == 0 ? 0.0 : k == 1 ? 2.0 : cycle(rng);
    ASSERT_EQ(c.Step(dt, ch.v).status, Status::kOk);
    t += dt;
    ++steps;
    if (steps % 997 == 0 || t >= 3600.0) {
      const double e0 = std::abs(c.lag_state(0) - Closed(x0, x1, t, kTauFast_s));
      const double e1 = std::abs(c.lag_state(1) - Closed(x0, x1, t, kTauSlow_s));
      worst = std::max({worst, e0, e1});
      ASSERT_LT(e0, 1e-11) << "t " << t;
      ASSERT_LT(e1, 1e-11) << "t " << t;
    }
  }
  // The two taus are different states: after an hour 1 - exp(-6) vs 1 - exp(-3) of the step.
  EXPECT_GT(c.lag_state(0) - c.lag_state(1), 0.3);
  std::printf("lag step response: %ld steps over %.0f s, max |state - closed form| %.3g degC\n", steps, t, worst);

  // Few long steps: exact for any split of dt (exp(-a) exp(-b) = exp(-(a+b))).
  Compensator d;
  ASSERT_EQ(d.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  d.Step(0.0, Raw(x0).v);
  double td = 0.0;
  for (const double dt : {1.0, 250.0, 0.001, 600.0, 1200.0, 3.5}) {
    d.Step(dt, Raw(x1).v);
    td += dt;
    EXPECT_NEAR(d.lag_state(0), Closed(x0, x1, td, kTauFast_s), 1e-13) << td;
    EXPECT_NEAR(d.lag_state(1), Closed(x0, x1, td, kTauSlow_s), 1e-13) << td;
  }
}

// Inverse/Forward on the compensator's state equal Inverse/Forward of a
// kCaller compensator fed the closed-form lagged values, on poses across
// the envelope during a warm-up ramp of the sensor.
TEST(LagFilter, InverseEqualsCallerFedLaggedValue) {
  for (const bool eq9 : {false, true}) {
    CompensatorOptions oc = Opts(LagFilter::kCompensator), ol = Opts(LagFilter::kCaller);
    oc.eq9 = ol.eq9 = eq9;
    Compensator comp, caller;
    ASSERT_EQ(comp.Load(TempLagComp(), oc, nullptr), LoadStatus::kOk);
    ASSERT_EQ(caller.Load(TempLagComp(), ol, nullptr), LoadStatus::kOk);
    std::mt19937_64 rng(test::Seed() + 1);
    const double x0 = 21.0, x1 = 34.0, dt = 0.25;
    comp.Step(dt, Raw(x0).v);
    double t = 0.0, worst = 0.0;
    int compared = 0;
    for (int i = 0; i < 20000; ++i) {
      const double arm = static_cast<double>(1 + rng() % 2);
      const Channels raw = Raw(x1, arm);
      ASSERT_EQ(comp.Step(dt, raw.v).status, Status::kOk);
      t += dt;
      if (i % 50 != 0) continue;
      const double z = std::uniform_real_distribution<double>(100.0, 2000.0)(rng);
      const double x = std::uniform_real_distribution<double>(0.0, 1500.0)(rng);
      const double th = std::uniform_real_distribution<double>(-100.0, 190.0)(rng);
      const Channels lagged{{Closed(x0, x1, t, kTauFast_s), arm, Closed(x0, x1, t, kTauSlow_s)}};
      comp.Reset();
      caller.Reset();
      // The raw array differs from the lagged one: the compensator must not read its lag slots.
      const InverseResult a = comp.Inverse(z, x, th, raw.v);
      const InverseResult b = caller.Inverse(z, x, th, lagged.v);
      ASSERT_EQ(a.status, b.status) << i;
      ASSERT_EQ(a.flags, b.flags) << i;
      ASSERT_NEAR(a.dz_mm, b.dz_mm, 1e-9) << i;
      ASSERT_NEAR(a.z_cmd_mm, b.z_cmd_mm, 1e-9) << i;
      for (std::size_t k = 0; k < 3; ++k) ASSERT_NEAR(a.J_dz_in[k], b.J_dz_in[k], 1e-9) << i;
      const ForwardResult fa = comp.Forward(a.z_cmd_mm, x, th, raw.v);
      const ForwardResult fb = caller.Forward(a.z_cmd_mm, x, th, lagged.v);
      ASSERT_EQ(fa.status, fb.status) << i;
      ASSERT_NEAR(fa.z_mm, fb.z_mm, 1e-9) << i;
      // Fed the state itself, the caller's answer is the same to the bit.
      const Channels same{{comp.lag_state(0), arm, comp.lag_state(1)}};
      caller.Reset();
      const InverseResult c2 = caller.Inverse(z, x, th, same.v);
      ASSERT_EQ(a.dz_mm, c2.dz_mm) << i;
      worst = std::max(worst, std::abs(a.dz_mm - b.dz_mm));
      ++compared;
    }
    // The lag mattered: dz at the start and end temperatures differ.
    const Channels cold{{x0, 1.0, x0}}, warm{{x1, 1.0, x1}};
    caller.Reset();
    const double dz_cold = caller.Inverse(1000.0, 1500.0, 0.0, cold.v).dz_mm;
    caller.Reset();
    EXPECT_GT(std::abs(caller.Inverse(1000.0, 1500.0, 0.0, warm.v).dz_mm - dz_cold), 0.05);
    std::printf("%s: %d poses, max |dz(kCompensator) - dz(kCaller, closed form)| %.3g mm\n", eq9 ? "Eq. 9" : "exact",
                compared, worst);
  }
}

TEST(LagFilter, NoStateIsNonFiniteAndLoadResetLagsClear) {
  Compensator c;
  ASSERT_EQ(c.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  const Channels raw = Raw(25.0);
  // Before the first Step: no state, no dz (held at 0), whatever the array holds.
  InverseResult r = c.Inverse(1000.0, 1500.0, 0.0, raw.v);
  EXPECT_EQ(r.status, Status::kNonFinite);
  EXPECT_EQ(r.dz_mm, 0.0);
  EXPECT_EQ(r.z_cmd_mm, 1000.0);
  EXPECT_EQ(c.Forward(1000.0, 1500.0, 0.0, raw.v).status, Status::kNonFinite);
  ASSERT_EQ(c.Step(0.001, raw.v).status, Status::kOk);
  r = c.Inverse(1000.0, 1500.0, 0.0, raw.v);
  ASSERT_EQ(r.status, Status::kOk);
  const double dz25 = r.dz_mm;
  EXPECT_NE(dz25, 0.0);
  // Warm up for 10 min, then an e-stop: Reset() keeps the temperature.
  for (int i = 0; i < 600; ++i) c.Step(1.0, Raw(30.0).v);
  const double y0 = c.lag_state(0), y1 = c.lag_state(1);
  EXPECT_NEAR(y0, Closed(25.0, 30.0, 600.0, kTauFast_s), 1e-11);
  c.Reset();
  EXPECT_EQ(c.lag_state(0), y0);
  EXPECT_EQ(c.lag_state(1), y1);
  r = c.Inverse(1000.0, 1500.0, 0.0, raw.v);
  EXPECT_EQ(r.status, Status::kOk);
  EXPECT_NE(r.dz_mm, dz25);
  // ResetLags(): no state until the next Step, which starts at its reading.
  c.ResetLags();
  EXPECT_TRUE(std::isnan(c.lag_state(0)));
  EXPECT_TRUE(std::isnan(c.lag_state(1)));
  EXPECT_EQ(c.Inverse(1000.0, 1500.0, 0.0, raw.v).status, Status::kNonFinite);
  ASSERT_EQ(c.Step(5000.0, raw.v).status, Status::kOk);
  EXPECT_EQ(c.lag_state(0), 25.0);
  EXPECT_EQ(c.lag_state(1), 25.0);
  c.Reset();
  EXPECT_EQ(c.Inverse(1000.0, 1500.0, 0.0, raw.v).dz_mm, dz25);
  // Load resets the states (same file, fresh compensator).
  c.Step(100.0, Raw(40.0).v);
  ASSERT_EQ(c.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  EXPECT_TRUE(std::isnan(c.lag_state(0)));
  EXPECT_EQ(c.Inverse(1000.0, 1500.0, 0.0, raw.v).status, Status::kNonFinite);
}

TEST(LagFilter, NonFiniteReadingHoldsAndIsReported) {
  Compensator c, caller;
  ASSERT_EQ(c.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  ASSERT_EQ(caller.Load(TempLagComp(), Opts(LagFilter::kCaller), nullptr), LoadStatus::kOk);
  // A NaN first reading: that state never starts, so Inverse has no dz.
  Channels ch{{kNaN, 1.0, 22.0}};
  StepResult s = c.Step(0.001, ch.v);
  EXPECT_EQ(s.status, Status::kLimited);
  EXPECT_EQ(s.flags, kFlagSensorHeld);
  EXPECT_EQ(s.held, 1u);
  EXPECT_TRUE(std::isnan(c.lag_state(0)));
  EXPECT_EQ(c.lag_state(1), 22.0);
  EXPECT_EQ(c.Inverse(1000.0, 1500.0, 0.0, ch.v).status, Status::kNonFinite);
  ch.v[0] = 22.0;
  EXPECT_EQ(c.Step(0.001, ch.v).status, Status::kOk);  // starts at 22
  EXPECT_EQ(c.lag_state(0), 22.0);
  for (int i = 0; i < 100; ++i) c.Step(1.0, Raw(26.0).v);
  const double y0 = c.lag_state(0), y1 = c.lag_state(1);
  // The sensor drops out (NaN, then inf) on slot 2 only: it holds, slot 0 moves.
  for (const double bad : {kNaN, kInf, -kInf}) {
    ch = Channels{{26.0, 1.0, bad}};
    const double before0 = c.lag_state(0);
    s = c.Step(1.0, ch.v);
    EXPECT_EQ(s.status, Status::kLimited);
    EXPECT_EQ(s.flags, kFlagSensorHeld);
    EXPECT_EQ(s.held, 2u);
    EXPECT_EQ(c.lag_state(1), y1);
    EXPECT_NEAR(c.lag_state(0), 26.0 + (before0 - 26.0) * std::exp(-1.0 / kTauFast_s), 1e-13);
    // Inverse and Forward say the input is held, with the dz of the held value.
    const Channels lagged{{c.lag_state(0), 1.0, y1}};
    const InverseResult a = c.Inverse(1000.0, 1500.0, 0.0, ch.v);
    const InverseResult b = caller.Inverse(1000.0, 1500.0, 0.0, lagged.v);
    EXPECT_EQ(a.status, Status::kLimited);
    EXPECT_EQ(a.flags, kFlagSensorHeld);
    EXPECT_EQ(a.dz_mm, b.dz_mm);
    const ForwardResult f = c.Forward(a.z_cmd_mm, 1500.0, 0.0, ch.v);
    EXPECT_EQ(f.status, Status::kLimited);
    EXPECT_EQ(f.flags, kFlagSensorHeld);
    EXPECT_NEAR(f.z_mm, 1000.0, 1e-9);
  }
  EXPECT_NE(c.lag_state(0), y0);
  // The reading comes back: no flag.
  EXPECT_EQ(c.Step(1.0, Raw(26.0).v).status, Status::kOk);
  EXPECT_EQ(c.Inverse(1000.0, 1500.0, 0.0, ch.v).flags, 0u);
}

TEST(LagFilter, BadTimeStepRefusedStateUnchanged) {
  Compensator c;
  ASSERT_EQ(c.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  for (const double dt : {-1e-9, -1.0, kNaN, kInf, -kInf})
    EXPECT_EQ(c.Step(dt, Raw(25.0).v).status, Status::kNonFinite) << dt;
  EXPECT_TRUE(std::isnan(c.lag_state(0)));  // not even started
  c.Step(0.0, Raw(25.0).v);
  c.Step(30.0, Raw(35.0).v);
  c.Step(1.0, Channels{{35.0, 1.0, kNaN}}.v);  // slot 2 held
  const double y0 = c.lag_state(0), y1 = c.lag_state(1);
  for (const double dt : {-1e-9, -1.0, kNaN, kInf, -kInf}) {
    const StepResult s = c.Step(dt, Raw(35.0).v);
    EXPECT_EQ(s.status, Status::kNonFinite) << dt;
    EXPECT_EQ(s.flags, 0u);
    EXPECT_EQ(c.lag_state(0), y0) << dt;
    EXPECT_EQ(c.lag_state(1), y1) << dt;
  }
  EXPECT_EQ(c.Inverse(1000.0, 1500.0, 0.0, Raw(35.0).v).flags, kFlagSensorHeld);  // the refused Step changed nothing
  EXPECT_EQ(c.Step(1.0, nullptr).status, Status::kNonFinite);
  EXPECT_EQ(c.lag_state(0), y0);
  // dt = 0 is a valid step that moves nothing.
  EXPECT_EQ(c.Step(0.0, Raw(35.0).v).status, Status::kOk);
  EXPECT_EQ(c.lag_state(0), y0);
  EXPECT_EQ(c.lag_state(1), y1);
}

TEST(LagFilter, CallerModeUnchanged) {
  Compensator c;
  ASSERT_EQ(c.Load(TempLagComp(), CompensatorOptions{}, nullptr), LoadStatus::kOk);
  EXPECT_EQ(c.options().lag_filter, LagFilter::kCaller);  // the default
  const Channels lagged{{24.0, 2.0, 23.0}};
  const InverseResult before = c.Inverse(1200.0, 1400.0, 45.0, lagged.v);
  ASSERT_EQ(before.status, Status::kOk);
  // Step is a no-op (also for a bad dt): no state, the array's values are used.
  EXPECT_EQ(c.Step(0.001, Raw(40.0).v).status, Status::kOk);
  EXPECT_EQ(c.Step(kNaN, Raw(kNaN).v).status, Status::kOk);
  EXPECT_TRUE(std::isnan(c.lag_state(0)));
  c.Reset();
  const InverseResult after = c.Inverse(1200.0, 1400.0, 45.0, lagged.v);
  EXPECT_EQ(after.status, Status::kOk);
  EXPECT_EQ(after.dz_mm, before.dz_mm);
  EXPECT_EQ(c.Forward(after.z_cmd_mm, 1400.0, 45.0, lagged.v).status, Status::kOk);
  // A NaN lagged value is the caller's input fault, as before.
  const Channels bad{{kNaN, 2.0, 23.0}};
  EXPECT_EQ(c.Inverse(1200.0, 1400.0, 45.0, bad.v).status, Status::kNonFinite);
}

TEST(LagFilter, NotLoadedBadOptionAndCopy) {
  Compensator c;
  EXPECT_EQ(c.Step(0.001, nullptr).status, Status::kNotLoaded);
  CompensatorOptions o;
  o.lag_filter = static_cast<LagFilter>(2);
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "lag_filter must be kCaller or kCompensator");
  LoadError e;
  EXPECT_EQ(c.Load(TempLagComp(), o, &e), LoadStatus::kInvalidValue);
  EXPECT_EQ(e.Format(), "invalid compensator options: lag_filter must be kCaller or kCompensator");
  // CopyLagStates: a preview copy catches up with the running compensator.
  ASSERT_EQ(c.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  Compensator probe = c;  // no state yet
  c.Step(0.0, Raw(20.0).v);
  c.Step(60.0, Raw(30.0).v);
  EXPECT_EQ(probe.Inverse(1000.0, 1500.0, 0.0, Raw(30.0).v).status, Status::kNonFinite);
  ASSERT_TRUE(probe.CopyLagStates(c));
  EXPECT_EQ(probe.lag_state(0), c.lag_state(0));
  EXPECT_EQ(probe.Inverse(1000.0, 1500.0, 0.0, Raw(30.0).v).dz_mm, c.Inverse(1000.0, 1500.0, 0.0, Raw(30.0).v).dz_mm);
  Compensator other;  // different lagged channels: refused, unchanged
  ASSERT_EQ(other.Load(testing::GeneralComp(7, "temp_C:lag300s"), Opts(LagFilter::kCompensator), nullptr),
            LoadStatus::kOk);
  EXPECT_FALSE(other.CopyLagStates(c));
  EXPECT_TRUE(std::isnan(other.lag_state(0)));
}

// The interpolator's adapter: Step through it, Preview (Load's dry run, on
// its copy) sees the running compensator's lag states.
TEST(LagFilter, LoopCompensatorStepsAndPreviews) {
  Compensator comp;
  ASSERT_EQ(comp.Load(TempLagComp(), Opts(LagFilter::kCompensator), nullptr), LoadStatus::kOk);
  deflect::LoopCompensator loop(&comp);  // copy taken before any Step
  loop.SetChannel(0, 25.0);
  loop.SetChannel(1, 2.0);
  loop.SetChannel(2, 25.0);
  double a = 0.0, b = 0.0;
  EXPECT_FALSE(loop.Preview(1000.0, 1500.0, 0.0, &a));  // no state yet
  EXPECT_FALSE(loop.Inverse(1000.0, 1500.0, 0.0, &b));
  EXPECT_EQ(loop.last().status, Status::kNonFinite);
  EXPECT_EQ(loop.Step(0.001).status, Status::kOk);
  loop.SetChannel(0, 31.0);
  loop.SetChannel(2, 31.0);
  for (int i = 0; i < 300; ++i) ASSERT_EQ(loop.Step(1.0).status, Status::kOk);
  EXPECT_NEAR(comp.lag_state(1), Closed(25.0, 31.0, 300.0, kTauSlow_s), 1e-12);
  ASSERT_TRUE(loop.Preview(1000.0, 1500.0, 0.0, &a));
  ASSERT_TRUE(loop.Inverse(1000.0, 1500.0, 0.0, &b));
  EXPECT_EQ(a, b);
  const Channels lagged{{comp.lag_state(0), 2.0, comp.lag_state(1)}};
  Compensator caller;
  ASSERT_EQ(caller.Load(TempLagComp(), Opts(LagFilter::kCaller), nullptr), LoadStatus::kOk);
  EXPECT_EQ(caller.Inverse(1000.0, 1500.0, 0.0, lagged.v).z_cmd_mm, b);
}

}  // namespace
}  // namespace libfit::runtime

// The diagnosis against simulated ground truth (libfit::sim), seeds and
// settings other than the bundled data: for each effect the simulator can
// add, a log with the effect undeclared leads to an effect on the right
// channel, and the exported compensation's error against truth comes back to
// the clean-data level (<= 1.5x the error of the same log/seed without the
// effect). A clean log: nothing added. Two effects at once: both found.
// --sweeps=N (N >= 4000) repeats every case over N / 2000 seeds.
#include <gtest/gtest.h>

#include <chrono>
#include <functional>

#include "diag_case.hpp"
#include "sweep.hpp"

namespace libfit::diag {
namespace {

using test::BaseScenario;
using test::RunCase;
using test::UsesChannel;

struct EffectCase {
  const char* name;
  std::function<void(sim::Scenario&)> program;  // both logs (levels, passes, channels)
  std::function<void(sim::Scenario&)> effect;   // the effect (undeclared)
  std::vector<std::string> channels;            // any of these is the right channel
  bool compensable;
};

std::vector<EffectCase> Cases() {
  return {
      {"bending", [](sim::Scenario&) {},
       [](sim::Scenario& s) {
         s.effects.bending.enabled = true;
         s.effects.bending.c3_mm = 1.2;
       },
       {"x_mm"}, true},
      {"payload",
       [](sim::Scenario& s) { s.program.passes = {sim::Pass{0.0, 0}, sim::Pass{60.0, 0}}; },
       [](sim::Scenario& s) {
         s.effects.payload.enabled = true;
         s.effects.payload.k_per_kg = 0.0025;
       },
       {"payload_kg"}, true},
      {"rail_T",
       [](sim::Scenario& s) {
         s.program.T_mm = {0.0, 950.0, 1900.0, 2850.0, 3800.0, 4750.0, 5700.0};
         s.program.x_steps = 4;
       },
       [](sim::Scenario& s) {
         s.effects.rail_T.enabled = true;
         s.effects.rail_T.terms = {{0.25, 9000.0, 25.0}, {0.08, 6000.0, 60.0}};
       },
       {"T_mm"}, true},
      {"drift", [](sim::Scenario& s) { s.write_channels = {"temp_C"}; },
       [](sim::Scenario& s) {
         s.effects.drift.enabled = true;
         s.effects.drift.tau_s = 500.0;
         s.effects.drift.mm_per_C = 0.05;
       },
       {"t_s", "temp_C"}, false /* either: checked below */},
      {"backlash", [](sim::Scenario&) {},
       [](sim::Scenario& s) {
         s.effects.backlash.enabled = true;
         s.effects.backlash.delta_mm = 0.25;
       },
       {"x_mm:direction"}, false},
      {"arm", [](sim::Scenario& s) { s.program.passes = {sim::Pass{0.0, 0}, sim::Pass{0.0, 1}}; },
       [](sim::Scenario& s) {
         s.effects.arm.enabled = true;
         s.effects.arm.scale = {1.0, 1.05};
       },
       {"arm_id"}, true},
      {"z_error",
       [](sim::Scenario& s) { s.program.z_mm = {0.0, 350.0, 700.0, 1050.0, 1400.0, 1750.0, 2100.0}; },
       [](sim::Scenario& s) {
         s.effects.z_error.enabled = true;
         s.effects.z_error.terms = {{0.2, 2600.0, 30.0}, {0.08, 1200.0, 0.0}};
       },
       {"z_mm"}, true},
  };
}

// One seed per case by default; --sweeps=N runs N / 2000 seeds (the sweep default is 2000).
int Seeds() { return std::max(1, libfit::test::Sweeps() / 2000); }

void CheckEffect(const EffectCase& c, std::uint64_t seed) {
  SCOPED_TRACE(std::string(c.name) + " seed " + std::to_string(seed));
  sim::Scenario clean = BaseScenario(seed);
  c.program(clean);
  sim::Scenario with = clean;
  c.effect(with);
  std::printf("[%s] seed %llu clean:\n", c.name, static_cast<unsigned long long>(seed));
  const auto rc = RunCase(clean, seed);
  std::printf("[%s] with the effect:\n", c.name);
  const auto re = RunCase(with, seed);
  EXPECT_TRUE(rc.diag.effects.empty()) << "clean log: " << rc.diag.effects.size() << " effects added, first '"
                                       << (rc.diag.effects.empty() ? "" : rc.diag.effects[0].candidate.name) << "'";
  ASSERT_FALSE(re.diag.effects.empty()) << "no effect found";
  bool right = false;
  for (const auto& e : re.diag.effects)
    for (const auto& ch : c.channels) right = right || UsesChannel(e, ch);
  EXPECT_TRUE(right) << "first effect '" << re.diag.effects[0].candidate.name << "' is not on " << c.channels[0];
  const auto& first = re.diag.effects[0];
  if (std::string(c.name) == "drift") {
    // Drift over time is a nuisance; the same drift on the temperature sensor is compensable.
    EXPECT_EQ(first.candidate.compensable, !UsesChannel(first, "t_s"));
  } else {
    EXPECT_EQ(first.candidate.compensable, c.compensable) << first.candidate.name;
  }
  EXPECT_LT(first.holdout_rms_after_mm, first.holdout_rms_before_mm);
  // Contract keys of the effects list.
  ASSERT_EQ(re.diag.effects_json.size(), re.diag.effects.size());
  for (const auto& j : re.diag.effects_json)
    for (const char* k : {"name", "channels", "compensable", "holdout_rms_before_mm", "holdout_rms_after_mm"})
      EXPECT_TRUE(j.contains(k)) << k;
  // Back to the clean-data level against truth; the baseline alone is not.
  const double ratio = re.truth_error_mm / rc.truth_error_mm;
  std::printf("[%s] truth error: clean %.4f mm, effect baseline %.4f mm, effect final %.4f mm, ratio %.3f\n", c.name,
              rc.truth_error_mm, re.baseline_error_mm, re.truth_error_mm, ratio);
  EXPECT_LE(ratio, 1.5);
}

class DiagEffect : public ::testing::TestWithParam<int> {};

TEST_P(DiagEffect, FoundAndCompensated) {
  const auto cases = Cases();
  const EffectCase& c = cases[static_cast<std::size_t>(GetParam())];
  for (int k = 0; k < Seeds(); ++k) CheckEffect(c, libfit::test::Seed() + 101 + 7 * static_cast<std::uint64_t>(GetParam()) + 1000 * static_cast<std::uint64_t>(k));
}

INSTANTIATE_TEST_SUITE_P(Effects, DiagEffect, ::testing::Range(0, 7), [](const ::testing::TestParamInfo<int>& i) {
  return std::string(Cases()[static_cast<std::size_t>(i.param)].name);
});

TEST(Diag, TwoEffectsBothFound) {
  for (int k = 0; k < Seeds(); ++k) {
    const std::uint64_t seed = libfit::test::Seed() + 577 + 1000 * static_cast<std::uint64_t>(k);
    sim::Scenario clean = BaseScenario(seed);
    clean.program.passes = {sim::Pass{0.0, 0}, sim::Pass{50.0, 0}};
    sim::Scenario with = clean;
    with.effects.payload.enabled = true;
    with.effects.payload.k_per_kg = 0.003;
    with.effects.backlash.enabled = true;
    with.effects.backlash.delta_mm = 0.2;
    std::printf("[two] clean:\n");
    const auto rc = RunCase(clean, seed);
    std::printf("[two] payload + backlash:\n");
    const auto re = RunCase(with, seed);
    EXPECT_TRUE(rc.diag.effects.empty());
    bool payload = false, backlash = false;
    for (const auto& e : re.diag.effects) {
      payload = payload || UsesChannel(e, "payload_kg");
      backlash = backlash || UsesChannel(e, "x_mm:direction");
    }
    EXPECT_TRUE(payload);
    EXPECT_TRUE(backlash);
    EXPECT_LE(re.truth_error_mm, 1.5 * rc.truth_error_mm);
  }
}

}  // namespace
}  // namespace libfit::diag

// An upgrade: a rail error along T of 1.0 mm over a 9000 mm period and 0.08 mm
// over 2500 mm, and a payload scaling of the sag (0.001 /kg at 0 and 80 kg),
// on 9 traverse positions. Round 1, with the payload's residual still there,
// prefers f6(T_mm) to f8(T_mm) within one standard error; once the payload is
// removed, f8's columns contain f6's, so beside f6 it is rank-deficient and was
// never held out: a false dir(T_mm) took the 2500 mm term instead. Held out on
// its directions outside the fit, f8 replaces f6. Truth: the simulator's rail
// and payload (diag_case.hpp TruthError, over measured and mid T positions).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <cstdio>
#include <string>

#include "diag_case.hpp"

namespace libfit::diag {
namespace {

sim::Scenario RailAndPayload() {
  const nlohmann::json j = nlohmann::json::parse(R"({
    "format": "deflect-scenario/1",
    "program": {"sample_rate_hz": 10, "z_mm": [0, 1200, 2400],
                "T_mm": [0, 875, 1750, 2625, 3500, 4375, 5250, 6125, 7000], "x_steps": 4,
                "passes": [{"payload_kg": 0}, {"payload_kg": 80}], "sweeps": [
        {"z_mm": 0, "theta_deg": 0, "x_from_mm": 300, "x_to_mm": 3420, "speed_mm_s": 3200, "accel_mm_s2": 6400, "cycles": 2},
        {"z_mm": 626, "theta_deg": 90, "x_from_mm": 300, "x_to_mm": 3420, "speed_mm_s": 3200, "accel_mm_s2": 6400, "cycles": 2},
        {"z_mm": 1526, "theta_deg": -90, "x_from_mm": 300, "x_to_mm": 3420, "speed_mm_s": 3200, "accel_mm_s2": 6400, "cycles": 2}]},
    "effects": {"rail_T": {"enabled": true, "terms": [{"amplitude_mm": 1.0, "period_mm": 9000, "phase_deg": 20},
                                                      {"amplitude_mm": 0.08, "period_mm": 2500, "phase_deg": 70}]},
                "payload": {"enabled": true, "k_per_kg": 0.001}}})");
  return sim::ParseScenario(j, "<upgrade test>");
}

int CountOn(const DiagnosisResult& d, const std::string& ch) {
  int n = 0;
  for (const auto& e : d.effects) n += test::UsesChannel(e, ch);
  return n;
}

TEST(Upgrade, AHigherOrderTakesThePlaceOfTheRailFoundFirst) {
  const sim::Scenario sc = RailAndPayload();
  const test::Run r = test::RunCase(sc, 1);
  ASSERT_EQ(r.diag.effects.size(), 2u);
  EXPECT_EQ(CountOn(r.diag, "payload_kg"), 1);
  ASSERT_EQ(CountOn(r.diag, "T_mm"), 1);
  const EffectResult& rail = r.diag.effects.back();
  EXPECT_EQ(rail.candidate.name, "f8(T_mm)");
  EXPECT_EQ(rail.replaces, "f6(T_mm)");
  for (const auto& b : r.diag.final_fit.spec.blocks()) EXPECT_NE(b.name, "f6(T_mm)");
  const auto& eff = r.diag.effects_json;
  ASSERT_EQ(eff.size(), 2u);
  EXPECT_EQ(eff[1].value("replaces", std::string()), "f6(T_mm)");
  EXPECT_TRUE(eff[0]["replaces"].is_null());
  // At the measured T levels, and between them (a polynomial through 9 levels
  // 875 mm apart, of a 2500 mm term: not the measured part).
  const double measured_mm = test::TruthError(sc, r.problem, r.diag.final_fit.fit.model, false);
  EXPECT_LT(measured_mm, 0.02);
  EXPECT_LT(r.truth_error_mm, 0.1 * r.baseline_error_mm);

  // Off: f6 stays and a false dir(T_mm) takes the rest.
  DiagnosisOptions off;
  off.upgrades = false;
  const test::Run r0 = test::RunCase(sc, 1, off);
  for (const auto& e : r0.diag.effects) EXPECT_TRUE(e.replaces.empty());
  const double off_mm = test::TruthError(sc, r0.problem, r0.diag.final_fit.fit.model, false);
  std::printf("  truth error at the measured T levels: %.4f mm, upgrades off %.4f mm\n", measured_mm, off_mm);
  EXPECT_GT(off_mm, 3.0 * measured_mm);
}

}  // namespace
}  // namespace libfit::diag

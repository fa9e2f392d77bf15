// Each effect beyond the paper's model is present in the generated log with
// its configured magnitude: the measured sag (tracker + truth pose) minus the
// independent paper model, regressed on the effect's channel. The same
// regression on the log without the effect gives zero.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "libfit/sim/simulator.hpp"
#include "sim_util.hpp"
#include "sweep.hpp"

using namespace libfit::sim;
using libfit::io::SampleClass;

namespace {

struct Row {
  double t, z, x, theta, T, payload, arm, dir, paper, residual;
};

// Settled, non-outlier rows with their residual against the paper model.
std::vector<Row> Residuals(const Scenario& s, std::uint64_t seed) {
  const SimOutput r = Simulate(s, seed);
  const auto& L = r.log;
  const auto* pl = L.Find("payload_kg");
  const auto* arm = L.Find("arm_id");
  std::vector<Row> out;
  double dir = -1;  // x direction from the log's own x history
  for (std::size_t i = 0; i < L.size(); ++i) {
    if (i > 0 && L.x_mm[i] != L.x_mm[i - 1]) dir = L.x_mm[i] > L.x_mm[i - 1] ? 1 : -1;
    if (r.rows[i].sample_class != SampleClass::kSettled || r.rows[i].outlier) continue;
    Row w{L.t_s[i] - s.program.start_time_s, L.z_mm[i], L.x_mm[i], L.theta_deg[i], L.T_mm[i],
          pl ? (*pl)[i] : 0.0, arm ? (*arm)[i] : 0.0, dir, 0, 0};
    w.paper = simtest::PaperIndependent(s, w.z, w.x, w.theta);
    w.residual = simtest::MeasuredSag(s, L, i) - w.paper;
    out.push_back(w);
  }
  return out;
}

std::vector<double> Fit(const std::vector<Row>& rows, const std::vector<std::function<double(const Row&)>>& f) {
  std::vector<std::vector<double>> X(f.size());
  std::vector<double> y;
  for (const Row& r : rows) {
    for (std::size_t k = 0; k < f.size(); ++k) X[k].push_back(f[k](r));
    y.push_back(r.residual);
  }
  return simtest::LeastSquares(X, y);
}

std::uint64_t SeedFor(int k) { return libfit::test::Seed() * 31 + static_cast<std::uint64_t>(k); }

double One(const Row&) { return 1.0; }

TEST(Effects, CleanLogHasOnlyThePaperModel) {
  const auto rows = Residuals(simtest::Small(), SeedFor(1));
  ASSERT_GT(rows.size(), 3000u);
  double s2 = 0;
  for (const Row& r : rows) s2 += r.residual * r.residual;
  EXPECT_LT(std::sqrt(s2 / rows.size()), 0.06);  // noise (~35 um) + residual ringing
  const auto b = Fit(rows, {One, [](const Row& r) { return std::pow(r.x / 3697.0, 3); }});
  EXPECT_NEAR(b[1], 0.0, 0.01);
}

TEST(Effects, XCubedBending) {
  Scenario s = simtest::Small();
  s.effects.bending.enabled = true;
  s.effects.bending.c3_mm = 1.2;
  s.effects.bending.c4_mm = 0.5;
  const auto cube = [](const Row& r) { return std::pow(r.x / 3697.0, 3); };
  const auto quart = [](const Row& r) { return std::pow(r.x / 3697.0, 4); };
  const auto b = Fit(Residuals(s, SeedFor(2)), {One, cube, quart});
  EXPECT_NEAR(b[1], 1.2, 0.03);
  EXPECT_NEAR(b[2], 0.5, 0.03);
}

TEST(Effects, PayloadScalesTheSag) {
  Scenario s = simtest::Small();
  s.program.passes = {{0.0, 0}, {80.0, 0}};
  s.effects.payload.enabled = true;
  s.effects.payload.k_per_kg = 0.0025;
  const auto f = [](const Row& r) { return r.paper * r.payload; };
  EXPECT_NEAR(Fit(Residuals(s, SeedFor(3)), {One, f})[1], 0.0025, 0.00005);
  s.effects.payload.enabled = false;  // channel written, effect off
  s.write_channels = {"payload_kg"};
  EXPECT_NEAR(Fit(Residuals(s, SeedFor(3)), {One, f})[1], 0.0, 0.00005);
}

TEST(Effects, RailErrorAlongT) {
  Scenario s = simtest::Small();
  s.program.z_mm = {1200.0};
  s.program.T_mm = {0, 1000, 2000, 3000, 4000, 5000, 6000, 7000};
  s.effects.rail_T.enabled = true;
  const auto& t = s.effects.rail_T.terms;
  ASSERT_EQ(t.size(), 2u);
  std::vector<std::function<double(const Row&)>> f = {One};
  for (const SineTerm& q : t) {
    f.push_back([q](const Row& r) { return std::sin(2 * std::numbers::pi * r.T / q.period_mm); });
    f.push_back([q](const Row& r) { return std::cos(2 * std::numbers::pi * r.T / q.period_mm); });
  }
  const auto b = Fit(Residuals(s, SeedFor(4)), f);
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double ph = t[k].phase_deg * std::numbers::pi / 180;
    // a sin(w T + ph) = a cos(ph) sin(w T) + a sin(ph) cos(w T)
    EXPECT_NEAR(b[1 + 2 * k], t[k].amplitude_mm * std::cos(ph), 0.01) << k;
    EXPECT_NEAR(b[2 + 2 * k], t[k].amplitude_mm * std::sin(ph), 0.01) << k;
  }
}

TEST(Effects, ZAxisErrorIndependentOfX) {
  Scenario s = simtest::Small();
  s.program.z_mm = {0, 300, 600, 900, 1200, 1500, 1800, 2100, 2400};
  s.program.x_steps = 3;
  s.program.theta_deg = {0.0};
  s.effects.z_error.enabled = true;
  const auto& t = s.effects.z_error.terms;
  std::vector<std::function<double(const Row&)>> f = {One};
  for (const SineTerm& q : t) {
    f.push_back([q](const Row& r) { return std::sin(2 * std::numbers::pi * r.z / q.period_mm); });
    f.push_back([q](const Row& r) { return std::cos(2 * std::numbers::pi * r.z / q.period_mm); });
  }
  f.push_back([](const Row& r) { return r.x / 3697.0; });  // no x dependence
  const auto b = Fit(Residuals(s, SeedFor(5)), f);
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double ph = t[k].phase_deg * std::numbers::pi / 180;
    EXPECT_NEAR(b[1 + 2 * k], t[k].amplitude_mm * std::cos(ph), 0.01) << k;
    EXPECT_NEAR(b[2 + 2 * k], t[k].amplitude_mm * std::sin(ph), 0.01) << k;
  }
  EXPECT_NEAR(b.back(), 0.0, 0.01);
}

TEST(Effects, ThermalDriftWithLaggedTemperature) {
  Scenario s = simtest::Small();
  s.effects.drift.enabled = true;
  s.effects.drift.tau_s = 300.0;
  s.effects.drift.sensor_lag_s = 90.0;
  const auto& d = s.effects.drift;
  const auto g = [tau = d.tau_s](const Row& r) { return 1.0 - std::exp(-r.t / tau); };
  const auto b = Fit(Residuals(s, SeedFor(6)), {One, g});
  EXPECT_NEAR(b[1], d.mm_per_C * d.rise_C, 0.01);
  EXPECT_NEAR(b[0], 0.0, 0.01);
  // temp_C follows the structure temperature through a first-order lag (closed form here).
  const SimOutput r = Simulate(s, SeedFor(7));
  const auto* temp = r.log.Find("temp_C");
  ASSERT_NE(temp, nullptr);
  double s1 = 0, s2 = 0, lag_sum = 0;
  for (std::size_t i = 0; i < r.log.size(); ++i) {
    const double t = r.log.t_s[i] - s.program.start_time_s, tau = d.tau_s, L = d.sensor_lag_s;
    const double y = d.ambient_C + d.rise_C * (1 - (tau * std::exp(-t / tau) - L * std::exp(-t / L)) / (tau - L));
    const double e = (*temp)[i] - y;
    s1 += e, s2 += e * e;
    lag_sum += r.rows[i].temp_struct_C - y;
  }
  const double n = static_cast<double>(r.log.size());
  EXPECT_NEAR(s1 / n, 0.0, 0.002);
  EXPECT_NEAR(std::sqrt(s2 / n), d.sensor_noise_C, 0.1 * d.sensor_noise_C);
  EXPECT_GT(lag_sum / n, 0.1);  // the sensor lags the warming structure
}

TEST(Effects, DirectionDependentBacklash) {
  Scenario s = simtest::Small();
  s.effects.backlash.enabled = true;
  s.effects.backlash.delta_mm = 0.25;
  const auto dir = [](const Row& r) { return r.dir; };
  EXPECT_NEAR(Fit(Residuals(s, SeedFor(8)), {One, dir})[1], 0.125, 0.005);
  s.effects.backlash.enabled = false;
  EXPECT_NEAR(Fit(Residuals(s, SeedFor(8)), {One, dir})[1], 0.0, 0.005);
}

TEST(Effects, PerArmStiffness) {
  Scenario s = simtest::Small();
  s.program.passes = {{0.0, 0}, {0.0, 1}};
  s.effects.arm.enabled = true;
  s.effects.arm.scale = {1.0, 1.07};
  const auto f = [](const Row& r) { return r.arm == 1 ? r.paper : 0.0; };
  EXPECT_NEAR(Fit(Residuals(s, SeedFor(9)), {One, f})[1], 0.07, 0.002);
}

}  // namespace

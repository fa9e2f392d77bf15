// Simulator tests: determinism, writer -> reader round trip, truth grid,
// measurement geometry, noise statistics, vibration, line of sight, re-lock,
// sample classes, split logs, scenario errors. Seeds differ from data/.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>
#include <set>
#include <sstream>

#include "libfit/io/error.hpp"
#include "libfit/io/log_writer.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/model/basis.hpp"
#include "libfit/sim/motion.hpp"
#include "libfit/sim/random.hpp"
#include "sim_util.hpp"
#include "sweep.hpp"

using libfit::io::SampleClass;
using namespace libfit::sim;

namespace {

std::string Written(const libfit::io::Log& log) {
  std::ostringstream o;
  libfit::io::WriteLog(o, log);
  return o.str();
}

TEST(Random, StandardEngineAndOwnTransforms) {
  // The 10000th output of a default-seeded mt19937_64 is fixed by the standard.
  std::mt19937_64 e;
  e.discard(9999);
  EXPECT_EQ(e(), 9981545732273789042ULL);
  Rng r(7, 1);
  double s = 0, s2 = 0, u_min = 1, u_max = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double v = r.Normal();
    s += v;
    s2 += v * v;
    const double u = r.Uniform();
    u_min = std::min(u_min, u);
    u_max = std::max(u_max, u);
  }
  EXPECT_NEAR(s / n, 0.0, 5.0 / std::sqrt(n));
  EXPECT_NEAR(s2 / n, 1.0, 0.015);
  EXPECT_GE(u_min, 0.0);
  EXPECT_LT(u_max, 1.0);
  Rng a(7, 1), b(7, 2);
  EXPECT_NE(a.Bits(), b.Bits());  // streams differ
}

TEST(Simulate, DeterministicForASeed) {
  const Scenario s = simtest::Small();
  const uint64_t seed = libfit::test::Seed() + 11;
  const std::string a = Written(Simulate(s, seed).log);
  const std::string b = Written(Simulate(s, seed).log);
  const std::string c = Written(Simulate(s, seed + 1).log);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_EQ(Simulate(s, seed).truth.dump(), Simulate(s, seed).truth.dump());
}

TEST(Simulate, WriteReadRoundTrip) {
  Scenario s = simtest::Small();
  s.effects.payload.enabled = true;
  s.effects.drift.enabled = true;
  s.effects.arm.enabled = true;
  s.effects.rail_T.enabled = true;
  s.program.passes = {{0.0, 0}, {60.0, 1}};
  s.program.T_mm = {0.0, 3000.0};
  s.program.z_mm = {1200.0};
  const SimOutput r = Simulate(s, libfit::test::Seed() + 12);
  const std::string text = Written(r.log);
  libfit::io::ReadOptions ro;
  libfit::io::ReadSummary sum;
  const libfit::io::Log back = libfit::io::ParseLog(text, "roundtrip.csv", ro, &sum);
  ASSERT_EQ(back.size(), r.log.size());
  EXPECT_EQ(back.metadata.at("x_max_mm"), "3697");
  EXPECT_EQ(back.metadata.at("z_max_mm"), "2400");
  EXPECT_EQ(back.metadata.at("robot_id"), "LTR-AD7FL1");
  EXPECT_EQ(back.metadata.at("seed"), std::to_string(libfit::test::Seed() + 12));
  for (const char* ch : {"payload_kg", "arm_id", "temp_C"}) EXPECT_NE(back.Find(ch), nullptr) << ch;
  std::size_t missing = 0;
  for (std::size_t i = 0; i < back.size(); ++i) {
    ASSERT_NEAR(back.t_s[i], r.log.t_s[i], 0.5e-4 + 1e-9);
    ASSERT_NEAR(back.z_mm[i], r.log.z_mm[i], 0.5e-4 + 1e-9);
    ASSERT_NEAR(back.theta_deg[i], r.log.theta_deg[i], 0.5e-4 + 1e-9);
    ASSERT_NEAR(back.x_mm[i], r.log.x_mm[i], 0.5e-4 + 1e-9);
    ASSERT_NEAR(back.T_mm[i], r.log.T_mm[i], 0.5e-4 + 1e-9);
    ASSERT_EQ(back.station[i], r.log.station[i]);
    ASSERT_EQ(back.measured(i), r.log.valid[i] == 1);
    if (!back.measured(i)) {
      ++missing;
      ASSERT_EQ(r.rows[i].sample_class, SampleClass::kNoMeasurement);
      continue;
    }
    ASSERT_NEAR(back.X_mm[i], r.log.X_mm[i], 0.5e-4 + 1e-9);
    ASSERT_NEAR(back.Y_mm[i], r.log.Y_mm[i], 0.5e-4 + 1e-9);
    ASSERT_NEAR(back.Z_mm[i], r.log.Z_mm[i], 0.5e-4 + 1e-9);
  }
  EXPECT_EQ(sum.missing_measurements, missing);
  EXPECT_GT(missing, 0u);  // line of sight and beam breaks produce gaps
}

TEST(Simulate, SplitLogsCarryTheClockOffset) {
  Scenario s = simtest::Small();
  s.split.clock_offset_s = -7.3125;
  s.split.controller_rate_hz = 25.0;
  s.split.controller_phase_s = 0.011;
  SimOptions o;
  o.split = true;
  const SimOutput r = Simulate(s, libfit::test::Seed() + 13, o);
  std::ostringstream tr, ct;
  libfit::io::WriteTrackerLog(tr, r.tracker_log, r.clock_offset_s);
  libfit::io::WriteControllerLog(ct, r.controller_log, 0.0);
  libfit::io::ReadOptions rt, rc;
  rt.kind = libfit::io::LogKind::kTracker;
  rc.kind = libfit::io::LogKind::kController;
  const auto T = libfit::io::ParseLog(tr.str(), "tracker.csv", rt);
  const auto C = libfit::io::ParseLog(ct.str(), "controller.csv", rc);
  ASSERT_EQ(T.size(), r.log.size());
  for (std::size_t i = 0; i < T.size(); i += 97) EXPECT_NEAR(T.t_s[i] - r.log.t_s[i], -7.3125, 1e-4);
  // Controller samples at its own instants; its axes are the motion at those instants.
  const Timeline tl(s);
  ASSERT_GT(C.size(), 10u);
  EXPECT_NEAR(C.t_s[1] - C.t_s[0], 0.04, 1e-4);
  EXPECT_NEAR(C.t_s[0], 0.011, 1e-4);
  for (std::size_t i = 0; i < C.size(); i += 53) {
    const MotionSample m = tl.At(C.t_s[i] - s.program.start_time_s);
    EXPECT_NEAR(C.x_mm[i], m.pos[kAxisX], 0.2);  // 0.1 ms time rounding at <= 1.6 m/s
  }
  EXPECT_EQ(r.truth["split"]["clock_offset_s"].get<double>(), -7.3125);
}

TEST(Truth, GridEqualsIndependentModel) {
  Scenario s = simtest::Small();
  s.effects.bending.enabled = true;
  s.effects.bending.c4_mm = -0.4;
  s.effects.payload.enabled = true;
  s.effects.arm.enabled = true;
  s.effects.rail_T.enabled = true;
  s.effects.z_error.enabled = true;
  s.program.passes = {{0.0, 0}, {80.0, 1}};
  const nlohmann::json g = TruthGrid(s);
  const auto& axes = g["axes"];
  ASSERT_EQ(axes.size(), 6u);
  std::vector<std::string> names;
  std::vector<std::vector<double>> vals;
  for (const auto& a : axes) {
    names.push_back(a["name"]);
    vals.push_back(a["values"].get<std::vector<double>>());
  }
  EXPECT_EQ(names, (std::vector<std::string>{"z_mm", "x_mm", "theta_deg", "T_mm", "payload_kg", "arm_id"}));
  const std::vector<double> dz = g["dz_mm"];
  std::size_t k = 0, checked = 0;
  for (double z : vals[0])
    for (double x : vals[1])
      for (double th : vals[2])
        for (double T : vals[3])
          for (double pl : vals[4])
            for (double arm : vals[5]) {
              const double u = x / s.robot.x_max_mm;
              const double fork = (simtest::PaperIndependent(s, z, x, th) + 1.5 * u * u * u - 0.4 * u * u * u * u) *
                                  (1 + 0.003 * pl) * s.effects.arm.scale[static_cast<std::size_t>(arm)];
              const double expect = fork + simtest::SineSum(s.effects.rail_T.terms, T) +
                                    simtest::SineSum(s.effects.z_error.terms, z);
              ASSERT_NEAR(dz[k], expect, 1e-9) << z << " " << x << " " << th;
              ++k, ++checked;
            }
  EXPECT_EQ(checked, dz.size());
  // Clean grid at the node points equals delta_ij exactly (paper Eq. 6-7 definition).
  Scenario c = simtest::Small();
  const nlohmann::json gc = TruthGrid(c);
  const std::vector<double> dc = gc["dz_mm"];
  const auto zs = gc["axes"][0]["values"].get<std::vector<double>>();
  const auto xs = gc["axes"][1]["values"].get<std::vector<double>>();
  const auto ts = gc["axes"][2]["values"].get<std::vector<double>>();
  const double znodes[3] = {0, 1200, 2400}, tnodes[4] = {-90, 0, 90, 180};
  int hits = 0;
  for (std::size_t a = 0; a < zs.size(); ++a)
    for (std::size_t b = 0; b < xs.size(); ++b)
      for (std::size_t t = 0; t < ts.size(); ++t)
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 4; ++j)
            if (zs[a] == znodes[i] && xs[b] == c.robot.x_max_mm && ts[t] == tnodes[j]) {
              EXPECT_NEAR(dc[(a * xs.size() + b) * ts.size() + t], c.robot.deltas_mm[i][j], 1e-9);
              ++hits;
            }
  EXPECT_EQ(hits, 12);
}

TEST(Simulate, MeasurementGeometryMatchesContract) {
  // Noise-free: the base-frame point from the tracker and the truth pose gives
  // x, y per docs/model.md and the sag of the truth rows.
  Scenario s = simtest::Quiet(simtest::Small());
  s.effects.bending.enabled = true;
  s.effects.backlash.enabled = true;
  const SimOutput r = Simulate(s, libfit::test::Seed() + 14);
  std::size_t n = 0;
  double max_settled_vib = 0;
  for (std::size_t i = 0; i < r.log.size(); ++i) {
    if (r.log.valid[i] == 0) continue;
    const auto P = simtest::BaseFromTracker(s.stations[static_cast<std::size_t>(r.log.station[i])], r.log.X_mm[i],
                                            r.log.Y_mm[i], r.log.Z_mm[i]);
    const double th = r.log.theta_deg[i] * std::numbers::pi / 180, rr = s.robot.r0_mm + r.log.x_mm[i];
    ASSERT_NEAR(P[0], r.log.T_mm[i] + rr * std::cos(th) - s.robot.e_mm * std::sin(th), 2e-4);
    ASSERT_NEAR(P[1], rr * std::sin(th) + s.robot.e_mm * std::cos(th), 2e-4);
    ASSERT_NEAR(r.log.z_mm[i] - P[2], r.rows[i].sag_mm, 2e-4);
    if (r.rows[i].sample_class == SampleClass::kSettled) {
      // Settled: static sag (independent paper model + the effects) up to the residual ringing.
      const double u = r.log.x_mm[i] / s.robot.x_max_mm;
      const double expect = simtest::PaperIndependent(s, r.log.z_mm[i], r.log.x_mm[i], r.log.theta_deg[i]) +
                            1.5 * u * u * u + r.rows[i].backlash_mm;
      max_settled_vib = std::max(max_settled_vib, std::abs(r.log.z_mm[i] - P[2] - expect));
    }
    ++n;
  }
  EXPECT_GT(n, 1000u);
  EXPECT_LT(max_settled_vib, 0.06);  // ringing left 2 s after a stop (zeta 0.1, 3 Hz)
}

TEST(Simulate, NoiseStatisticsMatchConfiguration) {
  Scenario s = simtest::Small();
  s.robot.vibration.enabled = false;
  s.tracker.beam_breaks_per_min = 0;
  s.tracker.outlier_rate = 0;
  s.tracker.relock_samples = 0;
  s.tracker.noise_um = 10;
  s.tracker.noise_um_per_m = 3;
  const SimOutput r = Simulate(s, libfit::test::Seed() + 15);
  double sum[3] = {}, sum2[3] = {};
  double near_s2 = 0, far_s2 = 0, near_sig2 = 0, far_sig2 = 0;
  std::size_t n = 0, nn = 0, nf = 0;
  for (std::size_t i = 0; i < r.log.size(); ++i) {
    if (r.log.valid[i] == 0) continue;
    const auto& t = r.rows[i];
    // The configured sigma from the true distance, computed here.
    const auto& st = s.stations[static_cast<std::size_t>(t.station)];
    const double d = std::sqrt(t.X_true_mm * t.X_true_mm + t.Y_true_mm * t.Y_true_mm + t.Z_true_mm * t.Z_true_mm);
    (void)st;
    const double sigma = (10.0 + 3.0 * d / 1000.0) / 1000.0;
    ASSERT_NEAR(t.sigma_mm, sigma, 1e-12);
    const double e[3] = {r.log.X_mm[i] - t.X_true_mm, r.log.Y_mm[i] - t.Y_true_mm, r.log.Z_mm[i] - t.Z_true_mm};
    for (int k = 0; k < 3; ++k) {
      sum[k] += e[k] / sigma;
      sum2[k] += e[k] * e[k] / (sigma * sigma);
    }
    const double e2 = (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) / 3;
    if (d < 7000) near_s2 += e2, near_sig2 += sigma * sigma, ++nn;
    if (d > 9500) far_s2 += e2, far_sig2 += sigma * sigma, ++nf;
    ++n;
  }
  ASSERT_GT(n, 5000u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(sum[k] / n, 0.0, 4.0 / std::sqrt(n)) << k;
    // 4-decimal output quantisation adds (1e-4)^2/12 mm^2: negligible against (>= 25 um)^2.
    EXPECT_NEAR(std::sqrt(sum2[k] / n), 1.0, 0.03) << k;
  }
  // Distance dependence: the far/near variance ratio follows the configured sigmas.
  ASSERT_GT(nn, 500u);
  ASSERT_GT(nf, 500u);
  EXPECT_NEAR((far_s2 / nf) / (near_s2 / nn), (far_sig2 / nf) / (near_sig2 / nn), 0.12);
  EXPECT_GT((far_sig2 / nf) / (near_sig2 / nn), 1.3);
}

TEST(Simulate, VibrationRingsAndDecaysAtConfiguredRate) {
  Scenario s = simtest::Quiet(simtest::Small());
  s.robot.vibration.freq_hz = 4.0;
  s.robot.vibration.damping = 0.06;
  s.program.sample_rate_hz = 200.0;
  s.program.theta_deg = {0.0};
  s.program.z_mm = {600.0};
  s.program.x_steps = 2;
  Sweep w;
  w.theta_deg = 0;
  w.z_mm = 600;
  w.cycles = 1;
  w.dwell_s = 6.0;
  s.program.sweeps = {w};
  const SimOutput r = Simulate(s, libfit::test::Seed() + 16);
  // The sweep's final stop: the last x move to x_from before the long dwell.
  const Timeline tl(s);
  double t_stop = -1;
  for (const Segment& g : tl.segments())
    if (g.dwell_s == 6.0 && g.move_s > 0) t_stop = g.t0_s + g.move_s;
  ASSERT_GT(t_stop, 0);
  std::vector<double> t, v;
  for (std::size_t i = 0; i < r.rows.size(); ++i) {
    const double tt = r.rows[i].t_s - s.program.start_time_s;
    if (tt >= t_stop && tt < t_stop + 5.5) t.push_back(tt - t_stop), v.push_back(r.rows[i].sag_mm - r.rows[i].sag_static_mm);
  }
  // Peaks of |v| (local maxima) -> log decrement; zero crossings -> damped frequency.
  std::vector<double> pt, pv;
  std::vector<double> zc;
  for (std::size_t i = 1; i + 1 < v.size(); ++i) {
    if (std::abs(v[i]) >= std::abs(v[i - 1]) && std::abs(v[i]) > std::abs(v[i + 1])) pt.push_back(t[i]), pv.push_back(std::abs(v[i]));
    if ((v[i] > 0) != (v[i + 1] > 0)) zc.push_back(t[i] - v[i] * (t[i + 1] - t[i]) / (v[i + 1] - v[i]));
  }
  ASSERT_GT(pv.size(), 10u);
  EXPECT_GT(pv.front(), 0.3);  // the stop excites the mode visibly (mm)
  const double wn = 2 * std::numbers::pi * 4.0, zeta = 0.06;
  const double fd = 4.0 * std::sqrt(1 - zeta * zeta);
  const double f_meas = (zc.size() - 1) / (2.0 * (zc.back() - zc.front()));
  EXPECT_NEAR(f_meas, fd, 0.02 * fd);
  // Envelope decay rate zeta * wn from a log-linear fit of the peaks.
  std::vector<std::vector<double>> X = {std::vector<double>(pt.size(), 1.0), pt};
  std::vector<double> y;
  for (double p : pv) y.push_back(std::log(p));
  const auto b = simtest::LeastSquares(X, y);
  EXPECT_NEAR(-b[1], zeta * wn, 0.1 * zeta * wn);
  // 5 s after the stop the ringing is below 1 um... decayed by exp(-zeta wn 5).
  EXPECT_LT(std::abs(v.back()), pv.front() * std::exp(-zeta * wn * 4.5));
}

TEST(Simulate, LineOfSightRespected) {
  const Scenario s = simtest::Small();
  const SimOutput r = Simulate(s, libfit::test::Seed() + 17);
  std::set<std::pair<int, int>> seen;  // (station, theta node) with settled data
  std::size_t hidden = 0;
  for (std::size_t i = 0; i < r.log.size(); ++i) {
    const Station& st = s.stations[static_cast<std::size_t>(r.log.station[i])];
    const bool visible = st.Sees(r.log.theta_deg[i]);
    if (r.log.valid[i] == 1) {
      ASSERT_TRUE(visible) << "row " << i << " theta " << r.log.theta_deg[i];
      if (r.rows[i].sample_class == SampleClass::kSettled) seen.insert({r.log.station[i], static_cast<int>(std::lround(r.log.theta_deg[i]))});
    }
    if (!visible) {
      ++hidden;
      ASSERT_EQ(r.log.valid[i], 0);
    }
  }
  EXPECT_GT(hidden, 0u);  // the rotation to theta = -90 at station 1 passes hidden directions
  // Station 0 (front) sees -90, 0, 90; station 1 (back) sees 90, 180, -90.
  EXPECT_EQ(seen, (std::set<std::pair<int, int>>{{0, -90}, {0, 0}, {0, 90}, {1, -90}, {1, 90}, {1, 180}}));
}

TEST(Simulate, RelockGlitchesAndClasses) {
  Scenario s = simtest::Small();
  s.tracker.beam_breaks_per_min = 4.0;
  s.tracker.relock_samples = 3;
  s.tracker.outlier_rate = 0.002;
  const SimOutput r = Simulate(s, libfit::test::Seed() + 18);
  const auto& L = r.log;
  std::size_t gaps = 0, relock = 0, outliers = 0;
  for (std::size_t i = 0; i < L.size(); ++i) {
    const auto& t = r.rows[i];
    if (t.outlier) {
      ++outliers;
      const double e = std::hypot(L.X_mm[i] - t.X_true_mm, L.Y_mm[i] - t.Y_true_mm, L.Z_mm[i] - t.Z_true_mm);
      EXPECT_GT(e, 1.0 - 0.5 - 0.01);
    }
    if (L.valid[i] == 1 && (i == 0 || L.valid[i - 1] == 0)) {
      ++gaps;
      for (std::size_t k = i; k < i + 3 && k < L.size() && L.valid[k] == 1; ++k) {
        EXPECT_EQ(r.rows[k].sample_class, SampleClass::kRelock);
        const double e = std::hypot(L.X_mm[k] - r.rows[k].X_true_mm, L.Y_mm[k] - r.rows[k].Y_true_mm, L.Z_mm[k] - r.rows[k].Z_true_mm);
        if (!r.rows[k].outlier) {
          EXPECT_NEAR(e, r.rows[k].glitch_mm, 0.25) << k;  // glitch + noise
        }
        EXPECT_GE(r.rows[k].glitch_mm, 0.05);
        EXPECT_LE(r.rows[k].glitch_mm, 0.5);
      }
    }
    if (t.sample_class == SampleClass::kRelock) ++relock;
    // Dynamic vs settled from the motion itself.
    if (i > 0 && t.sample_class == SampleClass::kSettled) {
      ASSERT_EQ(L.x_mm[i], L.x_mm[i - 1]);
      ASSERT_EQ(L.z_mm[i], L.z_mm[i - 1]);
      ASSERT_EQ(L.theta_deg[i], L.theta_deg[i - 1]);
    }
  }
  EXPECT_GT(gaps, 10u);
  EXPECT_LE(relock, 3 * gaps);
  EXPECT_GE(relock, 3 * gaps - 3);  // a gap may start less than 3 samples after the last
  EXPECT_EQ(r.truth["samples"]["outliers"].get<std::size_t>(), outliers);
  EXPECT_GT(outliers, 0u);
  // Settled rows are at least settle_s after the last motion.
  const Timeline tl(s);
  for (std::size_t i = 0; i < L.size(); i += 7)
    if (r.rows[i].sample_class == SampleClass::kSettled) {
      const MotionSample m = tl.At(L.t_s[i] - s.program.start_time_s);
      ASSERT_FALSE(m.moving);
      ASSERT_GE(m.since_motion_s, s.classes.settle_s - 1e-9);
    }
}

TEST(Motion, EachStopApproachedFromBothSides) {
  const Scenario s = simtest::Small();
  const Timeline tl(s);
  std::set<std::pair<long, int>> approaches;  // (x, direction) of dwell stops
  for (const Segment& g : tl.segments()) {
    const Trapezoid& x = g.axes[kAxisX];
    if (x.p1 != x.p0) approaches.insert({std::lround(x.p1), x.p1 > x.p0 ? 1 : -1});
    // Trapezoid limits (speed_fraction 0.5 of Table 3 speeds).
    EXPECT_LE(x.v, 0.5 * 3200 + 1e-9);
    EXPECT_LE(g.axes[kAxisZ].v, 0.5 * 1100 + 1e-9);
  }
  for (int k = 1; k + 1 < s.program.x_steps; ++k) {
    const long x = std::lround(s.robot.x_max_mm * k / (s.program.x_steps - 1));
    EXPECT_TRUE(approaches.count({x, 1})) << x;
    EXPECT_TRUE(approaches.count({x, -1})) << x;
  }
  // Trapezoid: position continuous, reaches the target, peak speed respected.
  const Trapezoid t = Trapezoid::Make(100.0, 3000.0, 1600.0, 6400.0);
  double p, v, a, prev = 100.0;
  for (double tau = 0; tau <= t.duration() + 0.01; tau += 0.001) {
    t.At(tau, &p, &v, &a);
    ASSERT_LE(std::abs(p - prev), 1600.0 * 0.001 + 1e-9);
    ASSERT_LE(std::abs(v), 1600.0 + 1e-9);
    prev = p;
  }
  EXPECT_EQ(p, 3000.0);
}

TEST(Scenario, EchoParsesBackAndErrorsNameTheKey) {
  Scenario s = simtest::Small();
  s.effects.rail_T.enabled = true;
  s.program.passes = {{10, 0}, {20, 1}};
  const nlohmann::json j = ToJson(s);
  EXPECT_EQ(ToJson(ParseScenario(j, "echo.json")).dump(), j.dump());
  auto expect_error = [](const std::string& text, const std::string& what) {
    try {
      ParseScenario(nlohmann::json::parse(text), "bad.json");
      ADD_FAILURE() << "no error for " << text;
    } catch (const libfit::io::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_EQ(e.file(), "bad.json");
    }
  };
  expect_error(R"({"program": {"dwel_s": 3}})", "/program/dwel_s: unknown key");
  expect_error(R"({"program": {"dwell_s": "3"}})", "/program/dwell_s: must be a number");
  expect_error(R"({"program": {"z_mm": [0, 9000]}})", "/program/z_mm/1");
  expect_error(R"({"effects": {"arm": {"enabled": true, "scale": [1.0]}}, "program": {"passes": [{"arm_id": 1}]}})",
               "/program/passes/0/arm_id");
  expect_error(R"({"program": {"theta_deg": [45]}, "stations": [{"sector_center_deg": 180, "sector_half_width_deg": 90}]})",
               "/program/theta_deg/0: no station");
  expect_error(R"({"robot": {"deltas_mm": [[1,2,3,4],[1,2,3],[1,2,3,4]]}})", "/robot/deltas_mm/1");
  // JSON syntax error: line and column.
  const std::string path = std::string(LIBFIT_BINARY_DIR) + "/sim_bad_scenario.json";
  {
    std::ofstream f(path);
    f << "{\n  \"program\": {\n    \"dwell_s\": 3,,\n  }\n}\n";
  }
  try {
    ReadScenarioFile(path);
    ADD_FAILURE() << "no error";
  } catch (const libfit::io::InputError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.column(), 18);
  }
  std::remove(path.c_str());
}

TEST(Cli, SimulateWritesFilesAndFailsCleanly) {
  const std::string bin = std::string(LIBFIT_BINARY_DIR) + "/apps/deflect";
  const std::string dir = std::string(LIBFIT_BINARY_DIR) + "/sim_cli_test";
  std::system(("mkdir -p " + dir + " && rm -f " + dir + "/*").c_str());
  {
    std::ofstream f(dir + "/s.json");
    f << R"({"program": {"sample_rate_hz": 10, "z_mm": [0, 2400], "x_steps": 3, "dwell_s": 3}})";
  }
  const std::string ok = bin + " simulate " + dir + "/s.json --out " + dir + "/log.csv --truth " + dir +
                         "/truth.json --truth-rows " + dir + "/rows.csv --seed 99 --split " + dir + "/tr.csv " + dir +
                         "/ct.csv 2>/dev/null";
  ASSERT_EQ(std::system(ok.c_str()), 0);
  for (const char* f : {"log.csv", "truth.json", "rows.csv", "tr.csv", "ct.csv"})
    EXPECT_TRUE(std::ifstream(dir + "/" + f).good()) << f;
  const auto log = libfit::io::ReadLog(dir + "/log.csv", {});
  std::ifstream tj(dir + "/truth.json");
  const auto truth = nlohmann::json::parse(tj);
  EXPECT_EQ(truth["samples"]["total"].get<std::size_t>(), log.size());
  EXPECT_EQ(truth["seed"].get<std::uint64_t>(), 99u);
  // Bad scenario: exit 2, the existing log is not clobbered, nothing new appears.
  {
    std::ofstream f(dir + "/bad.json");
    f << R"({"program": {"x_steps": 1}})";
  }
  std::ifstream before(dir + "/log.csv");
  std::stringstream b;
  b << before.rdbuf();
  const std::string bad = bin + " simulate " + dir + "/bad.json --out " + dir + "/log.csv --truth " + dir +
                          "/new_truth.json 2>/dev/null";
  const int rc = std::system(bad.c_str());
  EXPECT_EQ(WEXITSTATUS(rc), 2);
  std::ifstream after(dir + "/log.csv");
  std::stringstream a;
  a << after.rdbuf();
  EXPECT_EQ(a.str(), b.str());
  EXPECT_FALSE(std::ifstream(dir + "/new_truth.json").good());
}

}  // namespace

#include "libfit/prep/classify.hpp"

namespace {
// The reader's classifier (helper "reader") with the simulator's settle time
// and re-lock count reproduces the per-row truth classes.
TEST(Simulate, ReaderClassificationMatchesTruth) {
  Scenario s = simtest::Small();
  s.tracker.beam_breaks_per_min = 2.0;
  const SimOutput r = Simulate(s, libfit::test::Seed() + 19);
  const libfit::io::Log back = libfit::io::ParseLog(Written(r.log), "classes.csv", {});
  libfit::prep::ClassifyOptions o;
  o.settle_s = s.classes.settle_s;
  o.settle_from_data = false;  // the truth's window, not the ring-down estimate
  o.relock_samples = s.tracker.relock_samples;
  const auto cls = libfit::prep::ClassifySamples(back, o);
  ASSERT_EQ(cls.size(), r.rows.size());
  std::size_t agree = 0, settled_wrong = 0;
  for (std::size_t i = 0; i < cls.size(); ++i) {
    agree += cls[i] == r.rows[i].sample_class;
    // Never call a truly moving / ringing / glitched row settled.
    if (cls[i] == SampleClass::kSettled && r.rows[i].sample_class != SampleClass::kSettled) ++settled_wrong;
  }
  const double frac = static_cast<double>(agree) / static_cast<double>(cls.size());
  EXPECT_GT(frac, 0.98);
  EXPECT_LT(static_cast<double>(settled_wrong) / static_cast<double>(cls.size()), 0.01);
}
}  // namespace

#include "libfit/prep/merge.hpp"

namespace {
// The reader's merge recovers the simulator's clock offset (merge.hpp sign:
// t_controller = t_tracker + offset, i.e. minus the simulator's offset).
TEST(Simulate, ReaderMergeRecoversClockOffset) {
  Scenario s = simtest::Small();
  s.program.z_mm = {0.0, 2400.0};
  s.program.sweeps = {Sweep{}};
  s.split.clock_offset_s = 4.321;
  s.split.controller_phase_s = 0.021;
  SimOptions o;
  o.split = true;
  const SimOutput r = Simulate(s, libfit::test::Seed() + 20, o);
  std::ostringstream tr, ct;
  libfit::io::WriteTrackerLog(tr, r.tracker_log, r.clock_offset_s);
  libfit::io::WriteControllerLog(ct, r.controller_log, 0.0);
  libfit::io::ReadOptions rt, rc;
  rt.kind = libfit::io::LogKind::kTracker;
  rc.kind = libfit::io::LogKind::kController;
  const auto T = libfit::io::ParseLog(tr.str(), "tracker.csv", rt);
  const auto C = libfit::io::ParseLog(ct.str(), "controller.csv", rc);
  // This short program repeats the same x-step pattern at both stations; with
  // an unbounded search the partial-overlap correlation finds a wrong shift
  // (-247 s, r = 0.993; reported to helper "reader"). A field engineer knows the
  // clocks to within a minute: bound the search as MergeOptions allows.
  libfit::prep::MergeOptions mo;
  mo.offset_min_s = -60.0;
  mo.offset_max_s = 60.0;
  libfit::prep::MergeSummary sum;
  const double off = libfit::prep::EstimateClockOffset(T, C, mo, &sum);
  EXPECT_NEAR(off, -4.321, 1.0 / s.program.sample_rate_hz) << "correlation " << sum.correlation << " " << sum.message;
  // The bundled split pair.
  const auto T2 = libfit::io::ReadLog(std::string(LIBFIT_SOURCE_DIR) + "/data/split/tracker.csv", rt);
  const auto C2 = libfit::io::ReadLog(std::string(LIBFIT_SOURCE_DIR) + "/data/split/controller.csv", rc);
  libfit::prep::MergeSummary sum2;
  const double off2 = libfit::prep::EstimateClockOffset(T2, C2, libfit::prep::MergeOptions{}, &sum2);  // unbounded
  EXPECT_NEAR(off2, -12.3456, 0.05) << "correlation " << sum2.correlation << " " << sum2.message;
}
}  // namespace

// Settle window from the ring-down, against a synthetic fork whose ringing
// after every stop is known in closed form: A exp(-alpha tau) sin(omega tau)
// vertical (synth::Program::Ringing: 3 Hz, zeta 0.04), per-axis noise sigma.
// Its rms is A exp(-alpha tau) / sqrt(2), within tolerance x sigma after
//   tau* = ln(A / (sqrt(2) tolerance sigma)) / alpha.
#include "libfit/prep/settle.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "libfit/prep/classify.hpp"
#include "synth.hpp"

namespace libfit::prep {
namespace {

using namespace libfit::io;  // the logs prepared

constexpr double kAlpha = 0.04 * 2 * M_PI * 3.0;  // synth::Program::Ringing, 1/s

Log RingingLog(const synth::Program& p, double rate_hz, double amp_mm, double sigma_mm, std::uint64_t seed) {
  Log log;
  log.path = "ring.csv";
  log.header = {"t_s", "z_mm", "theta_deg", "x_mm", "T_mm", "X_mm", "Y_mm", "Z_mm"};
  log.has_T = true;
  synth::Geometry g;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_mm);
  for (long k = 0;; ++k) {
    const double t = static_cast<double>(k) / rate_hz;
    if (t > p.t_end) break;
    synth::Axes a;
    p.At(t, &a, nullptr);
    double X[3];
    g.Tracker(a, p.Ringing(t, amp_mm), X);
    log.t_s.push_back(t);
    log.z_mm.push_back(a.z), log.theta_deg.push_back(a.theta), log.x_mm.push_back(a.x), log.T_mm.push_back(a.T);
    log.X_mm.push_back(X[0] + noise(rng)), log.Y_mm.push_back(X[1] + noise(rng)), log.Z_mm.push_back(X[2] + noise(rng));
    log.line.push_back(k + 2);
  }
  return log;
}

double TrueNeeded(double amp_mm, double sigma_mm, double tolerance) {
  return std::log(amp_mm / (std::sqrt(2.0) * tolerance * sigma_mm)) / kAlpha;
}

ClassifySummary Classify(const Log& log) {
  ClassifySummary s;
  ClassifySamples(log, ClassifyOptions{}, &s);
  return s;
}

TEST(Settle, RingDownNeedsMoreThanTheDefault) {
  std::mt19937_64 rng(5);
  const synth::Program p = synth::Program::Random(rng, 60, 5.0, 7.0);
  const double A = 0.2, sigma = 0.02;
  const ClassifySummary s = Classify(RingingLog(p, 100.0, A, sigma, 6));
  const SettleEstimate& e = s.settle;
  const double truth = TrueNeeded(A, sigma, SettleOptions{}.tolerance);  // 2.6 s
  EXPECT_EQ(e.basis, "data");
  EXPECT_GE(e.dwells, 55u);
  EXPECT_NEAR(e.decay_per_s, kAlpha, 0.2 * kAlpha);
  EXPECT_NEAR(e.noise_mm, sigma, 0.15 * sigma);
  EXPECT_NEAR(e.needed_s, truth, 0.4);
  EXPECT_DOUBLE_EQ(e.window_s, e.needed_s);
  EXPECT_FALSE(e.extrapolated);
  EXPECT_TRUE(s.warnings.empty());
  // Rows within the window after a stop are not settled.
  EXPECT_GT(s.dynamic, s.total / 2);
}

TEST(Settle, DwellsShorterThanTheRingDownWarn) {
  std::mt19937_64 rng(7);
  const synth::Program p = synth::Program::Random(rng, 80, 2.0, 3.0);
  const double A = 0.4, sigma = 0.02;
  const ClassifySummary s = Classify(RingingLog(p, 100.0, A, sigma, 8));
  const SettleEstimate& e = s.settle;
  EXPECT_EQ(e.basis, "dwell-limited");
  EXPECT_NEAR(e.needed_s, TrueNeeded(A, sigma, SettleOptions{}.tolerance), 0.6);  // extrapolated past the dwells
  EXPECT_TRUE(e.extrapolated);
  EXPECT_NEAR(e.window_s, std::max(1.5, e.dwell_median_s - SettleOptions{}.hold_s), 1e-12);
  // The ringing left at the window, from the fitted decay against the closed form.
  EXPECT_NEAR(e.ringing_at_window_mm, A / std::sqrt(2.0) * std::exp(-kAlpha * e.window_s), 0.02);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_NE(s.warnings[0].find("shorter than the structure needs"), std::string::npos) << s.warnings[0];
}

TEST(Settle, NoRingingProvesAShorterWindow) {
  std::mt19937_64 rng(9);
  const synth::Program p = synth::Program::Random(rng, 60, 3.0, 5.0);
  const double sigma = 0.02;
  const ClassifySummary s = Classify(RingingLog(p, 100.0, 0.0, sigma, 10));
  EXPECT_EQ(s.settle.basis, "data-shorter");
  EXPECT_LT(s.settle.window_s, 0.5);
  EXPECT_GE(s.settle.window_s, SettleOptions{}.min_s);
  EXPECT_NEAR(s.settle.noise_mm, sigma, 0.1 * sigma);
  // Noise alone: every bin at the median of sigma^2 chi-square(3), 2.366 sigma^2.
  ASSERT_GT(s.settle.curve.size(), 8u);
  for (const RingdownBin& b : s.settle.curve) EXPECT_NEAR(b.rms_mm, std::sqrt(2.366) * sigma, 0.1 * sigma) << b.tau_s;
}

TEST(Settle, WeakRingingKeepsTheDefault) {
  // Within tolerance after about 1 s: not enough to go below the default.
  std::mt19937_64 rng(11);
  const synth::Program p = synth::Program::Random(rng, 60, 3.0, 5.0);
  const double A = 0.06, sigma = 0.02;
  ASSERT_LT(TrueNeeded(A, sigma, SettleOptions{}.tolerance), 1.5);
  ASSERT_GT(TrueNeeded(A, sigma, SettleOptions{}.tolerance), 0.5);
  const ClassifySummary s = Classify(RingingLog(p, 100.0, A, sigma, 12));
  EXPECT_EQ(s.settle.basis, "default");
  EXPECT_EQ(s.settle.window_s, 1.5);
  EXPECT_NEAR(s.settle.needed_s, TrueNeeded(A, sigma, SettleOptions{}.tolerance), 0.5);
}

TEST(Settle, TooFewDwellsKeepTheDefault) {
  std::mt19937_64 rng(13);
  const synth::Program p = synth::Program::Random(rng, 6, 4.0, 6.0);
  const ClassifySummary s = Classify(RingingLog(p, 100.0, 0.2, 0.02, 14));
  EXPECT_EQ(s.settle.basis, "too-few-dwells");
  EXPECT_EQ(s.settle.window_s, 1.5);
  EXPECT_TRUE(std::isnan(s.settle.needed_s));
}

TEST(Settle, SameEstimateAtAnyRateAndRounding) {
  // 50 Hz, and 800 Hz written to 1 ms: the ring-down does not depend on the rate.
  std::mt19937_64 rng(15);
  const synth::Program p = synth::Program::Random(rng, 40, 5.0, 7.0);
  const double A = 0.2, sigma = 0.02;
  const SettleEstimate a = Classify(RingingLog(p, 50.0, A, sigma, 16)).settle;
  Log fast = RingingLog(p, 800.0, A, sigma, 17);
  for (double& t : fast.t_s) t = std::round(t * 1000.0) / 1000.0;
  const ClassifySummary fs = Classify(fast);
  EXPECT_EQ(fs.relock, 0u);
  EXPECT_NEAR(fs.settle.needed_s, a.needed_s, 0.3);
  EXPECT_NEAR(fs.settle.needed_s, TrueNeeded(A, sigma, SettleOptions{}.tolerance), 0.4);
  EXPECT_EQ(fs.settle.basis, a.basis);
}

TEST(Settle, InvalidOptions) {
  SettleOptions o;
  std::string err;
  o.late_fraction = 1.0;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_EQ(err, "SettleOptions::late_fraction must be in (0, 1)");
  o = SettleOptions{};
  o.tolerance = 0;
  EXPECT_FALSE(o.IsValid(&err));
  ClassifyOptions c;
  c.settle.bin_s = -1;
  EXPECT_FALSE(c.IsValid(&err));
  EXPECT_EQ(err, "SettleOptions::bin_s must be finite and > 0");
}

}  // namespace
}  // namespace libfit::prep

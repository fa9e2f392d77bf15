// ns per Compensator::Inverse / Forward call for the paper model and a
// general model, beside a plain hand-written evaluation of the same
// polynomial (the baseline, the limit) in the same process. Targets:
// <= 20 ns inverse, <= 50 ns forward.
//
//   build-runtime/tests/bench/runtime_bench --benchmark_min_time=0.5
//
// Before timing, each baseline is checked against the runtime on every pose
// (1e-9 mm): the baseline evaluates the same function.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <vector>

#include "libfit/export/comp_file_writer.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/runtime/compensator.hpp"
#include "runtime/fixtures.hpp"

namespace {

namespace rt = libfit::runtime;
namespace lm = libfit::model;
constexpr double kXm = rt::testing::kXMax, kZm = rt::testing::kZMax;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kPoses = 1024;  // cycled; fits in L1

struct Pose {
  double z, x, theta, payload;
};

std::vector<Pose> Poses() {
  std::mt19937_64 rng(20051);
  std::uniform_real_distribution<double> z(0.0, kZm), x(0.0, kXm), th(-180.0, 180.0), p(0.0, 150.0);
  std::vector<Pose> v(kPoses);
  for (auto& q : v) q = {z(rng), x(rng), th(rng), p(rng)};
  return v;
}

// ---- paper model, hand-written (Eq. 5-8, Eq. 10) --------------------------------
struct PaperBaseline {
  lm::SexticCoeffs a[3];
  explicit PaperBaseline(const lm::Deltas& d) {
    for (int i = 0; i < 3; ++i) a[i] = lm::PaperSexticCoefficients(d[i]);
  }
  static double Horner(const lm::SexticCoeffs& c, double t, double* dt) {
    double f = c[0], df = 0.0;
    for (int k = 1; k < 7; ++k) {
      df = df * t + f;
      f = f * t + c[k];
    }
    *dt = df;
    return f;
  }
  // dz and d(dz)/d(z, x, theta[deg]).
  double Inverse(double z, double x, double th_deg, double J[3]) const {
    const double t = lm::WrapDeg(th_deg) * kDeg;
    double d1, d2, d3;
    const double f1 = Horner(a[0], t, &d1), f2 = Horner(a[1], t, &d2), f3 = Horner(a[2], t, &d3);
    const double u = z / kZm;
    const double L1 = (2 * u - 1) * (u - 1), L2 = 4 * u * (1 - u), L3 = u * (2 * u - 1);
    const double dL1 = (4 * u - 3) / kZm, dL2 = (4 - 8 * u) / kZm, dL3 = (4 * u - 1) / kZm;
    const double g = x * x / (kXm * kXm), dg = 2 * x / (kXm * kXm);
    const double s = L1 * f1 + L2 * f2 + L3 * f3;
    J[0] = g * (dL1 * f1 + dL2 * f2 + dL3 * f3);
    J[1] = dg * s;
    J[2] = g * (L1 * d1 + L2 * d2 + L3 * d3) * kDeg;
    return g * s;
  }
  // Eq. 10: z_r from z' (stable root).
  double Forward(double zc, double x, double th_deg) const {
    const double t = lm::WrapDeg(th_deg) * kDeg;
    double d;
    const double f1 = Horner(a[0], t, &d), f2 = Horner(a[1], t, &d), f3 = Horner(a[2], t, &d);
    const double g = x * x / (kXm * kXm);
    const double A = g * (2 * f1 - 4 * f2 + 2 * f3) / (kZm * kZm);
    const double B = 1.0 + g * (-3 * f1 + 4 * f2 - f3) / kZm;
    const double C = g * f1 - zc;
    return -2.0 * C / (B + std::sqrt(B * B - 4 * A * C));
  }
};

// ---- general model: paper + (x/xm)^3 (z/zm)^{0,1,2} Fourier(1) + (x/xm)^2 payload/100
rt::CompFile BenchGeneral() {
  rt::CompFile f = rt::testing::PaperComp();
  lm::Model& m = f.model;
  const int pay = m.AddVariable("payload_kg");
  lm::Block b;
  b.name = "x^3 bending";
  b.factors.push_back({lm::kSlotX, lm::Basis::Power({3}, kXm)});
  b.factors.push_back({lm::kSlotZ, lm::Basis::Power({0, 1, 2}, kZm)});
  b.factors.push_back({lm::kSlotTheta, lm::Basis::Fourier(1)});
  int i = m.AddBlock(b);
  const double cb[9] = {1.2, -0.4, 0.3, 0.5, 0.2, -0.1, -0.3, 0.1, 0.05};
  for (int k = 0; k < 9; ++k) m.coefficients()[static_cast<std::size_t>(m.blocks()[static_cast<std::size_t>(i)].offset + k)] = cb[k];
  lm::Block p;
  p.name = "payload";
  p.factors.push_back({lm::kSlotX, lm::Basis::Power({2}, kXm)});
  p.factors.push_back({pay, lm::Basis::Power({1}, 100.0)});
  i = m.AddBlock(p);
  m.coefficients()[static_cast<std::size_t>(m.blocks()[static_cast<std::size_t>(i)].offset)] = 1.7;
  f.envelope.push_back({"payload_kg", 0.0, 150.0});
  return f;
}

struct GeneralBaseline {
  PaperBaseline paper{rt::testing::PaperDeltasExample()};
  double cb[9] = {1.2, -0.4, 0.3, 0.5, 0.2, -0.1, -0.3, 0.1, 0.05};
  double cp = 1.7;
  double Inverse(double z, double x, double th_deg, double payload, double J[3]) const {
    double dz = paper.Inverse(z, x, th_deg, J);
    const double t = th_deg * kDeg, c = std::cos(t), s = std::sin(t);
    const double u = z / kZm, X = x / kXm, X3 = X * X * X;
    // sum_k z-power_k * (c0 + c1 cos + c2 sin)
    const double h0 = cb[0] + cb[1] * c + cb[2] * s, h1 = cb[3] + cb[4] * c + cb[5] * s, h2 = cb[6] + cb[7] * c + cb[8] * s;
    const double dh0 = (-cb[1] * s + cb[2] * c) * kDeg, dh1 = (-cb[4] * s + cb[5] * c) * kDeg,
                 dh2 = (-cb[7] * s + cb[8] * c) * kDeg;
    const double q = h0 + u * (h1 + u * h2);
    dz += X3 * q;
    J[0] += X3 * (h1 + 2 * u * h2) / kZm;
    J[1] += 3 * X * X / kXm * q;
    J[2] += X3 * (dh0 + u * (dh1 + u * dh2));
    const double P = payload / 100.0;
    dz += cp * X * X * P;
    J[1] += cp * 2 * X / kXm * P;
    return dz;
  }
  double Forward(double zc, double x, double th_deg, double payload) const {
    const double t = lm::WrapDeg(th_deg) * kDeg;
    double d;
    const lm::SexticCoeffs* a = paper.a;
    const double f1 = PaperBaseline::Horner(a[0], t, &d), f2 = PaperBaseline::Horner(a[1], t, &d),
                 f3 = PaperBaseline::Horner(a[2], t, &d);
    const double g = x * x / (kXm * kXm);
    const double c = std::cos(t), s = std::sin(t), X = x / kXm, X3 = X * X * X;
    const double h0 = cb[0] + cb[1] * c + cb[2] * s, h1 = cb[3] + cb[4] * c + cb[5] * s, h2 = cb[6] + cb[7] * c + cb[8] * s;
    const double A = g * (2 * f1 - 4 * f2 + 2 * f3) / (kZm * kZm) + X3 * h2 / (kZm * kZm);
    const double B = 1.0 + g * (-3 * f1 + 4 * f2 - f3) / kZm + X3 * h1 / kZm;
    const double C = g * f1 + X3 * h0 + cp * X * X * payload / 100.0 - zc;
    return -2.0 * C / (B + std::sqrt(B * B - 4 * A * C));
  }
};

// The hand-written baselines implement Eq. 9, so paper and general run it too;
// paper_exact is the default, exact inverse.
rt::CompensatorOptions Eq9Options() {
  rt::CompensatorOptions o;
  o.eq9 = true;
  return o;
}

struct Setup {
  std::vector<Pose> poses = Poses();
  rt::Compensator paper, general, paper_exact;  // paper, general: CompensatorOptions::eq9
  PaperBaseline paper_base{rt::testing::PaperDeltasExample()};
  GeneralBaseline general_base;
  std::vector<double> paper_zc, general_zc;  // z' of each pose, for Forward
  Setup() {
    rt::LoadError e;
    // Through the file, as a controller would.
    if (paper.Load(libfit::exporter::SerializeCompFile(rt::testing::PaperComp()), Eq9Options(), &e) != rt::LoadStatus::kOk ||
        general.Load(libfit::exporter::SerializeCompFile(BenchGeneral()), Eq9Options(), &e) != rt::LoadStatus::kOk ||
        paper_exact.Load(libfit::exporter::SerializeCompFile(rt::testing::PaperComp()), rt::CompensatorOptions{}, &e) != rt::LoadStatus::kOk) {
      std::fprintf(stderr, "load failed: %s\n", e.Format().c_str());
      std::exit(1);
    }
    double worst = 0.0;
    for (const Pose& p : poses) {
      double J[3], Jg[3];
      const rt::InverseResult a = paper.Inverse(p.z, p.x, p.theta, nullptr);
      const double b = paper_base.Inverse(p.z, p.x, p.theta, J);
      const rt::InverseResult c = general.Inverse(p.z, p.x, p.theta, &p.payload);
      const double d = general_base.Inverse(p.z, p.x, p.theta, p.payload, Jg);
      paper_zc.push_back(a.z_cmd_mm);
      general_zc.push_back(c.z_cmd_mm);
      worst = std::max({worst, std::abs(a.dz_mm - b), std::abs(c.dz_mm - d)});
      for (int k = 0; k < 3; ++k)
        worst = std::max({worst, std::abs(a.J_dz_in[static_cast<std::size_t>(k)] - J[k]),
                          std::abs(c.J_dz_in[static_cast<std::size_t>(k)] - Jg[k])});
      worst = std::max({worst, std::abs(paper_base.Forward(a.z_cmd_mm, p.x, p.theta) - p.z),
                        std::abs(general_base.Forward(c.z_cmd_mm, p.x, p.theta, p.payload) - p.z)});
      if (a.status != rt::Status::kOk || c.status != rt::Status::kOk) {
        std::fprintf(stderr, "unexpected status\n");
        std::exit(1);
      }
    }
    if (!(worst < 1e-9)) {
      std::fprintf(stderr, "baseline disagrees with the runtime by %g\n", worst);
      std::exit(1);
    }
    std::fprintf(stderr, "baselines agree with the runtime within %.3g (dz mm, J, forward mm) on %d poses\n", worst, kPoses);
  }
};

Setup& S() {
  static Setup s;
  return s;
}

void BM_PaperInverse(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const Pose& p = s.poses[i++ & (kPoses - 1)];
    benchmark::DoNotOptimize(s.paper.Inverse(p.z, p.x, p.theta, nullptr));
  }
}
void BM_PaperInverseBaseline(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  double J[3];
  for (auto _ : st) {
    const Pose& p = s.poses[i++ & (kPoses - 1)];
    benchmark::DoNotOptimize(s.paper_base.Inverse(p.z, p.x, p.theta, J));
    benchmark::DoNotOptimize(J);
  }
}
void BM_PaperModelEvaluate(benchmark::State& st) {  // libfit::model alone, with J
  Setup& s = S();
  const lm::Model& m = s.paper.file().model;
  std::size_t i = 0;
  double J[3];
  for (auto _ : st) {
    const Pose& p = s.poses[i++ & (kPoses - 1)];
    const double in[3] = {p.z, p.x, p.theta};
    benchmark::DoNotOptimize(m.Evaluate(in, J));
    benchmark::DoNotOptimize(J);
  }
}
// The default, exact motor-z inverse (z' - dz(z') = z_r, closed form) and its forward (one evaluation).
void BM_PaperInverseExact(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const Pose& p = s.poses[i++ & (kPoses - 1)];
    benchmark::DoNotOptimize(s.paper_exact.Inverse(p.z, p.x, p.theta, nullptr));
  }
}
void BM_PaperForwardExact(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t k = i++ & (kPoses - 1);
    const Pose& p = s.poses[k];
    benchmark::DoNotOptimize(s.paper_exact.Forward(s.paper_zc[k], p.x, p.theta, nullptr));
  }
}
void BM_PaperForward(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t k = i++ & (kPoses - 1);
    const Pose& p = s.poses[k];
    benchmark::DoNotOptimize(s.paper.Forward(s.paper_zc[k], p.x, p.theta, nullptr));
  }
}
void BM_PaperForwardBaseline(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t k = i++ & (kPoses - 1);
    const Pose& p = s.poses[k];
    benchmark::DoNotOptimize(s.paper_base.Forward(s.paper_zc[k], p.x, p.theta));
  }
}
void BM_GeneralInverse(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const Pose& p = s.poses[i++ & (kPoses - 1)];
    benchmark::DoNotOptimize(s.general.Inverse(p.z, p.x, p.theta, &p.payload));
  }
}
void BM_GeneralInverseBaseline(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  double J[3];
  for (auto _ : st) {
    const Pose& p = s.poses[i++ & (kPoses - 1)];
    benchmark::DoNotOptimize(s.general_base.Inverse(p.z, p.x, p.theta, p.payload, J));
    benchmark::DoNotOptimize(J);
  }
}
void BM_GeneralForward(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t k = i++ & (kPoses - 1);
    const Pose& p = s.poses[k];
    benchmark::DoNotOptimize(s.general.Forward(s.general_zc[k], p.x, p.theta, &p.payload));
  }
}
void BM_GeneralForwardBaseline(benchmark::State& st) {
  Setup& s = S();
  std::size_t i = 0;
  for (auto _ : st) {
    const std::size_t k = i++ & (kPoses - 1);
    const Pose& p = s.poses[k];
    benchmark::DoNotOptimize(s.general_base.Forward(s.general_zc[k], p.x, p.theta, p.payload));
  }
}

BENCHMARK(BM_PaperInverse);
BENCHMARK(BM_PaperInverseBaseline);
BENCHMARK(BM_PaperModelEvaluate);
BENCHMARK(BM_PaperForward);
BENCHMARK(BM_PaperForwardBaseline);
BENCHMARK(BM_PaperInverseExact);
BENCHMARK(BM_PaperForwardExact);
BENCHMARK(BM_GeneralInverse);
BENCHMARK(BM_GeneralInverseBaseline);
BENCHMARK(BM_GeneralForward);
BENCHMARK(BM_GeneralForwardBaseline);

}  // namespace

BENCHMARK_MAIN();

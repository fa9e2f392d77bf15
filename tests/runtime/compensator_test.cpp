// Runtime Compensator: agreement with libfit::model (also after write + read
// back), forward/inverse consistency, Jacobian vs finite differences, and
// every status: clamp, refuse, NaN/inf, |dz| cap, rate limit, not loaded.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "fixtures.hpp"
#include "libfit/export/comp_file_writer.hpp"
#include "libfit/runtime/compensator.hpp"
#include "sweep.hpp"

namespace libfit::runtime {
namespace {

using exporter::SerializeCompFile;
using testing::GeneralComp;
using testing::PaperComp;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Pose {
  double z, x, theta;
  double ch[2];  // payload_kg, arm_id (general model)
};

Pose RandomPose(std::mt19937_64& rng, const CompFile& f, double outside = 0.0) {
  auto range = [&](const char* name, double* lo, double* hi) {
    for (const auto& r : f.envelope)
      if (r.name == name) {
        *lo = r.min;
        *hi = r.max;
      }
  };
  auto draw = [&](const char* name) {
    double lo = 0, hi = 0;
    range(name, &lo, &hi);
    const double w = hi - lo;
    return std::uniform_real_distribution<double>(lo - outside * w, hi + outside * w)(rng);
  };
  Pose p{draw("z_mm"), draw("x_mm"), draw("theta_deg"), {0.0, 1.0}};
  if (f.model.FindVariable("payload_kg") >= 0) {
    p.ch[0] = draw("payload_kg");
    p.ch[1] = static_cast<double>(1 + rng() % 2);
  }
  return p;
}

// The fitter's evaluation: the original (unpruned) model, compensable blocks.
double FitterDz(const CompFile& f, const Pose& p, double* J = nullptr) {
  double in[model::kMaxVariables] = {p.z, p.x, p.theta};
  const int pay = f.model.FindVariable("payload_kg"), arm = f.model.FindVariable("arm_id");
  const int st = f.model.FindVariable("station");
  if (pay >= 0) in[pay] = p.ch[0];
  if (arm >= 0) in[arm] = p.ch[1];
  if (st >= 0) in[st] = 1.0;  // nuisance channel: must not matter
  return f.model.EvaluateCompensable(in, J);
}

// Eq. 9: dz and J are the fitter's at z_r. Exact (default): dz is the
// fitter's at z' = z_cmd, z' - dz(z') = z_r, and J follows from the fitter's
// J at z' (s = d(dz)/dz there): d(dz)/dz_r = s / (1 - s), d(dz)/dv = J_v / (1 - s).
void ExpectAgreement(const CompFile& f, Compensator& c, std::uint64_t seed) {
  const bool eq9 = c.options().eq9;
  std::mt19937_64 rng(seed);
  const int n = test::Sweeps();
  double worst = 0.0, worst_j = 0.0;
  int beyond_stroke = 0;
  for (int i = 0; i < n; ++i) {
    const Pose p = RandomPose(rng, f);
    c.Reset();
    const InverseResult r = c.Inverse(p.z, p.x, p.theta, p.ch);
    if (!eq9 && r.status == Status::kLimited && r.flags == kFlagClamped) {
      ++beyond_stroke;  // z_r within dz of the stroke end: z' is clamped (ExactMotorSagLandsAtTarget)
      continue;
    }
    ASSERT_EQ(r.status, Status::kOk) << i;
    ASSERT_EQ(r.z_cmd_mm, p.z + r.dz_mm);
    Pose q = p;
    if (!eq9) q.z = r.z_cmd_mm;
    double J[model::kMaxVariables];
    const double dz = FitterDz(f, q, J);
    if (!eq9) {
      ASSERT_NEAR(r.z_cmd_mm - dz, p.z, 1e-9) << "pose " << i;
      const double s = J[0];
      J[0] = s / (1.0 - s);
      for (int k = 1; k < 3; ++k) J[k] /= 1.0 - s;
    }
    worst = std::max(worst, std::abs(r.dz_mm - dz));
    ASSERT_NEAR(r.dz_mm, dz, 1e-9) << "pose " << i;
    for (int k = 0; k < 3; ++k) {
      worst_j = std::max(worst_j, std::abs(r.J_dz_in[static_cast<std::size_t>(k)] - J[k]));
      ASSERT_NEAR(r.J_dz_in[static_cast<std::size_t>(k)], J[k], 1e-9) << "pose " << i << " slot " << k;
    }
  }
  EXPECT_LT(beyond_stroke, n / 10);
  std::printf("%s: max |runtime - model|: dz %.3g mm, J %.3g over %d poses (%d with z' beyond the stroke)\n",
              eq9 ? "Eq. 9" : "exact", worst, worst_j, n, beyond_stroke);
}

TEST(Compensator, AgreesWithModelBeforeAndAfterFile) {
  for (const bool eq9 : {false, true}) {
    CompensatorOptions o;
    o.eq9 = eq9;
    for (const CompFile& f : {PaperComp(), GeneralComp()}) {
      Compensator direct, from_file;
      LoadError e;
      ASSERT_EQ(direct.Load(f, o, &e), LoadStatus::kOk) << e.Format();
      ExpectAgreement(f, direct, test::Seed());
      ASSERT_EQ(from_file.Load(SerializeCompFile(f), o, &e), LoadStatus::kOk) << e.Format();
      ExpectAgreement(f, from_file, test::Seed() + 1);
    }
  }
}

TEST(Compensator, ChannelsBoundByName) {
  Compensator c;
  ASSERT_EQ(c.Load(GeneralComp(), CompensatorOptions{}, nullptr), LoadStatus::kOk);
  EXPECT_EQ(c.channel_names(), (std::vector<std::string>{"payload_kg", "arm_id"}));
  EXPECT_EQ(c.FindChannel("arm_id"), 1);
  EXPECT_EQ(c.FindChannel("station"), -1);  // nuisance: not exported
  Compensator p;
  ASSERT_EQ(p.Load(PaperComp(), CompensatorOptions{}, nullptr), LoadStatus::kOk);
  EXPECT_EQ(p.num_channels(), 0);
  EXPECT_EQ(p.Inverse(1000.0, 700.0, 30.0, nullptr).status, Status::kOk);
}

// J_dz_in of Inverse against central differences of its dz on the general
// model, poses kept z_lo..z_hi (so both points stay inside the envelope).
void ExpectJacobianMatchesFd(const CompensatorOptions& o, double z_lo, double z_hi, std::uint64_t seed) {
  const CompFile f = GeneralComp();
  Compensator c;
  ASSERT_EQ(c.Load(f, o, nullptr), LoadStatus::kOk);
  std::mt19937_64 rng(seed);
  const int n = std::max(1, test::Sweeps() / 10);
  for (int i = 0; i < n; ++i) {
    Pose p = RandomPose(rng, f);
    p.z = std::clamp(p.z, z_lo, z_hi);
    p.x = std::clamp(p.x, 1.0, 1499.0);
    p.theta = std::clamp(p.theta, -99.0, 189.0);
    c.Reset();
    const InverseResult r = c.Inverse(p.z, p.x, p.theta, p.ch);
    ASSERT_EQ(r.status, Status::kOk);
    const double h[3] = {1e-3, 1e-3, 1e-4};
    for (int k = 0; k < 3; ++k) {
      Pose a = p, b = p;
      (k == 0 ? a.z : k == 1 ? a.x : a.theta) += h[k];
      (k == 0 ? b.z : k == 1 ? b.x : b.theta) -= h[k];
      c.Reset();
      const double da = c.Inverse(a.z, a.x, a.theta, a.ch).dz_mm;
      c.Reset();
      const double db = c.Inverse(b.z, b.x, b.theta, b.ch).dz_mm;
      const double fd = (da - db) / (2 * h[k]);
      EXPECT_NEAR(r.J_dz_in[static_cast<std::size_t>(k)], fd, 1e-6 + 1e-6 * std::abs(fd)) << "pose " << i << " slot " << k;
    }
  }
}

TEST(Compensator, JacobianMatchesFiniteDifferences) {
  ExpectJacobianMatchesFd(CompensatorOptions{}, 60.0, 2140.0, test::Seed() + 5);
}

// Forward(Inverse(z_r)) == z_r, inside and outside the envelope, with and
// without an active |dz| cap, in both modes; the relation re-checked with the
// model: z_r + dz(z_r) = z' (Eq. 9), z' - dz(z') = z_r (exact).
TEST(Compensator, ForwardInvertsInverse) {
  for (const bool eq9 : {false, true})
  for (double cap : {50.0, 2.5}) {
    for (const CompFile& f : {PaperComp(), GeneralComp()}) {
      CompensatorOptions o;
      o.eq9 = eq9;
      o.max_abs_dz_mm = cap;
      Compensator c;
      ASSERT_EQ(c.Load(f, o, nullptr), LoadStatus::kOk);
      std::mt19937_64 rng(test::Seed() + 11);
      const int n = test::Sweeps();
      double worst = 0.0;
      int capped = 0, clamped = 0;
      for (int i = 0; i < n; ++i) {
        const Pose p = RandomPose(rng, f, i % 4 == 0 ? 0.2 : 0.0);
        c.Reset();
        const InverseResult inv = c.Inverse(p.z, p.x, p.theta, p.ch);
        ASSERT_GE(static_cast<int>(inv.status), 0);
        capped += (inv.flags & kFlagDzCapped) != 0;
        clamped += (inv.flags & kFlagClamped) != 0;
        const ForwardResult fw = c.Forward(inv.z_cmd_mm, p.x, p.theta, p.ch);
        ASSERT_GE(static_cast<int>(fw.status), 0) << i;
        ASSERT_EQ(fw.flags & kFlagDzCapped, inv.flags & kFlagDzCapped) << i;
        worst = std::max(worst, std::abs(fw.z_mm - p.z));
        ASSERT_NEAR(fw.z_mm, p.z, 1e-9) << "pose " << i << " cap " << cap;
        if (inv.flags == 0) {
          // Independent residual check with the fitter's model.
          Pose q = p;
          q.z = eq9 ? fw.z_mm : inv.z_cmd_mm;
          EXPECT_NEAR(fw.z_mm + FitterDz(f, q), inv.z_cmd_mm, 1e-9);
        }
      }
      std::printf("%s, cap %.1f mm: max |forward(inverse(z)) - z| %.3g mm over %d poses (%d capped, %d clamped)\n",
                  eq9 ? "Eq. 9" : "exact", cap, worst, n, capped, clamped);
      EXPECT_GT(clamped, 0);
      if (cap < 10.0) {
        EXPECT_GT(capped, 0);
      }
    }
  }
}

// The default, exact inverse: the fork, sagging dz at its motor z, lands at z_r
// (z' - dz(z') = z_r, checked with the fitter's model); Forward recovers z_r
// from z' everywhere (clamped and capped too); J matches finite differences.
// Eq. 9 instead misses by dz(z') - dz(z_r).
TEST(Compensator, ExactMotorSagLandsAtTarget) {
  for (double cap : {50.0, 2.5}) {
    for (const CompFile& f : {PaperComp(), GeneralComp()}) {
      CompensatorOptions o;
      o.max_abs_dz_mm = cap;
      Compensator c, eq9;
      LoadError e;
      ASSERT_EQ(c.Load(SerializeCompFile(f), o, &e), LoadStatus::kOk) << e.Format();
      o.eq9 = true;
      ASSERT_EQ(eq9.Load(f, o, &e), LoadStatus::kOk);
      std::mt19937_64 rng(test::Seed() + 21);
      const int n = test::Sweeps();
      double worst_land = 0.0, worst_fwd = 0.0, eq9_miss = 0.0;
      int plain = 0, limited = 0;
      for (int i = 0; i < n; ++i) {
        const Pose p = RandomPose(rng, f, i % 4 == 0 ? 0.2 : 0.0);
        c.Reset();
        const InverseResult inv = c.Inverse(p.z, p.x, p.theta, p.ch);
        ASSERT_GE(static_cast<int>(inv.status), 0) << i;
        ASSERT_EQ(inv.z_cmd_mm, p.z + inv.dz_mm);
        const ForwardResult fw = c.Forward(inv.z_cmd_mm, p.x, p.theta, p.ch);
        ASSERT_GE(static_cast<int>(fw.status), 0) << i;
        worst_fwd = std::max(worst_fwd, std::abs(fw.z_mm - p.z));
        ASSERT_NEAR(fw.z_mm, p.z, 1e-9) << "pose " << i << " cap " << cap;
        if (inv.flags != 0) {
          ++limited;
          continue;
        }
        ++plain;
        Pose q = p;
        q.z = inv.z_cmd_mm;  // the motor position: the fork sags dz there
        const double land = inv.z_cmd_mm - FitterDz(f, q);
        worst_land = std::max(worst_land, std::abs(land - p.z));
        ASSERT_NEAR(land, p.z, 1e-9) << "pose " << i;
        eq9.Reset();
        const InverseResult e9 = eq9.Inverse(p.z, p.x, p.theta, p.ch);
        if (e9.flags == 0) {
          Pose r = p;
          r.z = e9.z_cmd_mm;
          eq9_miss = std::max(eq9_miss, std::abs(e9.z_cmd_mm - FitterDz(f, r) - p.z));
        }
      }
      std::printf("exact, cap %.1f mm: max |landing - z_r| %.3g mm, |forward(inverse) - z_r| %.3g mm (%d plain, %d "
                  "limited); Eq. 9 misses by up to %.3g mm\n",
                  cap, worst_land, worst_fwd, plain, limited, eq9_miss);
      EXPECT_GT(plain, 0);
      EXPECT_GT(limited, 0);
      // The test models' sag varies with z: Eq. 9 is not exact for them
      // (with the 2.5 mm cap only small-sag poses are unlimited).
      if (cap > 10.0) {
        EXPECT_GT(eq9_miss, 1e-3);
      }
    }
  }
  // Jacobian of the applied dz w.r.t. (z_r, x, theta); z' = z_r + dz stays inside.
  ExpectJacobianMatchesFd(CompensatorOptions{}, 200.0, 1900.0, test::Seed() + 22);
}

TEST(CompensatorStatus, NonFiniteInputs) {
  // Paper: full-turn theta (the in-envelope test's box is +-DBL_MAX there);
  // general: an arc and extra channels. Each under Eq. 9, exact motor-z
  // and kRefuse (non-finite is kNonFinite, never kRefused).
  CompensatorOptions eq9, refuse;
  eq9.eq9 = true;
  refuse.envelope_policy = EnvelopePolicy::kRefuse;
  for (const CompFile& f : {PaperComp(), GeneralComp()}) {
    for (const CompensatorOptions& o : {CompensatorOptions{}, eq9, refuse}) {
      Compensator c;
      ASSERT_EQ(c.Load(f, o, nullptr), LoadStatus::kOk);
      const double ch[2] = {50.0, 1.0};
      const InverseResult ok = c.Inverse(1000.0, 800.0, 10.0, ch);
      ASSERT_EQ(ok.status, Status::kOk);
      const double bad_ch[2] = {kNaN, 1.0};
      struct Case { double z, x, th; const double* ch; };
      std::vector<Case> cases = {{kNaN, 800, 10, ch},   {kInf, 800, 10, ch},   {1000, kInf, 10, ch},
                                 {1000, kNaN, 10, ch},  {1000, 800, -kInf, ch}, {1000, 800, kInf, ch},
                                 {1000, 800, kNaN, ch}};
      if (c.num_channels() > 0) cases.push_back({1000, 800, 10, bad_ch});
      for (const Case& k : cases) {
        const InverseResult r = c.Inverse(k.z, k.x, k.th, k.ch);
        EXPECT_EQ(r.status, Status::kNonFinite) << k.z << " " << k.x << " " << k.th;
        EXPECT_EQ(r.dz_mm, ok.dz_mm);  // held
        EXPECT_EQ(r.J_dz_in, (std::array<double, 3>{0.0, 0.0, 0.0}));
        if (std::isfinite(k.z)) {
          EXPECT_EQ(r.z_cmd_mm, k.z + ok.dz_mm);
        }
        const ForwardResult fw = c.Forward(k.z, k.x, k.th, k.ch);
        EXPECT_EQ(fw.status, Status::kNonFinite);
        EXPECT_EQ(fw.dz_mm, 0.0);
      }
    }
  }
  EXPECT_STREQ(ToString(Status::kNonFinite), "non_finite");
}

// The policies act on the point where dz is evaluated; under Eq. 9 that is
// the given pose, so the expected values are the model's there. (The exact
// mode's clamp of z' beyond the stroke: ExactMotorSagLandsAtTarget and
// ExactCommandBeyondTheStrokeIsClamped.)
TEST(CompensatorStatus, ClampAndRefuse) {
  const CompFile f = GeneralComp();
  Compensator clamp, refuse;
  CompensatorOptions o;
  o.eq9 = true;
  ASSERT_EQ(clamp.Load(f, o, nullptr), LoadStatus::kOk);
  o.envelope_policy = EnvelopePolicy::kRefuse;
  ASSERT_EQ(refuse.Load(f, o, nullptr), LoadStatus::kOk);
  const double ch[2] = {50.0, 2.0};
  auto model_dz = [&](double z, double x, double th) { return FitterDz(f, Pose{z, x, th, {50.0, 2.0}}); };

  // x beyond the stroke: evaluated at x = 1500, flagged, dz/dx = 0.
  InverseResult r = clamp.Inverse(1000.0, 1600.0, 10.0, ch);
  EXPECT_EQ(r.status, Status::kLimited);
  EXPECT_EQ(r.flags, kFlagClamped);
  EXPECT_NEAR(r.dz_mm, model_dz(1000.0, 1500.0, 10.0), 1e-12);
  EXPECT_EQ(r.J_dz_in[1], 0.0);
  EXPECT_NE(r.J_dz_in[0], 0.0);
  EXPECT_EQ(r.z_cmd_mm, 1000.0 + r.dz_mm);  // z_r itself is not moved
  EXPECT_EQ(refuse.Inverse(1000.0, 1600.0, 10.0, ch).status, Status::kRefused);
  EXPECT_EQ(refuse.Forward(1000.0, 1600.0, 10.0, ch).status, Status::kRefused);

  // z below the envelope [50, 2150].
  r = clamp.Inverse(10.0, 700.0, 10.0, ch);
  EXPECT_EQ(r.flags, kFlagClamped);
  EXPECT_NEAR(r.dz_mm, model_dz(50.0, 700.0, 10.0), 1e-12);
  EXPECT_EQ(r.J_dz_in[0], 0.0);
  EXPECT_EQ(refuse.Inverse(10.0, 700.0, 10.0, ch).status, Status::kRefused);
  EXPECT_EQ(refuse.Forward(10.0 + r.dz_mm, 700.0, 10.0, ch).status, Status::kRefused);

  // theta arc [-100, 190] deg: 200 -> 190 (nearer), 250 -> -100 (= 260), 550 = 190 inside.
  r = clamp.Inverse(1000.0, 700.0, 200.0, ch);
  EXPECT_EQ(r.flags, kFlagClamped);
  EXPECT_NEAR(r.dz_mm, model_dz(1000.0, 700.0, 190.0), 1e-12);
  r = clamp.Inverse(1000.0, 700.0, 250.0, ch);
  EXPECT_NEAR(r.dz_mm, model_dz(1000.0, 700.0, -100.0), 1e-12);
  r = clamp.Inverse(1000.0, 700.0, 549.0, ch);
  EXPECT_EQ(r.status, Status::kOk);
  EXPECT_NEAR(r.dz_mm, model_dz(1000.0, 700.0, 189.0), 1e-9);

  // channel outside: payload 400 kg -> 150 kg.
  const double heavy[2] = {400.0, 2.0};
  r = clamp.Inverse(1000.0, 700.0, 10.0, heavy);
  EXPECT_EQ(r.flags, kFlagClamped);
  EXPECT_NEAR(r.dz_mm, FitterDz(f, Pose{1000.0, 700.0, 10.0, {150.0, 2.0}}), 1e-12);
  EXPECT_EQ(refuse.Inverse(1000.0, 700.0, 10.0, heavy).status, Status::kRefused);
}

// The default, exact inverse near the top of the stroke: a z_r within dz of
// it asks for a z' above the envelope; z' is flagged clamped (dz evaluated at
// the top, so the fork lands short by exactly the overshoot), or refused.
TEST(CompensatorStatus, ExactCommandBeyondTheStrokeIsClamped) {
  const CompFile f = PaperComp();
  CompensatorOptions o;
  Compensator clamp, refuse;
  ASSERT_EQ(clamp.Load(f, o, nullptr), LoadStatus::kOk);
  o.envelope_policy = EnvelopePolicy::kRefuse;
  ASSERT_EQ(refuse.Load(f, o, nullptr), LoadStatus::kOk);
  double z_hi = 0.0;
  for (const auto& r : f.envelope)
    if (r.name == "z_mm") z_hi = r.max;
  const double x = 1500.0, th = 0.0;
  const double dz_top = FitterDz(f, Pose{z_hi, x, th, {0, 0}});
  ASSERT_GT(dz_top, 1.0);
  // Inside: z_r + dz(z') stays below the top.
  InverseResult r = clamp.Inverse(z_hi - 2.0 * dz_top, x, th, nullptr);
  EXPECT_EQ(r.status, Status::kOk);
  EXPECT_LT(r.z_cmd_mm, z_hi);
  // z_r = top - dz/2: z' would be above the top.
  const double z_r = z_hi - 0.5 * dz_top;
  r = clamp.Inverse(z_r, x, th, nullptr);
  EXPECT_EQ(r.status, Status::kLimited);
  EXPECT_EQ(r.flags, kFlagClamped);
  EXPECT_NEAR(r.dz_mm, dz_top, 1e-12);
  EXPECT_EQ(r.z_cmd_mm, z_r + r.dz_mm);
  EXPECT_EQ(r.J_dz_in[0], 0.0);
  EXPECT_EQ(refuse.Inverse(z_r, x, th, nullptr).status, Status::kRefused);
}

// The arc of the bundled calibrations, -90 .. 180 deg (docs/runtime.md):
// 270 deg is -90 deg, on the arc's boundary and inside (not clamped); outside
// the arc an angle takes the nearer end, a tie (225 deg) the upper one.
TEST(CompensatorStatus, ThetaArcMinus90To180) {
  CompFile f = PaperComp();
  for (auto& r : f.envelope)
    if (r.name == "theta_deg") r = {"theta_deg", -90.0, 180.0};
  CompensatorOptions o;
  o.eq9 = true;  // dz at z_r: compared with the model at the same z
  Compensator c;
  ASSERT_EQ(c.Load(f, o, nullptr), LoadStatus::kOk);
  auto model_dz = [&](double th) { return FitterDz(f, Pose{1000.0, 1200.0, th, {0.0, 0.0}}); };
  struct Case {
    double theta, evaluated_at;
    bool clamped;
  };
  for (const Case& k : {Case{270.0, -90.0, false}, Case{-90.0, -90.0, false}, Case{180.0, 180.0, false},
                        Case{200.0, 180.0, true}, Case{225.0, 180.0, true}, Case{226.0, -90.0, true},
                        Case{269.0, -90.0, true}, Case{-100.0, -90.0, true}, Case{630.0, -90.0, false}}) {
    SCOPED_TRACE(k.theta);
    const InverseResult r = c.Inverse(1000.0, 1200.0, k.theta, nullptr);
    EXPECT_EQ(r.status, k.clamped ? Status::kLimited : Status::kOk);
    EXPECT_EQ(r.flags, k.clamped ? kFlagClamped : 0u);
    EXPECT_NEAR(r.dz_mm, model_dz(k.evaluated_at), 1e-9);
  }
}

TEST(CompensatorStatus, DzCap) {
  CompensatorOptions o;
  o.max_abs_dz_mm = 1.0;
  Compensator c;
  ASSERT_EQ(c.Load(PaperComp(), o, nullptr), LoadStatus::kOk);
  const InverseResult r = c.Inverse(1000.0, 1500.0, 0.0, nullptr);  // model dz ~ 5.8 mm
  EXPECT_EQ(r.status, Status::kLimited);
  EXPECT_EQ(r.flags, kFlagDzCapped);
  EXPECT_EQ(r.dz_mm, 1.0);
  EXPECT_EQ(r.J_dz_in, (std::array<double, 3>{0.0, 0.0, 0.0}));
  const ForwardResult fw = c.Forward(r.z_cmd_mm, 1500.0, 0.0, nullptr);
  EXPECT_EQ(fw.flags, kFlagDzCapped);
  EXPECT_NEAR(fw.z_mm, 1000.0, 1e-9);
}

TEST(CompensatorStatus, RateLimitAndReset) {
  CompensatorOptions o;
  o.eq9 = true;  // target = the model's dz at the pose (the limiter is the same code in both modes)
  o.max_step_dz_mm = 0.01;
  Compensator c;
  const CompFile f = PaperComp();
  ASSERT_EQ(c.Load(f, o, nullptr), LoadStatus::kOk);
  InverseResult r = c.Inverse(1000.0, 0.0, 0.0, nullptr);  // dz = 0 at x = 0 (x^2 factor)
  EXPECT_EQ(r.status, Status::kOk);
  EXPECT_EQ(r.dz_mm, 0.0);
  const double target = FitterDz(f, Pose{1000.0, 1500.0, 0.0, {0, 0}});
  int steps = 0;
  double prev = 0.0;
  for (; steps < 10000; ++steps) {
    r = c.Inverse(1000.0, 1500.0, 0.0, nullptr);
    EXPECT_LE(std::abs(r.dz_mm - prev), 0.01 + 1e-15);
    prev = r.dz_mm;
    if (r.status == Status::kOk) break;
    EXPECT_EQ(r.status, Status::kLimited);
    EXPECT_EQ(r.flags, kFlagRateLimited);
    EXPECT_EQ(r.J_dz_in, (std::array<double, 3>{0.0, 0.0, 0.0}));
  }
  EXPECT_EQ(steps, static_cast<int>(std::ceil(target / 0.01)) - 1);
  EXPECT_NEAR(r.dz_mm, target, 1e-12);
  // Errors hold the last value and do not move the limiter.
  EXPECT_EQ(c.Inverse(kNaN, 0.0, 0.0, nullptr).dz_mm, r.dz_mm);
  r = c.Inverse(1000.0, 0.0, 0.0, nullptr);
  EXPECT_EQ(r.flags, kFlagRateLimited);
  EXPECT_NEAR(r.dz_mm, target - 0.01, 1e-12);
  c.Reset();
  r = c.Inverse(1000.0, 1500.0, 0.0, nullptr);
  EXPECT_EQ(r.status, Status::kOk);
  EXPECT_NEAR(r.dz_mm, target, 1e-12);
}

TEST(CompensatorStatus, DeterministicSequence) {
  CompensatorOptions o;
  o.max_step_dz_mm = 0.05;
  const CompFile f = GeneralComp();
  Compensator c;
  ASSERT_EQ(c.Load(f, o, nullptr), LoadStatus::kOk);
  std::mt19937_64 rng(test::Seed() + 3);
  std::vector<Pose> poses;
  for (int i = 0; i < 200; ++i) poses.push_back(RandomPose(rng, f, 0.1));
  std::vector<double> a, b;
  for (const Pose& p : poses) a.push_back(c.Inverse(p.z, p.x, p.theta, p.ch).z_cmd_mm);
  c.Reset();
  for (const Pose& p : poses) b.push_back(c.Inverse(p.z, p.x, p.theta, p.ch).z_cmd_mm);
  EXPECT_EQ(a, b);
}

TEST(CompensatorStatus, NotLoadedAndBadOptions) {
  Compensator c;
  EXPECT_EQ(c.Inverse(1.0, 2.0, 3.0, nullptr).status, Status::kNotLoaded);
  EXPECT_EQ(c.Inverse(1.0, 2.0, 3.0, nullptr).z_cmd_mm, 1.0);
  EXPECT_EQ(c.Forward(1.0, 2.0, 3.0, nullptr).status, Status::kNotLoaded);
  CompensatorOptions o;
  o.max_abs_dz_mm = kNaN;
  LoadError e;
  EXPECT_EQ(c.Load(PaperComp(), o, &e), LoadStatus::kInvalidValue);
  EXPECT_EQ(e.Format(), "invalid compensator options: max_abs_dz_mm must be > 0 (inf = no cap)");
  o = CompensatorOptions{};
  o.max_step_dz_mm = 0.0;
  EXPECT_EQ(c.Load(PaperComp(), o, &e), LoadStatus::kInvalidValue);
  EXPECT_EQ(e.Format(), "invalid compensator options: max_step_dz_mm must be > 0 (inf = no rate limit)");
  EXPECT_FALSE(c.loaded());
  // A bad file leaves it unloaded with the loader's message.
  EXPECT_EQ(c.Load(std::string_view("{}"), CompensatorOptions{}, &e), LoadStatus::kUnknownFormat);
  EXPECT_EQ(e.Format(), "1:1: not a deflect compensation file: no \"format\" key");
  EXPECT_EQ(c.Inverse(1.0, 2.0, 3.0, nullptr).status, Status::kNotLoaded);
}

}  // namespace
}  // namespace libfit::runtime

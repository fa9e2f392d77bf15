// Compensation in the loop on the cylindrical robot (paper Eq. 9):
// z' = z_r + dz(z_r, x, theta) on every tick, with continuous z velocity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "libfit/interp/interpolator.hpp"
#include "programs.hpp"

namespace li = libfit::interp;

namespace {

// Closed-form stand-in for the paper model: dz = x^2/x_m^2 * (d0 + d1 z/z_m) * (1 + 0.2 cos theta).
double Dz(double z, double x, double th_deg) {
  const double xm = 1800.0, zm = 2200.0;
  return (x / xm) * (x / xm) * (12.0 + 6.0 * z / zm) * (1.0 + 0.2 * std::cos(th_deg * M_PI / 180.0));
}

// Refuses after fail_after Inverse calls (preview_fail_after Preview calls).
struct PaperLike final : li::ZCompensator {
  long calls = 0, fail_after = -1;
  mutable long previews = 0;
  long preview_fail_after = -1;
  bool Inverse(double z, double x, double th, double* out) noexcept override {
    ++calls;
    if (fail_after >= 0 && calls > fail_after) return false;
    *out = z + Dz(z, x, th);
    return std::isfinite(*out);
  }
  bool Preview(double z, double x, double th, double* out) const noexcept override {
    ++previews;
    if (preview_fail_after >= 0 && previews > preview_fail_after) return false;
    *out = z + Dz(z, x, th);
    return std::isfinite(*out);
  }
};

li::Program Cylindrical() {
  li::Program p;
  p.robot.type = li::RobotType::kCylindrical;
  p.robot.r0_mm = 350.0;
  p.robot.e_mm = 25.0;
  p.robot.x_max_mm = 1800.0;
  p.robot.singular_margin_deg = 5.0;
  p.start = {0.0, 700.0, 90.0, 500.0};
  // Extend the arm (x grows), traverse, lift and retract: dz changes all along.
  li::SegmentSpec a = li::testing::Lp(0.0, 1900.0, 90.0, 1000.0, 0.4);
  li::SegmentSpec b = li::testing::Lp(1500.0, 1900.0, 90.0, 1000.0, 0.4);
  b.to.z_mm = 900.0;
  li::SegmentSpec c = li::testing::Lp(1500.0, 800.0, 90.0, 1000.0, 0.4);
  c.to.z_mm = 900.0;
  p.segments = {a, b, c};
  return p;
}

}  // namespace

TEST(InterpComp, CommandIsReferencePlusSagEveryTickWithContinuousVelocity) {
  PaperLike comp;
  li::Interpolator ip;
  ip.SetCompensator(&comp);
  li::PlanError e;
  ASSERT_TRUE(ip.Load(Cylindrical(), li::Method::kDual, &e)) << e.Format();
  li::JointSetpoint sp = ip.StartSetpoint();
  EXPECT_NEAR(sp.z_cmd_mm, sp.q[3] + Dz(sp.q[3], sp.q[1], sp.q[0]), 1e-12);
  std::vector<double> z;
  z.push_back(sp.z_cmd_mm);
  double max_dz = 0.0;
  for (;;) {
    const li::Status st = ip.Tick(&sp);
    ASSERT_TRUE(st == li::Status::kWorking || st == li::Status::kFinished) << li::ToString(st);
    const double ref = sp.q[3] + Dz(sp.q[3], sp.q[1], sp.q[0]);
    ASSERT_NEAR(sp.z_cmd_mm, ref, 1e-9);
    max_dz = std::max(max_dz, Dz(sp.q[3], sp.q[1], sp.q[0]));
    z.push_back(sp.z_cmd_mm);
    if (st == li::Status::kFinished) break;
  }
  EXPECT_GT(max_dz, 10.0);  // the compensation is not negligible on this path
  // Continuous velocity: per-sample velocity change small against the peak velocity.
  double vmax = 0.0, dvmax = 0.0;
  for (std::size_t i = 1; i < z.size(); ++i) vmax = std::max(vmax, std::fabs(z[i] - z[i - 1]));
  for (std::size_t i = 2; i < z.size(); ++i) dvmax = std::max(dvmax, std::fabs(z[i] - 2 * z[i - 1] + z[i - 2]));
  EXPECT_GT(vmax, 0.0);
  EXPECT_LT(dvmax, 0.01 * vmax) << "z' velocity jumps";
  // The same path without the arm-stroke part of the sag moves z only where z_r does.
}

TEST(InterpComp, RefusalsAreReported) {
  {
    PaperLike comp;
    comp.preview_fail_after = 100;  // fails inside the dry run: Load refuses the program
    li::Interpolator ip;
    ip.SetCompensator(&comp);
    li::PlanError e;
    EXPECT_FALSE(ip.Load(Cylindrical(), li::Method::kDual, &e));
    EXPECT_NE(e.message.find("compensator"), std::string::npos) << e.message;
    EXPECT_EQ(comp.calls, 0);
  }
  {
    PaperLike comp;
    li::Interpolator ip;
    ip.SetCompensator(&comp);
    li::PlanError e;
    ASSERT_TRUE(ip.Load(Cylindrical(), li::Method::kDual, &e));
    EXPECT_EQ(comp.calls, 0);  // the dry run and the start setpoint only previewed
    EXPECT_GT(comp.previews, 100);
    comp.fail_after = comp.calls + 10;  // fails at run time
    li::JointSetpoint sp;
    li::Status st = li::Status::kWorking;
    for (int i = 0; i < 20 && st == li::Status::kWorking; ++i) st = ip.Tick(&sp);
    EXPECT_EQ(st, li::Status::kCompensationFailed);
    EXPECT_DOUBLE_EQ(sp.z_cmd_mm, sp.q[3]);  // uncompensated, never NaN
  }
}

// SCARA (contract section 5): the model inputs are theta = atan2(y, x) of the
// TCP and x = hypot(x, y) - radial_offset_mm (docs/cli.md, deflect interp --comp).
TEST(InterpComp, ScaraInputsAreTcpAngleAndRadiusMinusOffset) {
  for (double offset : {0.0, 350.0}) {
    li::Program p = li::testing::PaperProgram();
    p.robot.radial_offset_mm = offset;
    PaperLike comp;
    li::Interpolator ip;
    ip.SetCompensator(&comp);
    li::PlanError e;
    ASSERT_TRUE(ip.Load(p, li::Method::kDual, &e)) << e.Format();
    li::JointSetpoint sp;
    long ticks = 0;
    for (li::Status st = li::Status::kWorking; st == li::Status::kWorking; ++ticks) {
      st = ip.Tick(&sp);
      ASSERT_TRUE(st == li::Status::kWorking || st == li::Status::kFinished) << li::ToString(st);
      const double x = std::hypot(sp.tcp.x_mm, sp.tcp.y_mm) - offset;
      const double th = std::atan2(sp.tcp.y_mm, sp.tcp.x_mm) * 180.0 / M_PI;
      ASSERT_NEAR(sp.z_cmd_mm, sp.q[3] + Dz(sp.q[3], x, th), 1e-9) << "tick " << ticks;
    }
    EXPECT_GT(ticks, 1000);
  }
  li::Program bad = li::testing::PaperProgram();
  bad.robot.radial_offset_mm = std::nan("");
  PaperLike comp;
  li::Interpolator ip;
  ip.SetCompensator(&comp);
  li::PlanError e;
  EXPECT_FALSE(ip.Load(bad, li::Method::kDual, &e));
  EXPECT_NE(e.message.find("radial_offset_mm"), std::string::npos) << e.message;
}

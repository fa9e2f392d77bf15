// IK(FK(q)) == q sweeps, workspace and singularity handling.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "libfit/interp/kinematics.hpp"
#include "sweep.hpp"

namespace li = libfit::interp;

TEST(Kinematics, ScaraInverseOfForwardBothElbows) {
  std::mt19937_64 rng(libfit::test::Seed());
  std::uniform_real_distribution<double> ang(-170.0, 170.0), z(-500.0, 2200.0);
  for (int elbow : {1, -1}) {
    li::ScaraKinematics k({800.0, 800.0, 400.0}, elbow, 2.0);
    int checked = 0;
    for (int c = 0; c < libfit::test::Sweeps(); ++c) {
      li::Joints q{ang(rng), elbow * std::uniform_real_distribution<double>(3.0, 177.0)(rng), ang(rng), z(rng)};
      li::Pose p;
      k.Forward(q, &p);
      // near: q1 some turns away, so the unwrapping is exercised; q2, q3 near as well.
      li::Joints near = q;
      near[0] += 360.0 * std::uniform_int_distribution<int>(-2, 2)(rng);
      li::Joints back;
      const auto st = k.Inverse(p, near, &back);
      ASSERT_EQ(st, li::IkStatus::kOk);
      EXPECT_NEAR(back[0], near[0], 1e-9);
      EXPECT_NEAR(back[1], q[1], 1e-9);
      EXPECT_NEAR(back[2], q[2], 1e-9);
      EXPECT_DOUBLE_EQ(back[3], q[3]);
      ++checked;
    }
    EXPECT_EQ(checked, libfit::test::Sweeps());
  }
}

TEST(Kinematics, ScaraWorkspaceAndSingularity) {
  li::ScaraKinematics k({800.0, 800.0, 400.0}, 1, 2.0);
  li::Joints q;
  // Beyond reach of the wrist.
  EXPECT_EQ(k.Inverse({2100.0, 0.0, 0.0, 0.0}, {}, &q), li::IkStatus::kUnreachable);
  // Arm stretched: wrist exactly at L1 + L2.
  EXPECT_EQ(k.Inverse({2000.0, 0.0, 0.0, 0.0}, {}, &q), li::IkStatus::kSingular);
  // Within 2 deg of q2 = 0.
  li::Pose p;
  k.Forward({10.0, 1.5, 0.0, 0.0}, &p);
  EXPECT_EQ(k.Inverse(p, {}, &q), li::IkStatus::kSingular);
  k.Forward({10.0, 2.5, 0.0, 0.0}, &p);
  EXPECT_EQ(k.Inverse(p, {}, &q), li::IkStatus::kOk);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(k.Inverse({nan, 0.0, 0.0, 0.0}, {}, &q), li::IkStatus::kNonFinite);
  EXPECT_EQ(k.Inverse({1000.0, 0.0, std::numeric_limits<double>::infinity(), 0.0}, {}, &q),
            li::IkStatus::kNonFinite);
}

TEST(Kinematics, CylindricalInverseOfForward) {
  std::mt19937_64 rng(libfit::test::Seed() + 7);
  li::CylindricalKinematics k(350.0, 25.0, 1800.0, 5.0);
  for (int c = 0; c < libfit::test::Sweeps(); ++c) {
    double th = std::uniform_real_distribution<double>(6.0, 174.0)(rng);
    if (c % 2) th = -th;
    const li::Joints q{th, std::uniform_real_distribution<double>(0.0, 1800.0)(rng),
                       std::uniform_real_distribution<double>(-2500.0, 2500.0)(rng),
                       std::uniform_real_distribution<double>(0.0, 2200.0)(rng)};
    li::Pose p;
    k.Forward(q, &p);
    // The kinematics of docs/model.md without sag.
    const double r = 350.0 + q[1], a = q[0] * M_PI / 180.0;
    ASSERT_NEAR(p.x_mm, q[2] + r * std::cos(a) - 25.0 * std::sin(a), 1e-9);
    ASSERT_NEAR(p.y_mm, r * std::sin(a) + 25.0 * std::cos(a), 1e-9);
    li::Joints back;
    ASSERT_EQ(k.Inverse(p, q, &back), li::IkStatus::kOk);
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(back[j], q[j], 1e-8);
    double x, t;
    ASSERT_TRUE(k.CompensationInputs(back, &x, &t));
    EXPECT_NEAR(x, q[1], 1e-8);
  }
  li::Joints q;
  li::Pose p;
  k.Forward({0.0, 100.0, 0.0, 0.0}, &p);  // arm along the traverse
  EXPECT_NE(k.Inverse(p, {}, &q), li::IkStatus::kOk);
  k.Forward({90.0, 1900.0 - 350.0 + 400.0, 0.0, 0.0}, &p);  // beyond the stroke
  EXPECT_EQ(k.Inverse(p, {}, &q), li::IkStatus::kUnreachable);
}

// Test programs: the paper's LP1-CP1-LP2-CP2-LP3 (as data/paths/paper_lp_cp.json)
// and variants.
#pragma once

#include <cmath>

#include "libfit/interp/program.hpp"

namespace libfit::interp::testing {

inline SegmentSpec Lp(double x, double y, double phi, double v, double t) {
  SegmentSpec s;
  s.type = SegmentType::kLp;
  s.to = {x, y, phi, 0.0};
  s.speed_mm_s = v;
  s.acc_s = s.dec_s = s.overlap_s = t;
  return s;
}

inline SegmentSpec Cp(double vx, double vy, double x, double y, double phi, double v, double t) {
  SegmentSpec s = Lp(x, y, phi, v, t);
  s.type = SegmentType::kCp;
  s.via_x_mm = vx;
  s.via_y_mm = vy;
  return s;
}

// U around the robot base: LP1 along -x at y = 1110, CP1 R 700 (phi 90 -> 180),
// LP2 along -y at x = -750, CP2 (phi 180 -> 270), LP3 along +x. 1000 mm/s,
// acc = dec = overlap = 0.8 s, SCARA 700/700/450 mm.
inline Program PaperProgram(double v = 1000.0, double t = 0.8) {
  Program p;
  p.robot.type = RobotType::kScara;
  p.robot.link_mm = {700.0, 700.0, 450.0};
  p.robot.elbow = 1;
  p.robot.joint_max = {210.0, 210.0, 250.0, 0.0};
  p.sample_time_s = 0.001;
  p.filter_order = 1;
  p.start = {540.0, 1110.0, 90.0, 0.0};
  const double r = 700.0, h = r * std::sqrt(0.5), xl = -750.0, yt = 1110.0;
  p.segments = {
      Lp(xl + r, yt, 90.0, v, t),
      Cp(xl + r - h, yt - r + h, xl, yt - r, 180.0, v, t),
      Lp(xl, -yt + r, 180.0, v, t),
      Cp(xl + r - h, -yt + r - h, xl + r, -yt, 270.0, v, t),
      Lp(540.0, -yt, 270.0, v, t),
  };
  return p;
}

}  // namespace libfit::interp::testing

namespace libfit::interp::testing {

// Glass transfer (as data/paths/glass_transfer.json): acquire from buffer A
// (+y), transfer, inject into buffer B (-x), return. corner_tol_mm per junction.
inline Program GlassProgram() {
  Program p;
  p.robot.type = RobotType::kScara;
  p.robot.link_mm = {700.0, 700.0, 450.0};
  p.robot.elbow = 1;
  p.robot.joint_max = {210.0, 210.0, 250.0, 1500.0};
  p.start = {0.0, 700.0, 90.0, 0.0};
  ScaraKinematics k(p.robot.link_mm, 1);
  auto ptp = [&](Pose pose, double tol) {
    SegmentSpec s;
    s.type = SegmentType::kPtp;
    Joints q{};
    k.Inverse(pose, Joints{0.0, 90.0, 0.0, 0.0}, &q);
    s.to_joints = q;
    s.speed_pct = 100.0;
    s.acc_s = s.dec_s = 0.3;
    s.corner_tol_mm = tol;
    return s;
  };
  auto lp = [&](double x, double y, double phi, double z, double v, double acc, double tol) {
    SegmentSpec s;
    s.type = SegmentType::kLp;
    s.to = {x, y, phi, z};
    s.speed_mm_s = v;
    s.acc_s = s.dec_s = acc;
    s.corner_tol_mm = tol;
    return s;
  };
  p.segments = {
      ptp({0.0, 900.0, 90.0, 100.0}, 10.0),        lp(0.0, 1500.0, 90.0, 100.0, 1000.0, 0.3, 0.0),
      lp(0.0, 1500.0, 90.0, 130.0, 200.0, 0.1, 0.0), lp(0.0, 900.0, 90.0, 130.0, 1000.0, 0.3, 100.0),
      ptp({-900.0, 0.0, 180.0, 600.0}, 10.0),      lp(-1500.0, 0.0, 180.0, 600.0, 1000.0, 0.3, 0.0),
      lp(-1500.0, 0.0, 180.0, 570.0, 200.0, 0.1, 0.0), lp(-900.0, 0.0, 180.0, 570.0, 1000.0, 0.3, 100.0),
      ptp({0.0, 700.0, 90.0, 0.0}, -1.0),
  };
  return p;
}

}  // namespace libfit::interp::testing

#include "libfit/interp/program.hpp"

#include <cmath>
#include <numbers>

namespace libfit::interp {

const char* ToString(SegmentType t) noexcept {
  switch (t) {
    case SegmentType::kPtp: return "PTP";
    case SegmentType::kLp: return "LP";
    case SegmentType::kCp: return "CP";
  }
  return "?";
}

std::unique_ptr<Kinematics> MakeKinematics(const RobotSpec& r) {
  if (r.type == RobotType::kCylindrical)
    return std::make_unique<CylindricalKinematics>(r.r0_mm, r.e_mm, r.x_max_mm, r.singular_margin_deg);
  return std::make_unique<ScaraKinematics>(r.link_mm, r.elbow, r.singular_margin_deg, r.radial_offset_mm);
}

Pose SegmentGeometry::At(double s) const noexcept {
  const double sc = std::fmin(std::fmax(s, 0.0), length);
  const double f = length > 0.0 ? sc / length : 0.0;
  Pose p;
  p.phi_deg = p0.phi_deg + f * (p1.phi_deg - p0.phi_deg);
  p.z_mm = p0.z_mm + f * (p1.z_mm - p0.z_mm);
  if (type == SegmentType::kLp) {
    // Interpolate from whichever end is nearer so both ends are exact.
    if (f <= 0.5) {
      p.x_mm = p0.x_mm + sc * ux;
      p.y_mm = p0.y_mm + sc * uy;
      p.z_mm = p0.z_mm + sc * uz;
    } else {
      const double r = length - sc;
      p.x_mm = p1.x_mm - r * ux;
      p.y_mm = p1.y_mm - r * uy;
      p.z_mm = p1.z_mm - r * uz;
    }
    if (f >= 1.0) p = p1;
  } else if (type == SegmentType::kCp) {
    const double a = a0_rad + dir * sc;
    p.x_mm = cx + radius_mm * std::cos(a);
    p.y_mm = cy + radius_mm * std::sin(a);
    if (f <= 0.0) { p.x_mm = p0.x_mm; p.y_mm = p0.y_mm; }
    if (f >= 1.0) p = p1;
  } else {
    p = p0;
  }
  return p;
}

Joints SegmentGeometry::JointsAt(double s) const noexcept {
  const double f = std::fmin(std::fmax(length > 0 ? s / length : 1.0, 0.0), 1.0);
  Joints q;
  for (int i = 0; i < kJoints; ++i) q[i] = f >= 1.0 ? q1[i] : q0[i] + f * (q1[i] - q0[i]);
  return q;
}

double SegmentGeometry::MmPerUnit() const noexcept {
  if (type == SegmentType::kLp) return 1.0;
  if (type == SegmentType::kCp) return radius_mm;
  return 0.0;
}

double SegmentGeometry::SignedDistance(double x, double y) const noexcept {
  if (type == SegmentType::kLp) {
    const double lxy = std::hypot(p1.x_mm - p0.x_mm, p1.y_mm - p0.y_mm);
    const double dx = x - p0.x_mm, dy = y - p0.y_mm;
    if (lxy < 1e-12) return std::hypot(dx, dy);  // z-only line: a point in the plane
    const double tx = (p1.x_mm - p0.x_mm) / lxy, ty = (p1.y_mm - p0.y_mm) / lxy;
    const double along = dx * tx + dy * ty, side = tx * dy - ty * dx;
    if (along < 0.0) return std::copysign(std::hypot(dx, dy), side);
    if (along > lxy) return std::copysign(std::hypot(x - p1.x_mm, y - p1.y_mm), side);
    return side;
  }
  if (type == SegmentType::kCp) {
    const double dx = x - cx, dy = y - cy, rho = std::hypot(dx, dy);
    // Angle of the point measured from the start, in the direction of travel.
    double a = dir * (std::atan2(dy, dx) - a0_rad);
    a = std::remainder(a, 2.0 * std::numbers::pi);
    if (a < 0.0) a += 2.0 * std::numbers::pi;
    // Left of travel: inside the circle for ccw (dir > 0).
    const double side = dir * (radius_mm - rho);
    if (a <= length) return side;
    const double d0 = std::hypot(x - p0.x_mm, y - p0.y_mm), d1 = std::hypot(x - p1.x_mm, y - p1.y_mm);
    return std::copysign(std::fmin(d0, d1), side);
  }
  return 0.0;
}

bool BuildLine(const Pose& from, const Pose& to, SegmentGeometry* g, std::string* why) {
  g->type = SegmentType::kLp;
  g->p0 = from;
  g->p1 = to;
  const double dx = to.x_mm - from.x_mm, dy = to.y_mm - from.y_mm, dz = to.z_mm - from.z_mm;
  g->length = std::sqrt(dx * dx + dy * dy + dz * dz);
  if (!std::isfinite(g->length) || g->length < 1e-6) {
    *why = "LP has zero length (rotation-only moves need PTP)";
    return false;
  }
  g->ux = dx / g->length;
  g->uy = dy / g->length;
  g->uz = dz / g->length;
  return true;
}

bool BuildArc(const Pose& from, double vx, double vy, const Pose& to, SegmentGeometry* g, std::string* why) {
  g->type = SegmentType::kCp;
  g->p0 = from;
  g->p1 = to;
  const double ax = from.x_mm, ay = from.y_mm, bx = vx, by = vy, cx = to.x_mm, cy = to.y_mm;
  const double d = 2.0 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by));
  const double scale = std::fmax(1.0, std::hypot(bx - ax, by - ay) * std::hypot(cx - ax, cy - ay));
  if (!std::isfinite(d) || std::fabs(d) < 1e-9 * scale) {
    *why = "CP start, via and to are collinear or coincide";
    return false;
  }
  const double a2 = ax * ax + ay * ay, b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
  g->cx = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d;
  g->cy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d;
  g->radius_mm = std::hypot(ax - g->cx, ay - g->cy);
  // Orientation of (start, via, to): d > 0 is counter-clockwise.
  g->dir = d > 0.0 ? 1.0 : -1.0;
  g->a0_rad = std::atan2(ay - g->cy, ax - g->cx);
  double sweep = g->dir * (std::atan2(cy - g->cy, cx - g->cx) - g->a0_rad);
  sweep = std::fmod(sweep, 2.0 * std::numbers::pi);
  if (sweep <= 0.0) sweep += 2.0 * std::numbers::pi;
  g->length = sweep;
  if (!std::isfinite(g->radius_mm) || g->radius_mm < 1e-6) {
    *why = "CP radius is zero";
    return false;
  }
  return true;
}

}  // namespace libfit::interp

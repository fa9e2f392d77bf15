#include "libfit/interp/kinematics.hpp"

#include <cmath>
#include <numbers>

#include "libfit/model/kinematics.hpp"

namespace libfit::interp {
namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
bool Finite(const Pose& p) {
  return std::isfinite(p.x_mm) && std::isfinite(p.y_mm) && std::isfinite(p.phi_deg) && std::isfinite(p.z_mm);
}
}  // namespace

double UnwrapNearDeg(double a_deg, double ref_deg) noexcept {
  return a_deg + 360.0 * std::round((ref_deg - a_deg) / 360.0);
}

ScaraKinematics::ScaraKinematics(const std::array<double, 3>& link_mm, int elbow, double singular_margin_deg,
                                 double radial_offset_mm) noexcept
    : l_(link_mm),
      elbow_(elbow >= 0 ? 1 : -1),
      margin_sin_(std::sin(singular_margin_deg * kDeg)),
      radial_offset_mm_(radial_offset_mm) {}

void ScaraKinematics::Forward(const Joints& q, Pose* p) const noexcept {
  const double a1 = q[0] * kDeg, a12 = (q[0] + q[1]) * kDeg, phi = q[0] + q[1] + q[2];
  const double a123 = phi * kDeg;
  p->x_mm = l_[0] * std::cos(a1) + l_[1] * std::cos(a12) + l_[2] * std::cos(a123);
  p->y_mm = l_[0] * std::sin(a1) + l_[1] * std::sin(a12) + l_[2] * std::sin(a123);
  p->phi_deg = phi;
  p->z_mm = q[3];
}

IkStatus ScaraKinematics::Inverse(const Pose& p, const Joints& near, Joints* q) const noexcept {
  if (!Finite(p)) return IkStatus::kNonFinite;
  const double phi = p.phi_deg * kDeg;
  const double wx = p.x_mm - l_[2] * std::cos(phi), wy = p.y_mm - l_[2] * std::sin(phi);
  const double r2 = wx * wx + wy * wy;
  const double c2 = (r2 - l_[0] * l_[0] - l_[1] * l_[1]) / (2.0 * l_[0] * l_[1]);
  if (!(c2 >= -1.0 - 1e-12 && c2 <= 1.0 + 1e-12)) return IkStatus::kUnreachable;
  const double c2c = std::fmin(1.0, std::fmax(-1.0, c2));
  // sin q2 from the clamped cosine, with the elbow sign (paper: elbow kept fixed).
  const double s2 = elbow_ * std::sqrt(std::fmax(0.0, 1.0 - c2c * c2c));
  const double q2 = std::atan2(s2, c2c);
  const double q1 = std::atan2(wy, wx) - std::atan2(l_[1] * s2, l_[0] + l_[1] * c2c);
  Joints out;
  out[0] = UnwrapNearDeg(q1 / kDeg, near[0]);
  out[1] = UnwrapNearDeg(q2 / kDeg, near[1]);
  out[2] = UnwrapNearDeg(p.phi_deg - out[0] - out[1], near[2]);
  out[3] = p.z_mm;
  *q = out;
  return std::fabs(s2) < margin_sin_ ? IkStatus::kSingular : IkStatus::kOk;
}

double ScaraKinematics::Conditioning(const Joints& q) const noexcept { return std::fabs(std::sin(q[1] * kDeg)); }

bool ScaraKinematics::CompensationInputs(const Joints& q, double* x_mm, double* theta_deg) const noexcept {
  Pose p;
  Forward(q, &p);
  *x_mm = std::hypot(p.x_mm, p.y_mm) - radial_offset_mm_;
  *theta_deg = std::atan2(p.y_mm, p.x_mm) / kDeg;
  return true;
}

CylindricalKinematics::CylindricalKinematics(double r0_mm, double e_mm, double x_max_mm,
                                             double singular_margin_deg) noexcept
    : r0_(r0_mm), e_(e_mm), x_max_(x_max_mm), margin_sin_(std::sin(singular_margin_deg * kDeg)) {}

void CylindricalKinematics::Forward(const Joints& q, Pose* p) const noexcept {
  const double th = q[0] * kDeg;
  double P[3];
  model::ReflectorPosition(q[2], q[1], std::cos(th), std::sin(th), q[3], r0_, e_, 0.0, P);
  p->x_mm = P[0];
  p->y_mm = P[1];
  p->phi_deg = q[0];
  p->z_mm = P[2];
}

IkStatus CylindricalKinematics::Inverse(const Pose& p, const Joints& near, Joints* q) const noexcept {
  if (!Finite(p)) return IkStatus::kNonFinite;
  const double th_deg = UnwrapNearDeg(p.phi_deg, near[0]);
  const double th = th_deg * kDeg, c = std::cos(th), s = std::sin(th);
  if (std::fabs(s) < 1e-12) return IkStatus::kUnreachable;
  const double r = (p.y_mm - e_ * c) / s;
  const double x = r - r0_;
  if (x < -1e-9 || x > x_max_ + 1e-9) return IkStatus::kUnreachable;
  Joints out{th_deg, x, p.x_mm - r * c + e_ * s, p.z_mm};
  *q = out;
  return std::fabs(s) < margin_sin_ ? IkStatus::kSingular : IkStatus::kOk;
}

double CylindricalKinematics::Conditioning(const Joints& q) const noexcept { return std::fabs(std::sin(q[0] * kDeg)); }

bool CylindricalKinematics::CompensationInputs(const Joints& q, double* x_mm, double* theta_deg) const noexcept {
  *x_mm = q[1];
  *theta_deg = q[0];
  return true;
}

}  // namespace libfit::interp

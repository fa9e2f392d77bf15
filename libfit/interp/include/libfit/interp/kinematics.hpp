// Robot kinematics for the interpolator: the SCARA 3R of docs/formats.md
// (plus a z axis) and the cylindrical robot of docs/model.md.
// Joint vectors are in degrees (rotary) and mm (linear); all calls are
// noexcept and allocation-free.
#pragma once

#include <array>

namespace libfit::interp {

inline constexpr int kJoints = 4;
// SCARA: (q1_deg, q2_deg, q3_deg, z_mm); cylindrical: (theta_deg, x_mm, T_mm, z_mm).
using Joints = std::array<double, kJoints>;

// TCP pose: position in the robot base frame and fork direction phi about +Z.
struct Pose {
  double x_mm = 0.0, y_mm = 0.0, phi_deg = 0.0, z_mm = 0.0;
};

enum class IkStatus : int {
  kOk = 0,
  kUnreachable = 1,  // outside the workspace (q filled with nothing useful)
  kSingular = 2,     // solved, but closer to a singularity than the margin (q filled)
  kNonFinite = 3,    // NaN/inf input
};

class Kinematics {
 public:
  virtual ~Kinematics() = default;
  virtual void Forward(const Joints& q, Pose* p) const noexcept = 0;
  // Solution nearest to `near`: rotary joints are unwrapped to the turn closest to near.
  virtual IkStatus Inverse(const Pose& p, const Joints& near, Joints* q) const noexcept = 0;
  // Distance from a singularity, 0 at the singularity, 1 far from it.
  virtual double Conditioning(const Joints& q) const noexcept = 0;
  // Inputs of the deflection model (docs/model.md); false if this robot has none.
  virtual bool CompensationInputs(const Joints&, double* /*x_mm*/, double* /*theta_deg*/) const noexcept {
    return false;
  }
  // Index of the z axis in the joint vector.
  static constexpr int kZ = 3;
};

// x = L1 cos q1 + L2 cos(q1+q2) + L3 cos(q1+q2+q3), y likewise with sin,
// phi = q1+q2+q3; elbow = sign of q2 kept by Inverse(). Singular at
// sin q2 = 0 (arm stretched or folded): Conditioning = |sin q2|.
// Deflection-model inputs of the TCP (x, y): theta_deg = atan2(y, x) (the
// arm's direction about +Z, CCW from +X, in (-180, 180]) and x_mm = hypot(x, y)
// - radial_offset_mm (the radial extension from the base axis).
class ScaraKinematics final : public Kinematics {
 public:
  ScaraKinematics(const std::array<double, 3>& link_mm, int elbow, double singular_margin_deg = 2.0,
                  double radial_offset_mm = 0.0) noexcept;
  void Forward(const Joints& q, Pose* p) const noexcept override;
  IkStatus Inverse(const Pose& p, const Joints& near, Joints* q) const noexcept override;
  double Conditioning(const Joints& q) const noexcept override;
  bool CompensationInputs(const Joints& q, double* x_mm, double* theta_deg) const noexcept override;
  int elbow() const noexcept { return elbow_; }

 private:
  std::array<double, 3> l_;
  int elbow_;
  double margin_sin_;
  double radial_offset_mm_ = 0.0;
};

// The kinematics of docs/model.md without sag: P = [T + (r0+x) cos th - e sin th,
// (r0+x) sin th + e cos th, z], phi = theta. Inverse takes theta = phi and
// solves the 2x2 linear system for (T, x); singular where sin(theta) = 0
// (arm along the traverse: T and x redundant), Conditioning = |sin theta|.
class CylindricalKinematics final : public Kinematics {
 public:
  CylindricalKinematics(double r0_mm, double e_mm, double x_max_mm, double singular_margin_deg = 5.0) noexcept;
  void Forward(const Joints& q, Pose* p) const noexcept override;
  IkStatus Inverse(const Pose& p, const Joints& near, Joints* q) const noexcept override;
  double Conditioning(const Joints& q) const noexcept override;
  bool CompensationInputs(const Joints& q, double* x_mm, double* theta_deg) const noexcept override;

 private:
  double r0_, e_, x_max_, margin_sin_;
};

// Angle a + 360 k (deg) nearest to ref.
double UnwrapNearDeg(double a_deg, double ref_deg) noexcept;

}  // namespace libfit::interp

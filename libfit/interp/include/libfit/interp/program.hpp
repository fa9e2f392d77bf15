// A motion program (docs/formats.md, PATH.json) and the geometry of its
// segments. Configuration-time types: they may allocate.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "libfit/interp/kinematics.hpp"

namespace libfit::interp {

enum class SegmentType : int { kPtp = 0, kLp = 1, kCp = 2 };
const char* ToString(SegmentType t) noexcept;

struct SegmentSpec {
  SegmentType type = SegmentType::kLp;
  Pose to;                            // LP/CP target; to.z_mm absolute
  double via_x_mm = 0.0, via_y_mm = 0.0;  // CP: a point on the arc between start and to
  Joints to_joints{};                 // PTP target (deg / mm)
  double speed_mm_s = 0.0;            // LP: along the 3-D line; CP: tangential in the xy plane
  double speed_pct = 100.0;           // PTP: percent of robot joint_max
  double acc_s = 0.0, dec_s = 0.0;    // ramp times
  double jerk_s = -1.0;               // filter_order 2: second-stage length (default ramp/2)
  double overlap_s = 0.0;             // next segment starts this long before this one ends
  double overlap_mm = -1.0;           // >= 0: overlap by remaining length instead (LP/CP)
  double corner_tol_mm = -1.0;        // tuner: tolerance of the junction after this segment
};

enum class RobotType : int { kScara = 0, kCylindrical = 1 };

struct RobotSpec {
  RobotType type = RobotType::kScara;
  std::array<double, 3> link_mm{600.0, 600.0, 300.0};  // SCARA L1, L2, L3
  int elbow = 1;                                       // SCARA: sign of q2
  double r0_mm = 0.0, e_mm = 0.0, x_max_mm = 2000.0;   // cylindrical (docs/model.md)
  Joints joint_max{0.0, 0.0, 0.0, 0.0};                // deg/s or mm/s; 0 = unlimited
  double singular_margin_deg = 2.0;
  double radial_offset_mm = 0.0;  // SCARA: model x = TCP radius - this (ScaraKinematics::CompensationInputs)
};

// Planning limits, refused by Interpolator::Load with a PlanError: they bound
// the memory of the filters and the time Load spends (it simulates every sample).
inline constexpr int kMaxFilterTaps = 100000;         // samples per ramp (100 s at 1 ms)
inline constexpr long kMaxProgramSamples = 1000000;   // sum of the segments' samples (1000 s at 1 ms)
inline constexpr int kMaxSegments = 10000;            // each walked at 2000 points for reachability

struct Program {
  RobotSpec robot;
  double sample_time_s = 0.001;
  int filter_order = 1;
  Pose start;
  std::vector<SegmentSpec> segments;
};

std::unique_ptr<Kinematics> MakeKinematics(const RobotSpec& robot);

// Geometry of one segment over its own path parameter s in [0, length]:
// LP: mm along the 3-D line; CP: rad of arc angle; PTP: 0..1.
struct SegmentGeometry {
  SegmentType type = SegmentType::kLp;
  Pose p0, p1;
  double length = 0.0;                // in s units
  double ux = 0, uy = 0, uz = 0;      // LP unit direction
  double cx = 0, cy = 0, radius_mm = 0, a0_rad = 0, dir = 1;  // CP: centre, start angle, +1 ccw
  Joints q0{}, q1{};                  // PTP
  // Pose at s (clamped to [0, length]); PTP poses are not defined (q only).
  Pose At(double s) const noexcept;
  Joints JointsAt(double s) const noexcept;  // PTP only
  // Signed xy distance of (x, y) from this segment's geometry (LP/CP), + left of travel.
  double SignedDistance(double x_mm, double y_mm) const noexcept;
  // mm of path per unit of s (LP 1, CP radius; PTP 0).
  double MmPerUnit() const noexcept;
};

// Builds LP/CP geometry from a start pose; false with a message when degenerate.
bool BuildLine(const Pose& from, const Pose& to, SegmentGeometry* g, std::string* why);
bool BuildArc(const Pose& from, double via_x, double via_y, const Pose& to, SegmentGeometry* g, std::string* why);

}  // namespace libfit::interp

// The online interpolator (paper Section 2): acc/dec filters, IK, joint
// velocity superposition, override, pause/resume and compensation in the loop.
//
//   Interpolator ip;
//   PlanError err;
//   if (!ip.Load(program, Method::kDual, &err)) { ... err.Format() ... }   // allocates
//   JointSetpoint sp;
//   while (ip.Tick(&sp) == Status::kWorking) send(sp);                     // no allocation
//
// Method::kSingle is the conventional scheme (paper Fig. 5): the unfiltered
// path is sampled at constant speed, converted by IK, and ONE filter smooths
// the joint increments; it needs acc = dec = overlap on every segment.
// Method::kDual is the paper's (Fig. 6): each segment's own path parameter
// (mm along an LP, arc angle of a CP, 0..1 of a PTP joint move) runs through
// its own acc/dec filter, IK is applied per segment, and the joint motions of
// the (at most two) overlapping segments are summed:
//   q[n] = q_base + sum_active (IK(pose_k(s_k[n])) - IK(pose_k(0))),
// which is the sum of the per-segment joint increments without drift, so
// outside an overlap window the TCP is exactly on the programmed geometry.
// Two filter slots are reused for any number of segments.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "libfit/interp/compensator.hpp"
#include "libfit/interp/filter.hpp"
#include "libfit/interp/kinematics.hpp"
#include "libfit/interp/program.hpp"

namespace libfit::interp {

enum class Method : int { kSingle = 0, kDual = 1 };
const char* ToString(Method m) noexcept;

// Success first (value 0), as the runtime's statuses; the valid setpoints
// (kWorking, kFinished, kJointSpeedExceeded) before the faults.
enum class Status : int {
  kWorking = 0,              // setpoint valid, motion continues (also while paused)
  kFinished = 1,             // setpoint valid: the final position (and every later tick)
  kJointSpeedExceeded = 2,   // setpoint valid, but a joint exceeds joint_max
  kCompensationFailed = 3,   // ZCompensator refused: z_cmd_mm = z_r (uncompensated)
  kIkFailed = 4,             // a segment pose could not be solved: setpoint held
  kNonFinite = 5,            // NaN/inf met: setpoint held
  kNotLoaded = 6,
};
const char* ToString(Status s) noexcept;

struct JointSetpoint {
  double t_s = 0.0;            // time of this setpoint (tick n -> (n+1) Ts)
  Joints q{};                  // joint setpoint (deg / mm), z = q[3] is z_r
  double z_cmd_mm = 0.0;       // z' = z_r + dz (equals z_r without compensator)
  Pose tcp;                    // FK of q
  int segment = -1;            // newest active segment (0-based), -1 none
  int segment_prev = -1;       // the older segment inside an overlap window, else -1
  bool ptp = false;            // a PTP segment is active: no path geometry
  double override_pct = 100.0; // override in effect
};

struct PlanError {
  int segment = -1;     // 0-based; -1: the program as a whole
  std::string field;    // key of the offending value in PATH.json (e.g. "overlap_s"), may be empty
  std::string message;
  std::string Format() const;  // "segment 3 (LP): ..." (1-based)
};

// Nominal (100 % override) plan of one segment, filled by Load().
struct SegmentPlan {
  SegmentGeometry geometry;
  FilterShape acc, dec;
  double rate = 0.0;          // s units per sample at 100 %
  double speed_scale = 1.0;   // < 1 when too short for its speed with these ramps
  int overlap_samples = 0;    // next starts when this one has overlap_samples-1 moving samples left
  long duration_steps = 0;    // moving samples when run alone
  long start_step = 0, end_step = 0;  // nominal first / last moving step in the program
  Joints q_start{}, q_end{};  // programmed joints at both ends
  Joints q_ik0{};             // IK at s = 0 (Cartesian segments)
};

struct PlanSummary {
  std::vector<SegmentPlan> segments;
  long total_steps = 0;           // nominal moving steps: cycle time = total_steps * Ts
  double cycle_time_s = 0.0;
  double peak_speed_ratio = 0.0;  // max |dq/dt| / joint_max at 100 %
  double max_override_pct = 150.0;
};

class Interpolator {
 public:
  static constexpr double kMaxOverridePct = 150.0;

  Interpolator();
  ~Interpolator();
  Interpolator(const Interpolator&) = delete;
  Interpolator& operator=(const Interpolator&) = delete;

  // Before Load(); null = none. Only robots with CompensationInputs (cylindrical, SCARA) accept one.
  void SetCompensator(ZCompensator* compensator) noexcept { comp_ = compensator; }

  // Validates and plans the program (dry run at 100 %: reachability,
  // singularities, joint speed limits, overlaps, compensation). Allocates.
  // The compensator is only asked through ZCompensator::Preview: its state
  // is as before. On failure nothing is loaded and error (may be null) says why.
  bool Load(const Program& program, Method method, PlanError* error);

  // Real time, no allocation, no exceptions.
  Status Tick(JointSetpoint* out) noexcept;
  void Restart() noexcept;                      // back to the start; override and pause kept
  bool SetOverride(double pct) noexcept;        // clamped to [0, max_override_pct]; false on NaN
  void Pause() noexcept { paused_ = true; }     // ramps down through the filters, path kept
  void Resume() noexcept { paused_ = false; }
  bool paused() const noexcept { return paused_; }
  double override_pct() const noexcept { return override_pct_; }

  bool loaded() const noexcept { return loaded_; }
  bool finished() const noexcept { return finished_; }  // the final setpoint was given
  Method method() const noexcept { return method_; }
  const PlanSummary& plan() const noexcept { return plan_; }
  const Kinematics& kinematics() const noexcept { return *kin_; }
  const Program& program() const noexcept { return program_; }
  const Joints& start_joints() const noexcept { return q_start_; }
  std::vector<SegmentGeometry> geometry() const;
  // Start setpoint (t = 0), as a TRAJ row before the first tick.
  JointSetpoint StartSetpoint() const noexcept;

  struct Generator;  // per-segment path-parameter rate generator (interpolator.cpp)
  struct Slot;

 private:
  bool Plan(PlanError* error);
  bool DryRun(PlanError* error);
  bool Compensate(const Joints& q, double* z_cmd_mm) const noexcept;
  void StartSlot(int slot, int segment) noexcept;
  Status TickDual(JointSetpoint* out) noexcept;
  Status TickSingle(JointSetpoint* out) noexcept;
  Status Finish(Status st, const Joints& q, int seg, int seg_prev, bool ptp, JointSetpoint* out) noexcept;

  Program program_;
  Method method_ = Method::kDual;
  std::unique_ptr<Kinematics> kin_;
  ZCompensator* comp_ = nullptr;
  PlanSummary plan_;
  Joints q_start_{};
  bool loaded_ = false;

  // Run state.
  std::unique_ptr<Slot[]> slots_;  // two slots (dual), one generator slot (single)
  FirFilter joint_filter_;         // single method
  Joints q_base_{}, q_out_{}, q_single_{}, q_last_{};
  long step_ = 0, last_input_step_ = -1;
  int next_ = 0;
  bool finished_ = false, paused_ = false;
  double override_pct_ = 100.0;
  JointSetpoint last_{};
  // Dry-run diagnostics.
  bool dry_ = false;
  bool preview_ = false;  // inside Load: the compensator through Preview only
  int fault_segment_ = -1;
  IkStatus fault_ik_ = IkStatus::kOk;
  int singular_segment_ = -1;
  bool slot_conflict_ = false;
  int conflict_segment_ = -1;
};

}  // namespace libfit::interp

// The motion program of a simulated calibration campaign: a timeline of
// point-to-point moves (every axis a trapezoidal velocity profile, all axes
// starting together) each followed by a dwell, evaluated in closed form at
// any time, so tracker and controller may sample at different instants.
#pragma once

#include <array>
#include <vector>

#include "libfit/sim/scenario.hpp"

namespace libfit::sim {

enum Axis : int { kAxisZ = 0, kAxisTheta = 1, kAxisX = 2, kAxisT = 3, kNumAxes = 4 };

// Rest-to-rest trapezoid (triangle when the distance is short).
struct Trapezoid {
  double p0 = 0.0, p1 = 0.0;
  double v = 0.0, a = 0.0;        // peak speed and acceleration (>= 0)
  double t_acc = 0.0, t_flat = 0.0;
  static Trapezoid Make(double p0, double p1, double v_max, double a_max);
  double duration() const noexcept { return 2.0 * t_acc + t_flat; }
  // Position, velocity, acceleration at time tau since the start (clamped).
  void At(double tau, double* p, double* vel, double* acc) const noexcept;
};

using AxisArray = std::array<double, kNumAxes>;  // z_mm, theta_deg, x_mm, T_mm (or their rates)

// Speed and acceleration limits of the stop-and-go program: speed_fraction of
// each axis' v_max, full a_max (Program, Robot::axes).
void ProgramLimits(const Scenario& s, AxisArray* v_max, AxisArray* a_max);

// Duration (s) of a rest-to-rest move from `from` to `to`: every axis a
// trapezoid, all starting together, the longest one ends the move.
double MoveDuration(const AxisArray& from, const AxisArray& to, const AxisArray& v_max, const AxisArray& a_max);

struct Segment {
  double t0_s = 0.0;        // move start, s from program start
  double move_s = 0.0;      // move duration (max over axes)
  double dwell_s = 0.0;     // hold after the move
  std::array<Trapezoid, kNumAxes> axes;
  int station = 0;
  bool relocating = false;  // tracker being moved: no measurement
  double payload_kg = 0.0;
  int arm_id = 0;
  int x_direction_before = -1;  // x direction held at the move's start
  double last_motion_end_s = -1e300;  // end of the last earlier move (-huge: none)
  double end_s() const noexcept { return t0_s + move_s + dwell_s; }
};

struct MotionSample {
  std::array<double, kNumAxes> pos{}, vel{}, acc{};  // mm or deg, per s, per s^2
  bool moving = false;             // inside a move (any axis commanded to move)
  double since_motion_s = 0.0;     // time since the last move ended (0 while moving)
  int station = 0;
  bool relocating = false;
  double payload_kg = 0.0;
  int arm_id = 0;
  int x_direction = -1;
};

class Timeline {
 public:
  // Builds the program: Program::poses when given, else the grid (Program,
  // Sweeps, per station the theta directions it sees).
  explicit Timeline(const Scenario& s);
  double duration_s() const noexcept { return segments_.empty() ? 0.0 : segments_.back().end_s(); }
  const std::vector<Segment>& segments() const noexcept { return segments_; }
  // t in s from program start; clamped to [0, duration]. `hint` speeds up
  // monotone queries (pass the same variable each call; starts at 0).
  MotionSample At(double t_s, std::size_t* hint = nullptr) const noexcept;

 private:
  void MoveTo(const std::array<double, kNumAxes>& target, const std::array<double, kNumAxes>& v,
              const std::array<double, kNumAxes>& a, double dwell_s);
  void BuildPoses(const Scenario& s, const AxisArray& v, const AxisArray& a);
  std::vector<Segment> segments_;
  std::array<double, kNumAxes> pose_{};
  int station_ = 0, arm_ = 0, x_dir_ = -1;
  double payload_ = 0.0;
  bool relocating_ = false;
};

}  // namespace libfit::sim

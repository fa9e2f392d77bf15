// The order of a plan's dwells: per station (one tracker set-up each), per
// load case (reversed at every second station, so a station change keeps the
// load on the fork), the sequence with the least travel time on the program's motion
// model (sim::MoveDuration: every axis a trapezoid, all starting together),
// approaching every dwell from the side the approach rule asks for, so
// backlash never differs between dwells. A dwell the previous one cannot
// reach from that side gets a via point (a stop with no dwell) the overtravel
// before it. Ordering: nearest neighbour and axis-sorted starts, each
// improved by 2-opt and or-opt on the asymmetric move-time matrix; the
// shortest wins.
#pragma once

#include <string>
#include <vector>

#include "libfit/plan/information.hpp"
#include "libfit/plan/request.hpp"
#include "libfit/sim/scenario.hpp"

namespace libfit::plan {

// The program opens with the tracker locking on at the retracted start (no measurement).
inline constexpr double kLockOnS = 1.0;

struct Route {
  std::vector<Pose> poses;        // the dwells in execution order
  // The program: the lock-on and load changes (measure false), via points (dwell 0), dwells.
  std::vector<sim::Stop> stops;
  std::vector<int> pose_of_stop;  // index into poses; -1 for any other stop
  double move_s = 0.0, dwell_s = 0.0, station_change_s = 0.0, pass_change_s = 0.0, lock_s = 0.0;
  int via_points = 0;
  double duration_s() const noexcept { return move_s + dwell_s + station_change_s + pass_change_s + lock_s; }
};

// poses: the dwells in any order (their station, pass and dwell_s are kept).
Route PlanRoute(const std::vector<Pose>& poses, const PlanRequest& r);

// The approach of stop k as written to the pose list: "x+" (x approached
// from below), "x+ z-", ... for a dwell, "via" for a via point, "wait" for a
// stop without measurement (lock-on, load change), "-" for a dwell without a rule.
std::string ApproachLabel(const Route& route, std::size_t k, const Approach& a);

}  // namespace libfit::plan

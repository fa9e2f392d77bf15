// Overlap tuner (paper Section 4.1, "optimal continuous motion"): for each
// junction, the longest overlap that keeps the path deviation inside the
// overlap window within the junction's tolerance. Bisection on the overlap
// (by length for LP/CP, by time for PTP), deviation measured by simulating
// the dual method. Configuration time (allocates).
#pragma once

#include <string>
#include <vector>

#include "libfit/interp/interpolator.hpp"

namespace libfit::interp {

struct TuneOptions {
  double default_tol_mm = 1.0;     // junctions whose segment has corner_tol_mm < 0
  double length_resolution_mm = 0.05;  // bisection stops at this bracket width (LP/CP)
  double time_resolution_s = 0.0;      // PTP: 0 = one sample
  bool IsValid(std::string* why) const;
};

struct JunctionTuning {
  int segment = 0;          // junction after this segment (0-based)
  double tol_mm = 0.0;
  double overlap_s = 0.0;   // resulting overlap time (samples * Ts)
  double overlap_mm = -1.0; // chosen overlap length (LP/CP), -1 for PTP
  double deviation_mm = 0.0;  // measured max deviation in the window
  int evaluations = 0;
};

struct TuneSummary {
  std::vector<JunctionTuning> junctions;
  double cycle_time_s = 0.0;   // of the tuned program (dual)
  int evaluations = 0;
};

// Max distance from the programmed geometry of segments k and k+1 (LP/CP only)
// while both move, for the program run with the dual method; -1 if it does not load.
double JunctionDeviation(const Program& program, int k, PlanError* error = nullptr);

// Tunes every junction in order and writes the overlaps into program.
bool TuneOverlaps(Program* program, const TuneOptions& options, TuneSummary* summary, PlanError* error);

}  // namespace libfit::interp

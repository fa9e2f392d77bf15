// The measurement noise floor, estimated from the data itself: how far a
// dwell group's mean height scatters about the true height of the reflector.
//
// Per group: the within-dwell scatter of the kept samples per tracker axis,
// divided by the effective number of samples n_eff = n (1 - rho) / (1 + rho)
// (rho: the lag-1 autocorrelation of the deviations, pooled per station and
// axis; correlated samples average less), and projected on the robot's
// vertical through the station's rotation:
//   sigma_v^2 = sum_a (R_s e_z)_a^2 s_a^2 / n_eff_a.
// The floor is the rms of sigma_v over the fit's active groups: the hold-out
// rms a perfect model reaches (to within its own estimation error). A group of
// one sample takes its station's pooled scatter.
#pragma once

#include <string>
#include <vector>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/problem.hpp"

namespace libfit::fit {

struct StationNoise {
  std::string label;
  int groups = 0;
  double floor_mm = 0.0;            // rms of the groups' vertical standard error
  double sample_scatter_mm = 0.0;   // rms per-sample scatter, vertical
  double lag1[3] = {0.0, 0.0, 0.0}; // pooled lag-1 autocorrelation per tracker axis
};

struct NoiseFloor {
  int groups = 0;
  double floor_mm = 0.0;      // NaN when no group has a scatter
  double floor_se_mm = 0.0;   // standard error of floor_mm
  std::vector<StationNoise> stations;  // observed stations of the fit
  std::string method;         // one line: how it was estimated
};

NoiseFloor EstimateNoiseFloor(const FitProblem& problem, const FitResult& fit);

}  // namespace libfit::fit

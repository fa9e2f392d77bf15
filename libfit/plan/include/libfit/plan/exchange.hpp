// Optimal design by exchange over a candidate grid: choose n dwells (each
// candidate at most max_visits times) minimising the criterion
//   I: tr(W C)       = mean over the envelope of var dz (mm^2), W = EnvelopeMoment
//   D: -log det(M / M_nuisance)  (the coefficients' information with the
//                                  station poses, r0 and e profiled out)
// with C the coefficient block of M^-1. Each exchange replaces one design
// dwell by one candidate (a rank-6 update of M: the change of the criterion
// by the Woodbury identity, 6 x 6 systems); it is accepted only if the
// criterion, recomputed from the updated M, decreases. Fedorov: every
// candidate is tried for every design dwell; coordinate exchange: the
// candidates that differ from it in one coordinate. M carries a small ridge
// (1e-6 of a typical dwell's information per scaled parameter) so singular
// starts can be improved; Predict() judges the result without it.
#pragma once

#include <Eigen/Core>

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "libfit/plan/information.hpp"
#include "libfit/plan/request.hpp"

namespace libfit::plan {

// Candidate dwells: every (pass, station, T, theta, z, x) of the grid whose
// direction the station sees. The commanded theta is the direction's value
// within the robot's range (and the approach overtravel) nearest the
// station's sector centre (e.g. 270, not -90, for a station behind the robot).
struct Candidates {
  std::vector<Pose> poses;
  std::vector<std::array<int, 6>> coords;  // level indices: pass, station, T, theta, z, x
  std::array<int, 6> levels{};             // number of levels per coordinate
  std::vector<int> index;                  // dense coordinate -> candidate (-1: not seen)
  int Find(const std::array<int, 6>& c) const noexcept;
  // Candidates differing from candidate i in exactly one coordinate.
  std::vector<int> Neighbours(int i) const;
};
Candidates MakeCandidates(const PlanRequest& r, const GridSpec& g);

struct ExchangeOptions {
  Criterion criterion = Criterion::kI;
  ExchangeMode mode = ExchangeMode::kAuto;
  int restarts = 3;
  int max_visits = 1;
  int max_sweeps = 40;
  std::uint64_t seed = 1;
};

struct ExchangeResult {
  std::vector<int> design;             // candidate indices
  double criterion = std::numeric_limits<double>::quiet_NaN();          // of the best restart (with the ridge)
  double start_criterion = std::numeric_limits<double>::quiet_NaN();    // of that restart's random start
  std::vector<double> history;         // criterion after each accepted exchange of that restart
  int exchanges = 0, sweeps = 0;       // summed over restarts
  ExchangeMode mode = ExchangeMode::kAuto;  // the one used
};

// n dwells (n <= candidates x max_visits). start (may be null): the first
// restart begins there instead of at random.
ExchangeResult Exchange(const InformationModel& im, const Candidates& c, const Eigen::MatrixXd& W, int n,
                        const ExchangeOptions& o, const std::vector<int>* start = nullptr);

// The criterion of a design computed from scratch (with the same ridge).
double DesignCriterion(const InformationModel& im, const Candidates& c, const Eigen::MatrixXd& W,
                       const std::vector<int>& design, Criterion criterion);

}  // namespace libfit::plan

// What `deflect check` measures, and what the fit predicts it will measure.
//
// A check refits each station's registration with the compensation's model
// fixed and takes the vertical residual (mm) of the active dwell groups: the
// pose absorbs what a rigid motion of the tracker can, including part of an
// uncompensated nuisance effect. The prediction runs the same check on the
// calibration log with the exported model and adds the fit's optimism (the
// fitted model's hold-out mean square minus its in-sample one), so it states
// the error a fresh log of the same program shows, with the sampling
// uncertainty of the calibration log.
#pragma once

#include <vector>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/problem.hpp"

namespace libfit::fit {

struct CheckResult {
  FitResult registration;           // model fixed, poses fitted
  std::vector<double> vertical_mm;  // per FitProblem group, NaN where not active
  int groups = 0;
  double rms_mm = 0.0;
  double rms_se_mm = 0.0;           // sweeps as units (ratio estimator); NaN below 3 sweeps
};

// model: the compensation's (compensable blocks only, as the file holds it).
// Throws std::invalid_argument when the problem lacks a channel the model reads.
CheckResult CheckModel(const FitProblem& problem, const model::Model& model);

struct CheckPrediction {
  double rms_mm = 0.0;        // predicted `deflect check` rms on a fresh log of the program
  double se_mm = 0.0;         // its standard error (calibration log's sampling)
  double in_sample_rms_mm = 0.0;  // the check on the calibration log itself
  double optimism_mm = 0.0;   // sqrt of the hold-out minus in-sample mean square (>= 0)
};

// exported: the compensation's model; fitted: the fit it came from (nuisance
// terms included) with that fit's per-group hold-out vertical error.
CheckPrediction PredictCheck(const FitProblem& problem, const model::Model& exported, const FitResult& fitted,
                             const std::vector<double>& fitted_holdout_vertical_mm);

}  // namespace libfit::fit

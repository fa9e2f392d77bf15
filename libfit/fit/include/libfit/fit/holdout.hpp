// Cross-validation over dwell groups. A fold is a set of sweeps (runs of
// groups at one station, theta, z and T), a pass (the k-th visit of every
// pose), a station, a theta direction, a session or a block of consecutive
// groups in time: never single samples, whose neighbours are correlated.
// Every fold's refit is one Gauss-Newton step of the fit linearised at the
// full solution (linearized.hpp); a held-out station with no training data
// gets its registration fitted on its held-out groups with the model fixed,
// as `deflect check` does on a fresh log. The figure is the vertical error
// on held-out groups, mm.
#pragma once

#include <string>
#include <vector>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/linearized.hpp"

namespace libfit::fit {

enum class FoldKind : int { kAuto = 0, kPass = 1, kStation = 2, kTheta = 3, kSession = 4, kTimeBlock = 5, kSweep = 6, kGroup = 7 };
const char* ToString(FoldKind k) noexcept;
bool FoldKindFromString(const std::string& s, FoldKind* k) noexcept;

struct HoldoutOptions {
  // kAuto: sweeps dealt round-robin into `folds` folds (every fold spans the
  // program); when a fold without its sweeps cannot identify the model (e.g.
  // only as many z levels as the model's z nodes), groups dealt round-robin
  // (kGroup) instead.
  FoldKind kind = FoldKind::kAuto;
  int folds = 10;            // kSweep / kGroup / kAuto: number of folds (fewer when there are fewer units)
  int time_blocks = 5;
  bool progress = false;
  bool IsValid(std::string* error) const;
};

struct HoldoutResult {
  FoldKind kind = FoldKind::kAuto;  // resolved kind
  int folds = 0;
  int groups = 0;                   // held-out groups with a prediction
  double rms_mm = 0.0, max_abs_mm = 0.0;
  std::vector<double> fold_rms_mm;
  std::vector<double> vertical_mm;  // per group, NaN if never predicted
  int failed_folds = 0;             // refits that did not converge
  int unidentifiable_folds = 0;     // training data could not identify the model (rank-deficient)
  std::vector<std::string> notes;   // why, per such fold (first few)
  // Standard error of rms_mm (mm) from the spread of the sweeps' mean squares
  // (ratio estimator, sweeps as the independent units); NaN below 3 sweeps.
  double rms_se_mm = 0.0;
};

// Fold index per group (-1: in no fold), and the resolved kind.
std::vector<int> MakeFolds(const FitProblem& problem, const HoldoutOptions& options, FoldKind* resolved);

// full: the fit of spec on all groups (the linearisation point). spec is
// full.model's structure (kept for the callers' symmetry with Fit).
HoldoutResult CrossValidate(const FitProblem& problem, const model::Model& spec, const FitOptions& options,
                            const FitResult& full, const HoldoutOptions& holdout);

// The same on a given linearisation with optional extra columns (terms being
// screened, coefficients starting at 0; rows of NaN leave their group out of
// the fit and the score). fold: per FitProblem group (-1: in no fold).
// not_exported (may be null): model coefficients (indices into the model's
// coefficients) fitted in every fold but left out of the prediction, so the
// figure is what the exported compensation leaves (a nuisance fitted, not
// compensated).
HoldoutResult LinearCrossValidate(const FitProblem& problem, const Linearization& lin, const std::vector<int>& fold,
                                  FoldKind kind, const Eigen::MatrixXd* extra = nullptr,
                                  const std::vector<int>* not_exported = nullptr);

// Mean-square difference of two hold-outs' vertical errors over the groups
// both predict, a - b (mm^2), and its standard error with sweeps as units.
struct HoldoutDifference {
  int groups = 0;
  double ms_a_mm2 = 0.0, ms_b_mm2 = 0.0;
  double diff_mm2 = 0.0, se_mm2 = 0.0;  // se NaN below 3 sweeps
};
HoldoutDifference CompareHoldouts(const FitProblem& problem, const std::vector<double>& a_mm,
                                  const std::vector<double>& b_mm);

// rms of the finite entries of a per-group vertical error (mm) and its
// standard error with the sweeps as units (NaN below 3 sweeps).
struct SweepRms {
  int groups = 0;
  double rms_mm = 0.0, se_mm = 0.0;
};
SweepRms SweepRmsOf(const FitProblem& problem, const std::vector<double>& vertical_mm);

}  // namespace libfit::fit

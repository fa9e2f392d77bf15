// Leave-one-group-out cross-validation. A fold is a station, a theta
// direction, a pass (the k-th visit of every pose), a session or a block of
// consecutive dwell groups in time: never single samples, whose neighbours are
// correlated. Each fold refits from the full fit (warm start, no covariance);
// a held-out station with no training data gets its registration fitted with
// the model fixed (as `deflect check` does on a fresh log). The figure is the
// vertical error on held-out groups, mm.
#pragma once

#include <string>
#include <vector>

#include "libfit/fit/fit.hpp"

namespace libfit::fit {

enum class FoldKind : int { kAuto = 0, kPass = 1, kStation = 2, kTheta = 3, kSession = 4, kTimeBlock = 5 };
const char* ToString(FoldKind k) noexcept;
bool FoldKindFromString(const std::string& s, FoldKind* k) noexcept;

struct HoldoutOptions {
  // kAuto: passes if poses are revisited (>= 2 passes), else stations if
  // >= 2, else time blocks.
  FoldKind kind = FoldKind::kAuto;
  int time_blocks = 5;
  int max_iterations = 50;   // per fold refit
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
  int unidentifiable_folds = 0;     // training data could not identify the model (CheckIdentifiable)
  std::vector<std::string> notes;   // why, per such fold (first few)
};

// Fold index per group (-1: in no fold), and the resolved kind.
std::vector<int> MakeFolds(const FitProblem& problem, const HoldoutOptions& options, FoldKind* resolved);

// full: the fit of spec on all groups (its values start every fold).
HoldoutResult CrossValidate(const FitProblem& problem, const model::Model& spec, const FitOptions& options,
                            const FitResult& full, const HoldoutOptions& holdout);

}  // namespace libfit::fit

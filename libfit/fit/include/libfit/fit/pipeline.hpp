// The fit as `deflect fit` runs it, and the unit the diagnosis
// builds on: check a model against the data, fit it, cross-validate it.
//
//   ModelFit m = FitModel(problem, spec, "name", options);   // one model
//   spec2 = m.spec; spec2.AddBlock(candidate);                // add an effect
//   ModelFit m2 = FitModel(problem, spec2, "name+effect", options, &m.fit);  // warm refit
//   m2.holdout.rms_mm vs m.holdout.rms_mm                    // per-group: m2.holdout.vertical_mm
#pragma once

#include <string>
#include <vector>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/fit/report.hpp"

namespace libfit::fit {

struct PipelineOptions {
  FitOptions fit;
  HoldoutOptions holdout;
  bool auto_model = false;  // --model auto: general candidates chosen by hold-out rms
  bool IsValid(std::string* error) const;
};

// CheckIdentifiable (notes kept), Fit (warm start optional), CrossValidate.
// The hold-out is skipped (rms NaN) when the fit is not usable.
ModelFit FitModel(const FitProblem& problem, const model::Model& spec, const std::string& name,
                  const PipelineOptions& options, const FitResult* warm_start = nullptr);

struct PipelineResult {
  ModelFit baseline;                // the paper's model
  ModelFit final_fit;               // the base model to diagnose and export
  // Base model selection (--model auto, or 5 or more theta directions):
  // every candidate with its hold-out, the folds used and the choice.
  std::vector<ModelFit> candidates;
  std::string selection_folds;      // "theta" (a direction held out) or the default folds
  double between_directions_rms_mm = 0.0;  // theta folds: the chosen model's hold-out at unmeasured directions
};

// The paper's model (baseline), then the base model: with exactly 4 theta
// directions the paper's; with 5 or more a periodic theta basis chosen by a
// leave-one-direction-out hold-out and the one-standard-error rule (the
// fewest functions within the best hold-out rms plus its standard error);
// --model auto also tries richer x and z bases (identify.hpp). Fewer than 4
// directions or 3 z levels: io::InputError saying what to measure.
PipelineResult RunFit(const FitProblem& problem, const PipelineOptions& options);

}  // namespace libfit::fit

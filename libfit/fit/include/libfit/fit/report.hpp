// The fit report (REPORT.json, docs/formats.md, format "deflect-report/1")
// and its readable text form.
#pragma once

#include <nlohmann/json.hpp>

#include <limits>
#include <string>
#include <vector>

#include "libfit/fit/check.hpp"
#include "libfit/fit/fit.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/noise.hpp"
#include "libfit/fit/problem.hpp"

namespace libfit::fit {

// One fitted model with its hold-out figures.
struct ModelFit {
  std::string name;                 // "paper", a candidate name, "final"
  model::Model spec;                // after CheckIdentifiable
  std::vector<std::string> notes;   // identifiability reductions / refusals
  FitResult fit;
  HoldoutResult holdout;
};

struct ReportInput {
  const FitProblem* problem = nullptr;
  ModelFit baseline;                           // the paper model (contract: "baseline")
  ModelFit final_fit;                          // what is exported
  std::vector<ModelFit> candidates;            // base model candidates (--model auto, >= 5 directions; may be empty)
  std::string selection_folds;                 // their hold-out folds
  std::string selected;                        // the candidate chosen (before the diagnosis); empty: final_fit's name
  double between_directions_rms_mm = 0.0;      // theta folds: the chosen model's hold-out at unmeasured directions
  nlohmann::json effects = nlohmann::json::array();  // filled by the diagnosis; [] without it
  nlohmann::json diagnosis = nlohmann::json();       // diagnosis details (free form), null without it
  nlohmann::json inputs = nlohmann::json::array();   // per log: path, sha256, rows, ...
  nlohmann::json clock = nlohmann::json();           // merge summary (clock offset) when merged
  nlohmann::json options = nlohmann::json::object(); // options used
  const NoiseFloor* noise = nullptr;                 // REPORT.json "noise" (may be null)
  nlohmann::json verdict = nlohmann::json();         // REPORT.json "verdict" (diag/verdict.hpp), null without it
  // Hold-out of the exported compensation (nuisance terms not applied); null:
  // final_fit.holdout (no nuisance terms).
  const HoldoutResult* exported_holdout = nullptr;
  // The predicted `deflect check` on a fresh log (check.hpp); null: the
  // exported hold-out stands in.
  const CheckPrediction* predicted_check = nullptr;
};

// Figures of a residual (mm) over its finite values; NaN when there are none.
struct ResidualStats {
  int n = 0;
  double rms_mm = std::numeric_limits<double>::quiet_NaN();
  double max_abs_mm = std::numeric_limits<double>::quiet_NaN();
  double mean_mm = std::numeric_limits<double>::quiet_NaN();
  double p95_abs_mm = std::numeric_limits<double>::quiet_NaN();  // 95th percentile of |value|
};
ResidualStats ComputeResidualStats(const std::vector<double>& values_mm);
// REPORT.json form: {"n", "rms_mm", "max_abs_mm", "mean_mm", "p95_abs_mm"};
// with n = 0 only n, rms_mm and max_abs_mm (null).
nlohmann::json StatsToJson(const ResidualStats& stats);

// The whole report. The contract's keys (docs/formats.md) always present.
nlohmann::json BuildReport(const ReportInput& in);

// Readable text report (stdout of `deflect fit`).
std::string FormatTextReport(const nlohmann::json& report);

// Per active group: the vertical residual the exported compensation leaves
// (the fit's, with the nuisance blocks' sag not compensated), mm.
std::vector<double> ExportedResidual(const FitProblem& problem, const FitResult& fit);

nlohmann::json NoiseToJson(const NoiseFloor& noise);

// Summary/estimates/correlation/observability of one fit as JSON.
nlohmann::json FitToJson(const FitProblem& problem, const FitResult& fit, bool with_groups = false);

}  // namespace libfit::fit

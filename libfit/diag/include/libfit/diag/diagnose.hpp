// Closed-loop residual diagnosis (issue 5): after the baseline fit, find in
// the residual the effect the model lacks, add it, refit, repeat.
//
//   DiagnosisResult d = Diagnose(problem, baseline, DiagnosisOptions{});
//   d.final_fit   the model to export (nuisance blocks inside, compensable = false)
//   d.effects_json / d.diagnosis_json   ReportInput::effects / ::diagnosis
//
// Each round: (1) residual profiles against every channel; (2) a cheap linear
// screen of every candidate (candidates.hpp): the in-sample vertical residual
// regressed on the candidate's design columns after projecting out what the
// fit already absorbs (per station offset and tilt, the current model's
// blocks), an F-test with dwell groups as the units; (3) the best screened
// candidates get a full warm-started refit with hold-out (fit::FitModel);
// (4) the one with the lowest hold-out rms is added when it beats the current
// model significantly: one-sided paired t-test on the held-out groups'
// squared errors (p < accept_p_max), a relative hold-out improvement of at
// least min_relative_improvement and an explained hold-out rms of at least
// min_explained_rms_mm. Otherwise the diagnosis stops.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libfit/diag/candidates.hpp"
#include "libfit/diag/profile.hpp"
#include "libfit/fit/pipeline.hpp"

namespace libfit::diag {

struct DiagnosisOptions {
  fit::PipelineOptions pipeline;     // fit and hold-out options (those of the baseline)
  CandidateOptions candidates;
  ProfileOptions profile;
  int max_effects = 4;               // rounds
  int refits_per_round = 3;          // screened candidates that get the full hold-out refit
  double screen_p_max = 1e-4;        // screening F-test p-value below which a candidate is refit
  double accept_p_max = 0.01;        // paired test on held-out groups
  double min_relative_improvement = 0.03;  // (before - after) / before of the hold-out rms
  // Practical significance: the hold-out rms the effect explains,
  // sqrt(before^2 - after^2), must reach this. Logs carry real micrometre
  // effects no compensation needs (e.g. the fork still ringing a little at the
  // start of a dwell, which depends on the direction of the last move).
  double min_explained_rms_mm = 0.01;
  bool progress = false;             // rounds on stderr (terminal only)
  bool IsValid(std::string* error) const;
};

// Linear screening of one candidate against the current residual.
struct ScreenResult {
  int candidate = -1;            // index into the candidate list
  int added_rank = 0;            // new directions beyond what the fit absorbs (0: nothing new)
  int groups = 0;
  double rss_before_mm2 = 0.0, rss_after_mm2 = 0.0;
  double f_stat = 0.0, p_value = 1.0;
  double bic_gain = 0.0;         // n ln(RSS0/RSS1) - rank ln n (ranking)
};

// Screens every candidate against the in-sample vertical residual of `current`.
std::vector<ScreenResult> Screen(const fit::FitProblem& problem, const fit::ModelFit& current,
                                 const std::vector<Candidate>& candidates);

// One-sided paired t-test that `after` has smaller squared held-out errors
// than `before` (per group; groups finite in both). Returns p; *n_out: groups.
double PairedImprovementP(const std::vector<double>& before_mm, const std::vector<double>& after_mm, int* n_out = nullptr);

struct EffectResult {
  Candidate candidate;
  double holdout_rms_before_mm = 0.0, holdout_rms_after_mm = 0.0;
  double paired_p_value = 1.0;
  int paired_groups = 0;
  ScreenResult screen;
  ResidualProfile profile;       // residual before the effect, against its first channel
};

struct DiagnosisResult {
  fit::ModelFit final_fit;       // baseline + added effects (covariance computed); the baseline when none
  std::vector<EffectResult> effects;
  nlohmann::json effects_json = nlohmann::json::array();  // contract section 4 "effects"
  nlohmann::json diagnosis_json;                          // profiles, rounds, errors side by side, advice
};

// baseline: the paper model as fit::FitModel returned it (usable, with hold-out).
// Throws std::invalid_argument on invalid options.
DiagnosisResult Diagnose(const fit::FitProblem& problem, const fit::ModelFit& baseline, const DiagnosisOptions& options);

// Readable text of the diagnosis (appended to the fit report on stdout):
// errors side by side, each effect with its residual profile and parameters,
// the rounds and the advice. Arguments: REPORT.json "diagnosis" and "effects".
std::string FormatDiagnosisText(const nlohmann::json& diagnosis, const nlohmann::json& effects);

}  // namespace libfit::diag

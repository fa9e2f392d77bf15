// Closed-loop residual diagnosis: after the baseline fit, find in the residual
// the effect the model lacks, add it, refit, repeat.
//
//   DiagnosisResult d = Diagnose(problem, baseline, DiagnosisOptions{});
//   d.final_fit        the fitted model (nuisance blocks inside, compensable = false)
//   d.effects_json     REPORT.json "effects"; d.diagnosis_json: "diagnosis"
//
// Each round works on the current fit linearised at its solution
// (fit/linearized.hpp), so every candidate costs a few small solves:
//  1. screen: every candidate's design columns (3-D, whitened, all fit
//     parameters projected out) against the residual, an F statistic that
//     ranks them;
//  2. hold-out: the best screened candidates get the linearised hold-out
//     (the baseline's folds), exact for the coefficients;
//  3. accept: the candidate must explain at least min_explained_floor noise
//     floors of hold-out rms (sqrt(before^2 - after^2)) and min_explained_rms_mm,
//     lower the hold-out rms by min_relative_improvement, and its hold-out
//     mean-square gain must be min_z standard errors (sweeps as units), or it
//     must explain dominant_explained_floors noise floors and lower the
//     hold-out rms by dominant_relative_improvement (or majority_explained_floors
//     and majority_relative_improvement). Among
//     the accepted candidates whose hold-out rms is within the best's plus its
//     standard error, the compensable one, then the one with fewer channels
//     the model does not use yet (a new shape of a cause already found before
//     a new cause), then the main effect, then the one with fewer
//     coefficients is taken (one-standard-error rule).
//  4. the chosen candidate is refitted by the nonlinear solver.
// These thresholds are calibrated by simulation, not assumed from a p-value:
// docs/validation.md gives the false-discovery rate on clean logs and the
// power on effect logs of two independent generators.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libfit/diag/candidates.hpp"
#include "libfit/diag/profile.hpp"
#include "libfit/fit/noise.hpp"
#include "libfit/fit/pipeline.hpp"

namespace libfit::diag {

struct DiagnosisOptions {
  fit::PipelineOptions pipeline;     // fit and hold-out options (those of the baseline)
  CandidateOptions candidates;
  ProfileOptions profile;
  int max_effects = 4;               // rounds; a round that upgrades an effect adds one more
  int holdouts_per_round = 12;       // screened candidates that get the linearised hold-out
  double screen_p_max = 1e-3;        // screen F-test p-value below which a candidate gets a hold-out
  double min_explained_floor = 1.0;  // explained hold-out rms, in noise floors
  double min_explained_rms_mm = 0.002;
  double min_relative_improvement = 0.05;  // (before - after) / before of the hold-out rms
  double min_z = 3.0;                // hold-out mean-square gain / its standard error
  // Dominant structure: a candidate that explains at least this many noise
  // floors of hold-out rms and lowers it by dominant_relative_improvement is
  // accepted without min_z. With two strong effects each single candidate's
  // gain is uneven over the sweeps and its z stays low although the residual
  // is many floors above the noise (a clean log cannot get here: its
  // residual is about one floor). 0: off.
  double dominant_explained_floors = 10.0;
  double dominant_relative_improvement = 0.25;
  // The same for a candidate that removes most of what is left: at least
  // this many floors and the hold-out rms lowered by this share (0.5: rms
  // halved). An effect present in a few sweeps only (a second fork used in
  // some of them) has a gain that is large where it is and zero elsewhere,
  // so its z stays low. 0: off.
  double majority_explained_floors = 5.0;
  double majority_relative_improvement = 0.5;
  // More down-weighted groups than this share means the robust loss is
  // absorbing misfit: candidates are then screened at full weight.
  double max_downweighted_fraction = 0.05;
  // A rival of an added effect (DiagnosisResult::rivals): a candidate of
  // the same round with another cause (its first channel; a lag of the same
  // sensor is the same cause; not t_s or station, which the selection ranks
  // below a compensable cause and which do not recur in operation),
  // accepted too, that the hold-out does not reject against the one added:
  // its mean-square hold-out above the added one's by fewer than
  // rival_max_z standard errors, and its extra hold-out error,
  // sqrt(rms_rival^2 - rms_added^2), at most rival_max_extra_floors noise
  // floors (below the measurement's own scatter). The log cannot tell the
  // two apart; where they say the robot sags differently the compensation
  // is not determined (VerdictOptions::coverage_limit_mm). rival_max_z 0: off.
  double rival_max_z = 3.0;
  double rival_max_extra_floors = 1.0;
  int max_rivals_per_effect = 3;     // the strongest (lowest z), each refitted: they cost a fit each
  // An upgrade: a candidate whose columns contain an added effect's (the same
  // function of the same channel to a higher order, which the one-standard-
  // error rule passed over while larger effects remained) is held out on its
  // directions outside the fit and, accepted, takes the effect's place.
  bool upgrades = true;
  bool progress = false;             // rounds on stderr (terminal only)
  bool IsValid(std::string* error) const;
};

// Linear screening of one candidate against the current residual.
struct ScreenResult {
  int candidate = -1;            // index into the candidate list
  int added_rank = 0;            // new directions beyond what the fit absorbs (0: nothing new)
  int rows = 0;                  // residual rows (3 per group)
  double rss_before = 0.0, rss_after = 0.0;  // whitened
  double f_stat = 0.0, p_value = 1.0;
  double bic_gain = 0.0;         // rows ln(RSS0/RSS1) - rank ln rows (ranking)
};

// Hold-out of the current model with one candidate added (linearised).
struct CandidateHoldout {
  int candidate = -1;
  double holdout_rms_mm = 0.0, holdout_rms_se_mm = 0.0;
  double explained_rms_mm = 0.0;      // sqrt(before^2 - after^2), 0 when worse
  double relative_improvement = 0.0;
  double z = 0.0;                     // mean-square gain / its standard error
  bool accepted = false;              // passes the thresholds
  std::vector<double> vertical_mm;    // per group
};

struct EffectResult {
  Candidate candidate;
  double holdout_rms_before_mm = 0.0, holdout_rms_after_mm = 0.0;
  CandidateHoldout selection;
  ScreenResult screen;
  ResidualProfile profile;       // residual before the effect, against its first channel
  std::string replaces = {};     // an upgrade: the added effect it took the place of (its columns contain them)
};

// The final model with one added effect replaced by one of its rivals
// (DiagnosisOptions::rival_max_z), refitted: what the log says the robot
// does had the diagnosis chosen the rival.
struct RivalFit {
  std::string effect;            // the added effect's name
  Candidate candidate;           // the rival
  double holdout_rms_mm = 0.0, chosen_holdout_rms_mm = 0.0;  // linearised hold-out in the round (mm)
  double z = 0.0;                // (rival - chosen) mean-square hold-out / its standard error
  double extra_rms_mm = 0.0;     // sqrt(max(0, rival^2 - chosen^2)) of the hold-out rms (mm)
  fit::ModelFit fit;             // usable: summary.usable
};

struct DiagnosisResult {
  fit::ModelFit final_fit;       // baseline + added effects (covariance computed); the baseline when none
  std::vector<EffectResult> effects;
  std::vector<RivalFit> rivals;  // at most max_rivals_per_effect per effect, strongest first
  fit::NoiseFloor noise;         // of the baseline fit
  nlohmann::json effects_json = nlohmann::json::array();  // REPORT.json "effects"
  nlohmann::json diagnosis_json;                          // profiles, rounds, advice
};

// Screens candidates against the linearised current fit (unused[k] == 0: skipped).
std::vector<ScreenResult> Screen(const fit::FitProblem& problem, const fit::FitResult& current,
                                 const fit::Linearization& lin, const std::vector<Candidate>& candidates,
                                 const std::vector<char>& used);

// baseline: the paper model as fit::FitModel returned it (usable, with hold-out).
// Throws std::invalid_argument on invalid options.
DiagnosisResult Diagnose(const fit::FitProblem& problem, const fit::ModelFit& baseline, const DiagnosisOptions& options);

// Readable text of the diagnosis (appended to the fit report on stdout).
// Arguments: REPORT.json "diagnosis" and "effects".
std::string FormatDiagnosisText(const nlohmann::json& diagnosis, const nlohmann::json& effects);

}  // namespace libfit::diag

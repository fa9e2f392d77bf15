// The fit's verdict: is what the model leaves at the measurement noise?
//
//   explained    the hold-out rms of the fitted model (its compensable terms
//                and the nuisance terms it names) is within `explained_factor`
//                of the noise floor estimated from the same data
//                (fit/noise.hpp);
//   unexplained  structure remains that no term of the model holds: "X mm
//                held out, Y times the noise floor", with the channels the
//                remaining residual depends on most.
// Separately, what the exported compensation leaves on the robot: the same
// hold-out with the nuisance terms left uncompensated (what `deflect check`
// measures on a fresh log), and the share of groups the robust loss
// down-weights (beyond a few percent it is absorbing misfit, not outliers).
// The factor is calibrated on clean logs of two independent generators
// (docs/validation.md).
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libfit/diag/diagnose.hpp"
#include "libfit/diag/profile.hpp"
#include "libfit/fit/noise.hpp"
#include "libfit/fit/report.hpp"

namespace libfit::diag {

struct VerdictOptions {
  double explained_factor = 2.0;            // explained when hold-out rms <= factor * noise floor (and the
                                            // exported one, when a nuisance effect recurs in operation)
  double max_downweighted_fraction = 0.05;  // beyond: the verdict says the robust loss absorbs misfit
  int max_correlates = 3;
  double correlate_p_max = 1e-3;            // a channel the residual depends on (binned ANOVA, groups as units)
  int coverage_levels = 9;                  // z and x levels of the coverage grid
  double coverage_limit_mm = 0.05;          // determined when the largest 1-sigma of dz is at most this (mm)
  // Not determined either when a measured direction was measured only up to
  // x_max / this while the file is exported up to x_max (x of the whole
  // log): there the compensation is the (x/xm)^2 shape's extrapolation,
  // which multiplies any misfit at the last measured x by this squared and
  // more, whatever the covariance says (blind warm-up drift 4715: 0.11 mm
  // with dz sigma 0.046 mm, direction measured to x 1100 of 3697 mm).
  double max_x_extrapolation = 2.0;
  ProfileOptions profile;
  bool IsValid(std::string* error) const;
};

struct Correlate {
  std::string channel;
  double variance_explained = 0.0;  // share of the hold-out residual's variance the channel's bins explain
  double p_value = 1.0;
};

// How well the exported compensation is determined over its envelope: the
// standard deviation of dz (fit covariance, compensable terms) on a grid of
// z and x levels over their measured ranges at every measured theta
// direction, other channels at their mean, with the gauge (a constant and a
// plane in base-frame X, Y, which no tracker registered per station can see)
// projected out. A pose the program could not reach (a direction seen only at
// short x) is extrapolated: the hold-out on measured dwells cannot see it,
// this can.
struct Coverage {
  bool computed = false;                  // false without a coefficient covariance
  double max_dz_sigma_mm = 0.0;           // largest 1-sigma of dz on the grid
  double z_mm = 0.0, x_mm = 0.0, theta_deg = 0.0;  // where
  std::string channel;                    // and the model channel at the end of its range there ("": all at their mean)
  double channel_value = 0.0;
  double median_dz_sigma_mm = 0.0;
  // Part of the largest sigma from directions the fit cannot identify
  // (rank-deficient: FitResult::coefficient_null_directions); inf when no
  // data constrain one. Included in max_dz_sigma_mm.
  double max_null_dz_mm = 0.0;
  double limit_mm = 0.0;                  // determined when max_dz_sigma_mm <= limit_mm
  // The measured direction with the shortest reach in x: envelope x max /
  // that direction's largest measured x (1: every direction measured to
  // the end). Determined needs it <= VerdictOptions::max_x_extrapolation.
  double x_extrapolation = 1.0;
  double x_extrapolation_theta_deg = 0.0, x_measured_max_mm = 0.0, x_envelope_max_mm = 0.0;
  double x_extrapolation_limit = 0.0;
  // A level of a categorical channel the exported model gives its own shape
  // (an indicator factor outside a scaling block: a fork's, an arm's, a
  // payload's levels(c)*(x/xm)^k) measured at fewer directions than the log
  // has: its compensation there assumes the shape holds at every direction,
  // which no hold-out or covariance of this log can check. Empty channel:
  // every such level was measured at every direction. Determined needs it
  // empty.
  std::string level_channel;
  double level_value = 0.0;
  std::vector<double> level_measured_theta_deg, level_missing_theta_deg;
  // A rival explanation (diag::RivalFit) whose dz (every term, nuisances
  // too: what it says the robot does) differs from this model's by more
  // than limit_mm somewhere on the grid, with every channel of either model
  // but t_s and station moved to the ends of its range (gauge removed): the
  // log fits both, and the compensation is wrong by that much there if the
  // rival is right. Empty effect: none. Determined needs it empty.
  struct Rival {
    std::string effect, rival;
    std::vector<std::string> channels;  // the rival's
    double holdout_rms_mm = 0.0, chosen_holdout_rms_mm = 0.0, z = 0.0;
    double max_diff_mm = 0.0;           // largest |dz this - dz rival| on the grid, gauge removed (mm)
    double z_mm = 0.0, x_mm = 0.0, theta_deg = 0.0;  // where
    std::string channel;                // the channel at an end of its range there ("": all at their mean)
    double channel_value = 0.0;
  } rival;
  // The largest |exported dz| on the grid (mm; inf when a point does not
  // evaluate) and where, against the runtime's default cap
  // (runtime::CompensatorOptions::max_abs_dz_mm): beyond it a controller
  // applies the cap, not the model. Determined needs max_abs_dz_mm <= dz_cap_mm.
  double max_abs_dz_mm = 0.0, dz_cap_mm = 0.0;
  double max_abs_dz_z_mm = 0.0, max_abs_dz_x_mm = 0.0, max_abs_dz_theta_deg = 0.0;
  std::string max_abs_dz_channel;  // at an end of its range there ("": all at their mean)
  double max_abs_dz_channel_value = 0.0;
  bool determined = true;
};

struct Verdict {
  bool explained = false;
  double noise_floor_mm = 0.0, noise_floor_se_mm = 0.0;
  // The fitted model, nuisance terms included, over the groups the robust
  // loss keeps when it down-weights at most max_downweighted_fraction.
  double holdout_rms_mm = 0.0, holdout_rms_se_mm = 0.0;
  double ratio = 0.0;                                     // holdout / noise floor
  double factor = 0.0;
  // What the exported compensation leaves (nuisance terms not compensated).
  double exported_holdout_rms_mm = 0.0, exported_holdout_rms_se_mm = 0.0;
  // Nuisance effects that recur in operation (not time, not the station):
  // with any, `explained` also needs the exported hold-out within the factor.
  std::vector<std::string> uncompensated_effects;
  int groups = 0, downweighted_groups = 0;
  double downweighted_fraction = 0.0;
  int outliers_excluded = 0;  // down-weighted groups left out of holdout_rms_mm (when few)
  std::vector<Correlate> correlates;  // of the fitted model's hold-out residual, strongest first
  Coverage coverage;
  std::string message;                // one line
  std::string next_step;              // one line
  fit::HoldoutResult exported_holdout;  // per group, for the report and plots
};

// final_fit: the model to export (with its hold-out); advice: the nuisance
// effects' advice lines (may be empty); rivals: the diagnosis's refitted
// rivals (DiagnosisResult::rivals; unusable ones are skipped). Throws
// std::invalid_argument on invalid options.
Verdict MakeVerdict(const fit::FitProblem& problem, const fit::ModelFit& final_fit, const fit::NoiseFloor& noise,
                    const fit::FitOptions& fit_options, const std::vector<std::string>& advice,
                    const VerdictOptions& options, const std::vector<RivalFit>& rivals = {});

// REPORT.json "verdict".
nlohmann::json ToJson(const Verdict& v);

}  // namespace libfit::diag

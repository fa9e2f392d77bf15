#include "libfit/fit/check.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace libfit::fit {

CheckResult CheckModel(const FitProblem& problem, const model::Model& model) {
  for (const auto& v : model.variables())
    if (problem.FindChannel(v) < 0) throw std::invalid_argument("the compensation needs channel '" + v + "', which the log lacks");
  FitOptions fo;
  fo.fit_model = false;
  fo.compute_covariance = false;
  CheckResult c;
  c.registration = Fit(problem, model, fo);
  c.vertical_mm.assign(static_cast<std::size_t>(problem.num_groups()), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t g = 0; g < c.registration.residuals.size() && g < c.vertical_mm.size(); ++g)
    if (c.registration.residuals[g].active) c.vertical_mm[g] = c.registration.residuals[g].vertical_mm;
  const SweepRms s = SweepRmsOf(problem, c.vertical_mm);
  c.groups = s.groups;
  c.rms_mm = s.rms_mm;
  c.rms_se_mm = s.se_mm;
  return c;
}

CheckPrediction PredictCheck(const FitProblem& problem, const model::Model& exported, const FitResult& fitted,
                             const std::vector<double>& holdout_mm) {
  const CheckResult in = CheckModel(problem, exported);
  std::vector<double> fitted_mm(static_cast<std::size_t>(problem.num_groups()), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t g = 0; g < fitted.residuals.size() && g < fitted_mm.size(); ++g)
    if (fitted.residuals[g].active) fitted_mm[g] = fitted.residuals[g].vertical_mm;
  // Optimism of the fitted model: hold-out minus in-sample mean square over
  // the groups both have (the model's estimation error a fresh log sees).
  const HoldoutDifference opt = CompareHoldouts(problem, holdout_mm, fitted_mm);
  CheckPrediction p;
  p.in_sample_rms_mm = in.rms_mm;
  if (opt.groups == 0 || !std::isfinite(in.rms_mm)) {  // no hold-out: no prediction
    p.rms_mm = p.se_mm = p.optimism_mm = std::numeric_limits<double>::quiet_NaN();
    return p;
  }
  const double opt_ms = std::max(0.0, opt.diff_mm2);
  p.optimism_mm = std::sqrt(opt_ms);
  p.rms_mm = std::sqrt(in.rms_mm * in.rms_mm + opt_ms);
  // se of the predicted mean square with the sweeps as units, both parts
  // together (they come from the same sweeps): per group in^2 + ho^2 - fit^2
  // as the difference of a = sqrt(in^2 + ho^2) and b = fit.
  std::vector<double> a(fitted_mm.size(), std::numeric_limits<double>::quiet_NaN());
  for (std::size_t g = 0; g < a.size() && g < holdout_mm.size() && g < in.vertical_mm.size(); ++g)
    if (std::isfinite(in.vertical_mm[g]) && std::isfinite(holdout_mm[g]) && std::isfinite(fitted_mm[g]))
      a[g] = std::hypot(in.vertical_mm[g], holdout_mm[g]);
  const HoldoutDifference joint = CompareHoldouts(problem, a, fitted_mm);
  p.se_mm = p.rms_mm > 0 && std::isfinite(joint.se_mm2) ? joint.se_mm2 / (2.0 * p.rms_mm)
                                                        : std::numeric_limits<double>::quiet_NaN();
  return p;
}

}  // namespace libfit::fit

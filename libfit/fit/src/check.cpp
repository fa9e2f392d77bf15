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
  const double opt_ms = opt.groups > 0 ? std::max(0.0, opt.diff_mm2) : 0.0;
  CheckPrediction p;
  p.in_sample_rms_mm = in.rms_mm;
  p.optimism_mm = std::sqrt(opt_ms);
  const double ms = in.rms_mm * in.rms_mm + opt_ms;
  p.rms_mm = std::sqrt(ms);
  // se of the mean square: the in-sample check's and the optimism's (sweeps as units).
  const double se_in_ms = 2.0 * in.rms_mm * in.rms_se_mm;
  const double se_opt_ms = opt.groups > 0 && std::isfinite(opt.se_mm2) ? opt.se_mm2 : 0.0;
  p.se_mm = p.rms_mm > 0 ? std::sqrt(se_in_ms * se_in_ms + se_opt_ms * se_opt_ms) / (2.0 * p.rms_mm)
                         : std::numeric_limits<double>::quiet_NaN();
  return p;
}

}  // namespace libfit::fit

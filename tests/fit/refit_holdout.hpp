// The hold-out computed the slow way, as a second method for the tests: every
// fold refitted from the full solution by the nonlinear solver (Ceres), with
// the identifiability check per fold. The library's CrossValidate takes one
// Gauss-Newton step of the linearised fit instead (libfit/fit/holdout.hpp).
#pragma once

#include <cmath>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/identify.hpp"

namespace libfit::fit::test {

inline HoldoutResult RefitCrossValidate(const FitProblem& problem, const model::Model& spec, const FitOptions& options,
                                        const FitResult& full, const HoldoutOptions& holdout, int max_iterations = 50) {
  std::string why;
  if (!holdout.IsValid(&why)) throw std::invalid_argument("HoldoutOptions: " + why);
  HoldoutResult out;
  const std::vector<int> fold = MakeFolds(problem, holdout, &out.kind);
  const int G = problem.num_groups();
  int nf = 0;
  for (int f : fold) nf = std::max(nf, f + 1);
  out.vertical_mm.assign(static_cast<std::size_t>(G), std::numeric_limits<double>::quiet_NaN());
  FitOptions fo = options;
  fo.compute_covariance = false;
  fo.compute_observability = false;
  fo.progress = false;
  fo.max_iterations = max_iterations;
  if (full.summary.loss_scale > 0.0) fo.loss_scale = full.summary.loss_scale;  // same robust scale in every fold
  double ss = 0.0, mx = 0.0;
  int n = 0;
  for (int f = 0; f < nf; ++f) {
    std::vector<char> train(static_cast<std::size_t>(G), 0);
    int held = 0;
    for (int g = 0; g < G; ++g) {
      train[static_cast<std::size_t>(g)] = fold[static_cast<std::size_t>(g)] != f;
      held += fold[static_cast<std::size_t>(g)] == f;
    }
    if (held == 0 || held == G) continue;
    ++out.folds;
    // A fold whose training data cannot identify the model predicts nothing
    // trustworthy for the held-out groups: counted, not scored.
    const ModelCheck check = CheckIdentifiable(problem, spec, &train);
    if (check.changed) {
      ++out.unidentifiable_folds;
      if (out.notes.size() < 8) out.notes.push_back("fold " + std::to_string(f) + ": " + (check.notes.empty() ? std::string("model reduced") : check.notes.front()));
      continue;
    }
    FitResult fr = Fit(problem, spec, fo, &full, &train);
    if (!fr.summary.usable) {
      ++out.failed_folds;
      continue;
    }
    // Stations with no training group: registration only, model fixed.
    std::set<int> unposed;
    for (int g = 0; g < G; ++g)
      if (fold[static_cast<std::size_t>(g)] == f && !fr.poses[static_cast<std::size_t>(problem.groups[static_cast<std::size_t>(g)].station)].observed)
        unposed.insert(problem.groups[static_cast<std::size_t>(g)].station);
    std::vector<double> vert(static_cast<std::size_t>(G), std::numeric_limits<double>::quiet_NaN());
    for (int g = 0; g < G; ++g)
      if (fold[static_cast<std::size_t>(g)] == f && fr.residuals[static_cast<std::size_t>(g)].has_pose)
        vert[static_cast<std::size_t>(g)] = fr.residuals[static_cast<std::size_t>(g)].vertical_mm;
    if (!unposed.empty()) {
      FitOptions ro = fo;
      ro.fit_model = false;
      ro.fit_offsets = false;
      std::vector<char> reg(static_cast<std::size_t>(G), 0);
      for (int g = 0; g < G; ++g)
        reg[static_cast<std::size_t>(g)] =
            fold[static_cast<std::size_t>(g)] == f && unposed.count(problem.groups[static_cast<std::size_t>(g)].station);
      FitResult start = fr;
      for (int s : unposed) start.poses[static_cast<std::size_t>(s)].observed = false;
      FitResult rr = Fit(problem, fr.model, ro, &start, &reg);
      if (rr.summary.usable)
        for (int g = 0; g < G; ++g)
          if (reg[static_cast<std::size_t>(g)]) vert[static_cast<std::size_t>(g)] = rr.residuals[static_cast<std::size_t>(g)].vertical_mm;
    }
    double fss = 0.0;
    int fn = 0;
    for (int g = 0; g < G; ++g) {
      const double v = vert[static_cast<std::size_t>(g)];
      if (fold[static_cast<std::size_t>(g)] != f || !std::isfinite(v)) continue;
      out.vertical_mm[static_cast<std::size_t>(g)] = v;
      fss += v * v;
      ++fn;
      mx = std::max(mx, std::abs(v));
    }
    ss += fss;
    n += fn;
    out.fold_rms_mm.push_back(fn ? std::sqrt(fss / fn) : std::numeric_limits<double>::quiet_NaN());
  }
  out.groups = n;
  out.rms_mm = n ? std::sqrt(ss / n) : std::numeric_limits<double>::quiet_NaN();
  out.max_abs_mm = n ? mx : std::numeric_limits<double>::quiet_NaN();
  return out;
}

}  // namespace libfit::fit::test

#include "libfit/fit/holdout.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <set>

#include "libfit/fit/identify.hpp"
#include "libfit/io/progress.hpp"
#include "libfit/model/basis.hpp"

namespace libfit::fit {

const char* ToString(FoldKind k) noexcept {
  switch (k) {
    case FoldKind::kAuto: return "auto";
    case FoldKind::kPass: return "pass";
    case FoldKind::kStation: return "station";
    case FoldKind::kTheta: return "theta";
    case FoldKind::kSession: return "session";
    case FoldKind::kTimeBlock: return "time_block";
  }
  return "?";
}

bool FoldKindFromString(const std::string& s, FoldKind* k) noexcept {
  for (FoldKind c : {FoldKind::kAuto, FoldKind::kPass, FoldKind::kStation, FoldKind::kTheta, FoldKind::kSession,
                     FoldKind::kTimeBlock})
    if (s == ToString(c)) {
      *k = c;
      return true;
    }
  return false;
}

bool HoldoutOptions::IsValid(std::string* error) const {
  if (time_blocks < 2) {
    if (error) *error = "time_blocks must be >= 2";
    return false;
  }
  if (max_iterations < 1) {
    if (error) *error = "max_iterations must be >= 1";
    return false;
  }
  return true;
}

std::vector<int> MakeFolds(const FitProblem& problem, const HoldoutOptions& options, FoldKind* resolved) {
  const int G = problem.num_groups();
  FoldKind kind = options.kind;
  int max_pass = 0;
  for (const auto& g : problem.groups) max_pass = std::max(max_pass, g.pass);
  if (kind == FoldKind::kAuto) {
    if (max_pass >= 1) kind = FoldKind::kPass;
    else if (problem.stations.size() >= 2) kind = FoldKind::kStation;
    else kind = FoldKind::kTimeBlock;
  }
  std::vector<int> fold(static_cast<std::size_t>(G), -1);
  switch (kind) {
    case FoldKind::kPass:
      // Passes beyond the number of full passes merge into the last fold.
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = problem.groups[static_cast<std::size_t>(g)].pass;
      break;
    case FoldKind::kStation:
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = problem.groups[static_cast<std::size_t>(g)].station;
      break;
    case FoldKind::kSession:
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = problem.groups[static_cast<std::size_t>(g)].session;
      break;
    case FoldKind::kTheta: {
      std::map<long, int> ids;
      for (int g = 0; g < G; ++g) {
        long key = std::lround(model::WrapDeg(problem.groups[static_cast<std::size_t>(g)].theta_deg) / 0.05);
        if (key == std::lround(180.0 / 0.05)) key = std::lround(-180.0 / 0.05);
        auto it = ids.emplace(key, static_cast<int>(ids.size())).first;
        fold[static_cast<std::size_t>(g)] = it->second;
      }
      break;
    }
    case FoldKind::kTimeBlock:
    case FoldKind::kAuto: {
      // Groups are in log order per session: contiguous blocks of equal count.
      kind = FoldKind::kTimeBlock;
      const int k = options.time_blocks;
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = std::min(k - 1, g * k / std::max(G, 1));
      break;
    }
  }
  *resolved = kind;
  return fold;
}

HoldoutResult CrossValidate(const FitProblem& problem, const model::Model& spec, const FitOptions& options,
                            const FitResult& full, const HoldoutOptions& holdout) {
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
  fo.max_iterations = holdout.max_iterations;
  if (full.summary.loss_scale > 0.0) fo.loss_scale = full.summary.loss_scale;  // same robust scale in every fold
  std::unique_ptr<io::Progress> progress;
  if (holdout.progress && io::Progress::Enabled())
    progress = std::make_unique<io::Progress>("fit: hold-out folds", static_cast<std::size_t>(nf));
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
    if (progress) progress->Update(static_cast<std::size_t>(f + 1));
  }
  out.groups = n;
  out.rms_mm = n ? std::sqrt(ss / n) : std::numeric_limits<double>::quiet_NaN();
  out.max_abs_mm = n ? mx : std::numeric_limits<double>::quiet_NaN();
  return out;
}

}  // namespace libfit::fit

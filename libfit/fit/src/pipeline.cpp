#include "libfit/fit/pipeline.hpp"

#include <cmath>
#include <limits>
#include <set>

#include "libfit/io/error.hpp"
#include "libfit/io/progress.hpp"
#include "libfit/model/basis.hpp"

namespace libfit::fit {

bool PipelineOptions::IsValid(std::string* error) const { return fit.IsValid(error) && holdout.IsValid(error); }

ModelFit FitModel(const FitProblem& problem, const model::Model& spec, const std::string& name,
                  const PipelineOptions& options, const FitResult* warm_start) {
  ModelFit m;
  m.name = name;
  ModelCheck check = CheckIdentifiable(problem, spec);
  m.spec = check.model;
  m.notes = check.notes;
  m.fit = Fit(problem, m.spec, options.fit, warm_start);
  if (m.fit.summary.usable) {
    m.holdout = CrossValidate(problem, m.spec, options.fit, m.fit, options.holdout);
  } else {
    m.holdout.rms_mm = m.holdout.max_abs_mm = std::numeric_limits<double>::quiet_NaN();
  }
  return m;
}

namespace {

std::string Levels(const FitProblem& p, int channel, double tol) {
  std::set<long> keys;
  const bool theta = p.channel_names[static_cast<std::size_t>(channel)] == "theta_deg";
  std::string out;
  for (int g = 0; g < p.num_groups(); ++g) {
    double v = p.channel(g, channel);
    if (!std::isfinite(v)) continue;
    if (theta) v = model::WrapDeg(v);
    if (!keys.insert(std::lround(v / tol)).second) continue;
    if (keys.size() <= 8) out += (out.empty() ? "" : ", ") + std::to_string(static_cast<long>(std::lround(v)));
  }
  return out;
}

}  // namespace

PipelineResult RunFit(const FitProblem& problem, const PipelineOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("PipelineOptions: " + why);
  const std::string file = problem.sessions.empty() ? std::string() : problem.sessions.front();
  const int ith = problem.FindChannel("theta_deg"), iz = problem.FindChannel("z_mm");
  const int nth = DistinctLevels(problem, ith, kDirectionTolDeg), nz = DistinctLevels(problem, iz, 0.5);
  if (nth < 4)
    throw io::InputError(file, 0, 0, std::to_string(nth) + " theta direction" + (nth == 1 ? "" : "s") + " measured (" +
                                         Levels(problem, ith, kDirectionTolDeg) + " deg), the model needs 4: add a direction");
  if (nz < 3)
    throw io::InputError(file, 0, 0, std::to_string(nz) + " z level" + (nz == 1 ? "" : "s") + " measured (" +
                                         Levels(problem, iz, 0.5) + " mm), the model needs 3: add a z level");
  PipelineResult out;
  out.baseline = FitModel(problem, PaperSpec(problem), "paper", options);
  out.final_fit = out.baseline;
  const bool directions = nth >= 5;
  if (!options.auto_model && !directions) return out;
  std::vector<model::Model> specs = directions ? DirectionSpecs(problem) : std::vector<model::Model>{};
  if (options.auto_model)
    for (auto& m : CandidateSpecs(problem)) specs.push_back(std::move(m));
  // Selection folds: a direction held out when there are directions to spare.
  PipelineOptions sel = options;
  if (directions) sel.holdout.kind = FoldKind::kTheta;
  out.selection_folds = ToString(directions ? FoldKind::kTheta : options.holdout.kind);
  std::unique_ptr<io::Progress> progress;
  if (options.fit.progress && io::Progress::Enabled())
    progress = std::make_unique<io::Progress>("fit: base model candidates", specs.size());
  int best = -1;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const std::string name = specs[i].blocks().empty() ? "candidate" : specs[i].blocks().front().name;
    ModelFit m = FitModel(problem, specs[i], name, sel, directions ? nullptr : &out.baseline.fit);
    if (progress) progress->Update(i + 1);
    const bool ok = m.fit.summary.usable && m.spec.num_coefficients() > 0 && std::isfinite(m.holdout.rms_mm) &&
                    m.holdout.unidentifiable_folds == 0 && m.notes.empty();
    out.candidates.push_back(std::move(m));
    if (ok && (best < 0 || out.candidates.back().holdout.rms_mm < out.candidates[static_cast<std::size_t>(best)].holdout.rms_mm))
      best = static_cast<int>(i);
  }
  if (best < 0) return out;
  // One-standard-error rule: the fewest coefficients within the best's rms + se.
  const ModelFit& b = out.candidates[static_cast<std::size_t>(best)];
  const double tie = b.holdout.rms_mm + (std::isfinite(b.holdout.rms_se_mm) ? b.holdout.rms_se_mm : 0.0);
  int chosen = best;
  for (std::size_t i = 0; i < out.candidates.size(); ++i) {
    const ModelFit& m = out.candidates[i];
    if (!m.fit.summary.usable || !std::isfinite(m.holdout.rms_mm) || m.holdout.unidentifiable_folds > 0 || !m.notes.empty()) continue;
    if (m.holdout.rms_mm <= tie &&
        m.spec.num_coefficients() < out.candidates[static_cast<std::size_t>(chosen)].spec.num_coefficients())
      chosen = static_cast<int>(i);
  }
  const ModelFit& c = out.candidates[static_cast<std::size_t>(chosen)];
  if (directions) out.between_directions_rms_mm = c.holdout.rms_mm;
  // The chosen model with the default folds (what the diagnosis and the report use).
  out.final_fit = directions ? FitModel(problem, c.spec, c.name, options, &c.fit) : c;
  return out;
}

}  // namespace libfit::fit

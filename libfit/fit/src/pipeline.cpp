#include "libfit/fit/pipeline.hpp"

#include <cmath>
#include <limits>

#include "libfit/io/progress.hpp"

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

PipelineResult RunFit(const FitProblem& problem, const PipelineOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("PipelineOptions: " + why);
  PipelineResult out;
  out.baseline = FitModel(problem, PaperSpec(problem), "paper", options);
  out.final_fit = out.baseline;
  if (!options.auto_model) return out;
  const auto specs = CandidateSpecs(problem);
  std::unique_ptr<io::Progress> progress;
  if (options.fit.progress && io::Progress::Enabled())
    progress = std::make_unique<io::Progress>("fit: model candidates", specs.size());
  double best = out.baseline.holdout.rms_mm;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const std::string name = specs[i].blocks().empty() ? "candidate" : specs[i].blocks().front().name;
    ModelFit m = FitModel(problem, specs[i], name, options);
    if (progress) progress->Update(i + 1);
    // Strictly better hold-out wins; ties keep the earlier (smaller) model.
    if (m.fit.summary.usable && m.spec.num_coefficients() > 0 && std::isfinite(m.holdout.rms_mm) &&
        !(m.holdout.rms_mm >= best)) {
      best = m.holdout.rms_mm;
      out.final_fit = m;
    }
    out.candidates.push_back(std::move(m));
  }
  return out;
}

}  // namespace libfit::fit

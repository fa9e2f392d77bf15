// Glue: the plain plot data of `deflect fit --plots` (fit_plots.hpp) from a
// fit problem and its baseline and final fits.
#pragma once

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

#include "libfit/fit/binned.hpp"
#include "libfit/fit/fit.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/plot/fit_plots.hpp"

namespace libfit::plot {

struct FlaggedChannel {
  std::string name;    // a FitProblem channel name, e.g. "payload_kg", "x_mm:direction"
  std::string reason;  // short text for the title, e.g. "x^3 bending added"
};

struct FitPlotOptions {
  std::string title;                      // prefix of every figure title (e.g. the log file)
  std::vector<FlaggedChannel> flagged;    // channels the diagnosis flagged (plotted after x, z, theta, T)
  int grid_x = 41, grid_z = 25;           // dz surface grid nodes
  int max_directions = 8;                 // theta directions plotted (the most measured ones)
  double direction_tol_deg = 0.5;         // groups within this of a direction belong to it
  int max_bins = fit::kDefaultMaxBins;    // binned profiles: the diagnosis's (diag::ProfileOptions::max_bins)
};

// Groups used: those active with a known pose in the baseline fit (the fit's
// independent units). Residuals: GroupResidual::vertical_mm of baseline and
// final (NaN where the final fit has none). Surfaces: final.Dz / DzSigma on
// the measured x and z range at each measured theta direction, the model's
// other variables held at their median over the groups. Registration: final
// fit's tracker-frame residuals per station. A flagged channel the problem
// does not have is skipped (named in *notes). Binned profiles: fit::BinResidual
// of each residual against the channel, the diagnosis's bins.
FitPlotData MakeFitPlotData(const fit::FitProblem& problem, const fit::FitResult& baseline,
                            const fit::FitResult& final_fit, const FitPlotOptions& options = {},
                            std::string* notes = nullptr);

// The binned residual as plot data: mean -+ 2 standard errors per bin, bins
// of fewer than 2 groups left out.
BinnedProfile MakeProfile(const fit::BinnedResidual& bins);

// `deflect fit --plots DIR --html FILE`: renders the plots once and stages
// them, and the self-contained HTML report (REPORT.json's tables, the text
// report, the same images), in the run's OutputSet with its other outputs
// (DIR is created there too): all are committed together or none.
struct FitVisualsRequest {
  const fit::FitProblem* problem = nullptr;
  const fit::FitResult* baseline = nullptr;
  const fit::FitResult* final_fit = nullptr;  // null: the baseline is the final model (nothing added)
  FitPlotOptions options;
  const nlohmann::json* report = nullptr;     // REPORT.json content (for the HTML tables)
  std::string text_report;                    // the text report printed on stdout
  std::string plots_dir, html_path;           // either may be empty (not written)
};

class FitVisuals {
 public:
  // Throws libfit::io::InputError when plots_dir cannot be created or a file
  // cannot be staged, std::invalid_argument on a request without problem/baseline.
  FitVisuals(const FitVisualsRequest& request, io::OutputSet& outputs);
  const std::string& notes() const noexcept { return notes_; }     // from MakeFitPlotData
  const std::vector<PlotFile>& files() const noexcept { return files_; }

 private:
  std::vector<PlotFile> files_;
  std::string notes_;
};

// Adds an effect the diagnosis accepted (its name and channels, the primary
// first): each channel once, the names of the effects on it as the reason.
void AddFlagged(const std::string& effect, const std::vector<std::string>& channels,
                std::vector<FlaggedChannel>* flagged);

}  // namespace libfit::plot

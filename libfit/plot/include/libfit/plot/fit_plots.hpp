// The plots of `deflect fit --plots DIR` from plain data, so the
// plot module does not depend on the fit engine (from_fit.hpp builds this
// from a fit result).
#pragma once

#include <string>
#include <vector>

#include "libfit/plot/figure.hpp"
#include "libfit/plot/profile.hpp"

namespace libfit::plot {

// One channel's value per dwell group (same order as the residuals).
struct ChannelData {
  std::string name;      // log column or derived channel, e.g. "x_mm", "T_mm:velocity"
  std::vector<double> values;
  bool model_variable = false;  // x, z, theta, T: always plotted
  std::string reason;    // why the diagnosis flagged it (shown in the title), may be empty
  BinnedProfile before, after;  // binned residual_before_mm / residual_after_mm (empty: no line)
};

// dz(z, x) at one theta direction on a regular grid (Grid: x horizontal in mm,
// z vertical in mm) with the predicted standard deviation.
struct DzSurface {
  double theta_deg = 0.0;
  Grid dz_mm;                    // values: dz at (x, z)
  Grid sigma_mm;                 // same grid: predicted sd of dz; NaN (or empty) without covariance
  std::vector<double> sample_x_mm, sample_z_mm;  // measured poses at this direction
  std::string held_at;           // other model inputs fixed for the plot, e.g. "T_mm = 1200"
};

// Registration residuals (measured - predicted, tracker frame) per group of a station.
struct StationResidualData {
  std::string name;
  std::vector<double> dx_mm, dy_mm, dz_mm;
};

struct FitPlotData {
  std::string title;                        // prefixed to every figure title, e.g. the log name
  std::vector<double> residual_before_mm;   // vertical residual per group, baseline (paper) fit
  std::vector<double> residual_after_mm;    // same groups, final fit (NaN where not available; empty: one model only)
  std::vector<ChannelData> channels;
  std::vector<DzSurface> surfaces;
  std::vector<StationResidualData> stations;
};

struct PlotFile {
  std::string file;     // name inside the directory, e.g. "residual_x_mm.png"
  std::string title;
  std::string caption;  // one or two sentences for the HTML report
  std::size_t skipped_points = 0;  // non-finite inputs not drawn
  std::string look_for;  // one line: what the engineer should look for in it
};

// Renders every plot into figures of width x height. Figures are returned, not
// written, so the HTML report can embed the same images.
struct RenderedPlot {
  PlotFile info;
  std::vector<unsigned char> png;
};
std::vector<RenderedPlot> RenderFitPlots(const FitPlotData& data, int width_px = 1200, int height_px = 800);

// RenderFitPlots + writes each PNG atomically into dir (created if missing).
// Throws libfit::io::InputError when dir cannot be created or written.
std::vector<PlotFile> WriteFitPlots(const FitPlotData& data, const std::string& dir);
// Writes already rendered plots into dir (same rules).
void WritePlots(const std::vector<RenderedPlot>& plots, const std::string& dir);

// File-name-safe form of a channel name ("T_mm:velocity" -> "T_mm_velocity").
std::string SafeFileName(const std::string& s);

}  // namespace libfit::plot

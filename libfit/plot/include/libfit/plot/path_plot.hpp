// The plot of `deflect interp --plot FILE` (like the paper's Fig. 11):
// (a) the whole path, programmed vs each method, (b) a magnified corner,
// (c) the path error over time. Plain data; from_interp.hpp fills it from
// the interpolator.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "libfit/plot/figure.hpp"

namespace libfit::plot {

struct PathTrace {
  std::string name;                 // "single", "dual"
  std::vector<double> t_s, x_mm, y_mm;
  std::vector<double> err_mm;       // path error per sample (NaN during PTP: not drawn)
  std::string summary;              // e.g. "Emax 5.97 mm, rms 1.64 mm" (legend text)
};

struct PathPlotData {
  std::string title;
  // Programmed LP/CP geometry, one polyline per segment (mm).
  std::vector<std::vector<double>> programmed_x_mm, programmed_y_mm;
  std::vector<PathTrace> traces;
  std::vector<std::pair<double, double>> overlap_windows_s;  // shaded in (c)
  // (b): default centre = the largest error near the first overlap window
  // (else the end of the first segment), half width 3 x that error.
  std::optional<std::pair<double, double>> zoom_center_mm;
  double zoom_half_width_mm = 0.0;  // 0: auto (1 .. 8 % of the path extent)
  std::string error_label = "path error (mm)";
};

// Draws into a fresh figure (2 x 2 grid: (a) top left, (b) top right, (c) bottom).
Figure RenderPathPlot(const PathPlotData& data, int width_px = 1200, int height_px = 800);
// Renders and writes the PNG atomically; returns the points skipped (non-finite).
std::size_t WritePathPlot(const PathPlotData& data, const std::string& png_path);

}  // namespace libfit::plot

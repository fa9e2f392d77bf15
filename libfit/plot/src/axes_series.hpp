// Internal to the plot module (axes*.cpp, series_*.cpp): Axes::Series and
// what each kind of series does, its data extent (for the axis limits) and
// its pixels, one file per concern: series_lines.cpp (lines, markers,
// reference lines, text), series_bands.cpp (bands, error bars, spans),
// series_bars.cpp (histograms, bars), series_heatmap.cpp.
#pragma once

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "draw.hpp"
#include "libfit/plot/figure.hpp"

namespace libfit::plot {
namespace detail {

inline bool Fin(double v) { return std::isfinite(v); }

inline constexpr double kHugeCoordinate = 1e300;  // beyond this a coordinate is treated as non-finite

struct Range {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void Add(double v) {
    if (!Fin(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool Valid() const { return lo <= hi; }
};

// Data -> plot-area-local pixels; non-finite data maps to NaN pixels.
struct LocalMap {
  LinearMap x, y;
  cv::Point2d operator()(double dx, double dy) const {
    if (!Fin(dx) || !Fin(dy)) return {std::nan(""), std::nan("")};
    return {x(dx), y(dy)};
  }
};

// What the series of one Axes span (Axes::Layout).
struct SeriesExtent {
  Range x, y;
  bool zero_base = false;  // bars, histograms: the y axis starts at 0 when all are >= 0
  bool tight = false;      // heatmaps: no padding
  bool nonneg = true;
  const Axes::Series* heat = nullptr;  // the first heatmap (colour limits, colour bar)
};

// Where a series draws (Axes::Draw): the plot area and its map, the colour scale.
struct SeriesCanvas {
  cv::Mat& area;
  LocalMap m;
  double cmin, cmax;
  const Ticks& cticks;
};

struct SeriesOps {
  void (*extent)(const Axes::Series& s, SeriesExtent& e);
  void (*draw)(const Axes::Series& s, const SeriesCanvas& canvas);
};

extern const SeriesOps kLineOps;  // line and scatter
extern const SeriesOps kHLineOps, kVLineOps, kTextOps;
extern const SeriesOps kBandOps, kErrorBarsOps, kVSpanOps;
extern const SeriesOps kHistogramOps, kBarsOps;
extern const SeriesOps kHeatmapOps;

// Extent of vertical lines and spans (their x values only).
void ExtentXOnly(const Axes::Series& s, SeriesExtent& e);

}  // namespace detail

struct Axes::Series {
  enum class Kind { kLine, kScatter, kBand, kErrorBars, kHistogram, kBars, kHeatmap, kHLine, kVLine, kVSpan, kText };
  Kind kind = Kind::kLine;
  const detail::SeriesOps* ops = &detail::kLineOps;
  std::string label;
  Style style;
  Color color;
  std::vector<double> x, y, y2;  // band: y = lo, y2 = hi; histogram: x = edges, y = counts
  double width = 0.0;            // bars
  Grid grid;
  HeatmapOptions heat;
  std::string text;
};

}  // namespace libfit::plot

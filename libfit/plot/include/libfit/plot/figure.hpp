// A small plotting module with one look for every plot of the toolkit:
// Figure -> grid of Axes -> series, rendered with OpenCV and saved
// as PNG through libfit::io::OutputSet.
//
//   Figure fig(1200, 800);
//   Axes& ax = fig.axes();
//   ax.line(t_s, err_mm, "dual");
//   ax.set_xlabel("time (s)"); ax.set_ylabel("path error (mm)");
//   fig.Save("err.png");
//
// Series are kept and drawn at Render(), so the limits fit all data. Points
// with a non-finite coordinate are skipped (a line breaks there) and counted
// in Axes::skipped_points(). Text is ASCII (Hershey font): write "theta",
// "sigma", "+-".
#pragma once

#include <opencv2/core.hpp>

#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "libfit/plot/color.hpp"
#include "libfit/plot/ticks.hpp"

namespace libfit::plot {

enum class Marker { kNone, kCircle, kSquare, kTriangle, kCross, kDot };
enum class LegendLoc { kBest, kUpperRight, kUpperLeft, kLowerLeft, kLowerRight, kOutsideRight, kHidden };

struct Style {
  std::optional<Color> color;   // empty: the axes' next palette colour
  double line_width_px = 2.0;   // 0: no line
  bool dashed = false;
  Marker marker = Marker::kNone;
  double marker_size_px = 4.0;  // radius
  double alpha = 1.0;           // opacity (bands, histograms, bars, scatter)
};

// Surface sampled on a regular grid of nodes: value(ix, iy) = values[iy * nx + ix]
// at x = x0 + ix (x1 - x0) / (nx - 1), y likewise. Drawn bilinearly.
struct Grid {
  double x0 = 0.0, x1 = 1.0, y0 = 0.0, y1 = 1.0;
  int nx = 0, ny = 0;
  std::vector<double> values;
};

struct HeatmapOptions {
  Colormap colormap = Colormap::kViridis;
  std::string colorbar_label;             // with units, e.g. "dz (mm)"
  std::optional<double> cmin, cmax;       // colour limits; default: finite range of values
  bool contours = true;                   // iso-lines at the colour bar ticks
};

// Counts of a histogram series, same bins as given.
struct HistogramCounts {
  std::vector<double> edges;       // bins + 1 edges
  std::vector<std::size_t> counts; // per bin
  std::size_t below = 0, above = 0, nonfinite = 0;
};

class Axes {
 public:
  // --- series (drawn in the order added) ---
  void line(std::span<const double> x, std::span<const double> y, std::string label = {}, Style style = {});
  void scatter(std::span<const double> x, std::span<const double> y, std::string label = {}, Style style = {});
  // Filled band between lo and hi at x (e.g. binned mean +- 2 standard errors).
  void band(std::span<const double> x, std::span<const double> lo, std::span<const double> hi,
            std::string label = {}, Style style = {});
  // Vertical error bars lo..hi at x with caps (categorical profiles).
  void errorbars(std::span<const double> x, std::span<const double> lo, std::span<const double> hi,
                 std::string label = {}, Style style = {});
  // Histogram of values in bins equal bins over [lo, hi], drawn as a translucent
  // fill with a step outline (overlay several with the same bins).
  HistogramCounts histogram(std::span<const double> values, int bins, double lo, double hi,
                            std::string label = {}, Style style = {});
  // Bars of the given width centred at x (grouped bars: offset x per group).
  void bars(std::span<const double> x, std::span<const double> height, double width,
            std::string label = {}, Style style = {});
  // Colour-mapped surface with a colour bar right of the axes.
  void heatmap(const Grid& grid, HeatmapOptions options = {});
  void hline(double y, Style style = {});   // full-width reference line
  void vline(double x, Style style = {});
  // Shaded vertical strip x0..x1 (e.g. overlap windows); alpha default 0.15.
  void vspan(double x0, double x1, std::string label = {}, Style style = {});
  // Text in data coordinates (left-aligned, vertically centred).
  void text(double x, double y, std::string s, std::optional<Color> color = {});
  // A boxed note in the top-left corner of the plot area (one line per '\n').
  void note(std::string s);

  // --- decoration ---
  void set_title(std::string s) { title_ = std::move(s); }
  void set_xlabel(std::string s) { xlabel_ = std::move(s); }  // with units: "x (mm)"
  void set_ylabel(std::string s) { ylabel_ = std::move(s); }
  void set_xlim(double lo, double hi) { xlim_ = {lo, hi}; }
  void set_ylim(double lo, double hi) { ylim_ = {lo, hi}; }
  // Custom x ticks with labels (categorical axes, e.g. station names).
  void set_xticks(std::vector<double> values, std::vector<std::string> labels);
  void set_equal_aspect(bool on) { equal_aspect_ = on; }  // 1 mm in x = 1 mm in y
  void set_grid(bool on) { grid_ = on; }
  void set_legend(LegendLoc loc) { legend_loc_ = loc; }

  // --- results ---
  std::size_t skipped_points() const noexcept { return skipped_; }  // non-finite points not drawn
  // Valid after Figure::Render(): plot area in figure pixels and the data -> pixel maps.
  cv::Rect plot_rect() const { return plot_; }
  const LinearMap& x_map() const { return xmap_; }
  const LinearMap& y_map() const { return ymap_; }
  const Ticks& x_ticks() const { return xticks_; }
  const Ticks& y_ticks() const { return yticks_; }

  struct Series;  // implementation detail
  Axes();
  ~Axes();
  Axes(Axes&&) noexcept;
  Axes& operator=(Axes&&) noexcept;

 private:
  friend class Figure;
  void Layout(const cv::Rect& cell);
  void Draw(cv::Mat& img) const;
  Color NextColor();

  std::vector<std::unique_ptr<Series>> series_;
  std::string title_, xlabel_, ylabel_;
  std::optional<std::pair<double, double>> xlim_, ylim_;
  std::vector<double> custom_xticks_;
  std::vector<std::string> custom_xlabels_;
  std::vector<std::string> notes_;
  bool equal_aspect_ = false, grid_ = true;
  LegendLoc legend_loc_ = LegendLoc::kBest;
  int next_color_ = 0;
  std::size_t skipped_ = 0;
  // layout results
  cv::Rect cell_, plot_;
  LinearMap xmap_, ymap_;
  Ticks xticks_, yticks_, cticks_;
  double cmin_ = 0.0, cmax_ = 1.0;
};

class Figure {
 public:
  // width x height pixels, a rows x cols grid of axes cells.
  Figure(int width_px, int height_px, int rows = 1, int cols = 1);
  // The axes of cell (row, col) spanning row_span x col_span cells; created on
  // first use, the same object after.
  Axes& axes(int row = 0, int col = 0, int row_span = 1, int col_span = 1);
  void set_title(std::string s) { title_ = std::move(s); }

  cv::Mat Render();                         // BGR 8-bit, width x height
  std::vector<unsigned char> EncodePng();   // Render() as PNG bytes
  // Writes the PNG atomically (tmp + rename); throws libfit::io::InputError.
  void Save(const std::string& path);
  // Non-finite points skipped over all axes.
  std::size_t skipped_points() const;

  int width() const noexcept { return width_; }
  int height() const noexcept { return height_; }

 private:
  struct Cell {
    int row, col, row_span, col_span;
    Axes axes;
  };
  int width_, height_, rows_, cols_;
  std::string title_;
  std::vector<std::unique_ptr<Cell>> cells_;
};

}  // namespace libfit::plot

#include "libfit/plot/path_plot.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace libfit::plot {

namespace {

constexpr Color kProgrammed{40, 40, 40};

Color TraceColor(const std::string& name, int i) {
  if (name == "single") return PaletteColor(3);  // red: the conventional method
  if (name == "dual") return PaletteColor(0);    // blue: the paper's
  return PaletteColor(i + 1);
}

void DrawPaths(Axes& ax, const PathPlotData& d, bool markers) {
  for (std::size_t i = 0; i < d.traces.size(); ++i) {
    Style st;
    st.color = TraceColor(d.traces[i].name, static_cast<int>(i));
    st.line_width_px = 2;
    if (markers) {
      st.marker = Marker::kDot;
    }
    ax.line(d.traces[i].x_mm, d.traces[i].y_mm, d.traces[i].name, st);
  }
  // The programmed geometry on top (thin, dashed) so that it stays visible.
  Style prog;
  prog.color = kProgrammed;
  prog.line_width_px = 1;
  prog.dashed = true;
  for (std::size_t k = 0; k < d.programmed_x_mm.size(); ++k)
    ax.line(d.programmed_x_mm[k], d.programmed_y_mm[k], k == 0 ? "programmed" : "", prog);
}

}  // namespace

Figure RenderPathPlot(const PathPlotData& d, int w, int h) {
  Figure fig(w, h, 2, 2);
  fig.set_title(d.title.empty() ? "interpolation: programmed vs single vs dual" : d.title);
  // Extent of the programmed path (or the traces) for the zoom window.
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  auto extend = [&](const std::vector<double>& xs, const std::vector<double>& ys) {
    for (std::size_t i = 0; i < xs.size() && i < ys.size(); ++i)
      if (std::isfinite(xs[i]) && std::isfinite(ys[i])) {
        xlo = std::min(xlo, xs[i]);
        xhi = std::max(xhi, xs[i]);
        ylo = std::min(ylo, ys[i]);
        yhi = std::max(yhi, ys[i]);
      }
  };
  for (std::size_t k = 0; k < d.programmed_x_mm.size(); ++k) extend(d.programmed_x_mm[k], d.programmed_y_mm[k]);
  if (!(xlo <= xhi))
    for (const auto& t : d.traces) extend(t.x_mm, t.y_mm);
  {
    Axes& ax = fig.axes(0, 0);
    DrawPaths(ax, d, false);
    ax.set_equal_aspect(true);
    ax.set_title("(a) whole path");
    ax.set_xlabel("x (mm)");
    ax.set_ylabel("y (mm)");
  }
  {
    Axes& ax = fig.axes(0, 1);
    DrawPaths(ax, d, true);
    // Auto zoom: around the largest path error near the first overlap window
    // (the window widened by its length on both sides), else at the end of the
    // first segment; half width 3 x that error, within 1 .. 8 % of the path's extent.
    std::optional<std::pair<double, double>> c = d.zoom_center_mm;
    const double extent = xlo <= xhi ? std::max(xhi - xlo, yhi - ylo) : 1.0;
    double emax = 0.0;
    std::optional<std::pair<double, double>> at_max;
    double ta = -std::numeric_limits<double>::infinity(), tb = -ta;
    if (!d.overlap_windows_s.empty()) {
      const auto [a, b] = d.overlap_windows_s.front();
      ta = a - (b - a);
      tb = b + (b - a);
    }
    for (const auto& t : d.traces)
      for (std::size_t i = 0; i < t.err_mm.size() && i < t.t_s.size() && i < t.x_mm.size() && i < t.y_mm.size(); ++i)
        if (std::isfinite(t.err_mm[i]) && t.t_s[i] >= ta && t.t_s[i] <= tb && std::fabs(t.err_mm[i]) > emax &&
            std::isfinite(t.x_mm[i]) && std::isfinite(t.y_mm[i])) {
          emax = std::fabs(t.err_mm[i]);
          at_max = std::pair{t.x_mm[i], t.y_mm[i]};
        }
    if (!c && !d.overlap_windows_s.empty() && at_max) c = at_max;
    if (!c && d.programmed_x_mm.size() >= 2 && !d.programmed_x_mm[0].empty())
      c = std::pair{d.programmed_x_mm[0].back(), d.programmed_y_mm[0].back()};  // end of segment 1
    const double half =
        d.zoom_half_width_mm > 0 ? d.zoom_half_width_mm : std::clamp(3.0 * emax, 0.01 * extent, 0.08 * extent);
    if (c) {
      ax.set_xlim(c->first - half, c->first + half);
      ax.set_ylim(c->second - half, c->second + half);
    }
    ax.set_equal_aspect(true);
    ax.set_title(c ? "(b) first corner, magnified" : "(b) path");
    ax.set_xlabel("x (mm)");
    ax.set_ylabel("y (mm)");
    ax.set_legend(LegendLoc::kHidden);
  }
  {
    Axes& ax = fig.axes(1, 0, 1, 2);
    for (std::size_t k = 0; k < d.overlap_windows_s.size(); ++k)
      ax.vspan(d.overlap_windows_s[k].first, d.overlap_windows_s[k].second, k == 0 ? "overlap windows" : "");
    for (std::size_t i = 0; i < d.traces.size(); ++i) {
      Style st;
      st.color = TraceColor(d.traces[i].name, static_cast<int>(i));
      const std::string label = d.traces[i].summary.empty() ? d.traces[i].name : d.traces[i].name + ": " + d.traces[i].summary;
      ax.line(d.traces[i].t_s, d.traces[i].err_mm, label, st);
    }
    ax.hline(0.0, Style{.color = Color{90, 90, 90}, .line_width_px = 1});
    ax.set_title("(c) path error over time");
    ax.set_xlabel("time (s)");
    ax.set_ylabel(d.error_label);
  }
  return fig;
}

std::size_t WritePathPlot(const PathPlotData& data, const std::string& png_path) {
  Figure fig = RenderPathPlot(data);
  fig.Save(png_path);
  return fig.skipped_points();
}

}  // namespace libfit::plot

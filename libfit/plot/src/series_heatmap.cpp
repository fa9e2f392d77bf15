// Heatmaps: a grid drawn by bilinear interpolation, iso-lines at the colour
// bar's ticks (marching squares).
#include <opencv2/imgproc.hpp>

#include <array>
#include <limits>
#include <utility>
#include <vector>

#include "axes_series.hpp"
#include "libfit/plot/color.hpp"

namespace libfit::plot::detail {
namespace {

double Bilinear(const Grid& g, double x, double y) {
  const double fx = (x - g.x0) / (g.x1 - g.x0) * (g.nx - 1), fy = (y - g.y0) / (g.y1 - g.y0) * (g.ny - 1);
  if (fx < 0.0 || fy < 0.0 || fx > g.nx - 1 || fy > g.ny - 1) return std::numeric_limits<double>::quiet_NaN();
  const int ix = std::min(static_cast<int>(fx), g.nx - 2), iy = std::min(static_cast<int>(fy), g.ny - 2);
  const double tx = fx - ix, ty = fy - iy;
  auto v = [&](int i, int j) { return g.values[static_cast<std::size_t>(j) * g.nx + i]; };
  return (1 - ty) * ((1 - tx) * v(ix, iy) + tx * v(ix + 1, iy)) + ty * ((1 - tx) * v(ix, iy + 1) + tx * v(ix + 1, iy + 1));
}

// Marching squares: iso-line segments of level in grid index coordinates.
void Contour(const Grid& g, double level, std::vector<std::pair<cv::Point2d, cv::Point2d>>& out) {
  auto v = [&](int i, int j) { return g.values[static_cast<std::size_t>(j) * g.nx + i]; };
  for (int j = 0; j + 1 < g.ny; ++j)
    for (int i = 0; i + 1 < g.nx; ++i) {
      const double c[4] = {v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)};
      if (!Fin(c[0]) || !Fin(c[1]) || !Fin(c[2]) || !Fin(c[3])) continue;
      const cv::Point2d corner[4] = {{double(i), double(j)}, {i + 1.0, double(j)}, {i + 1.0, j + 1.0}, {double(i), j + 1.0}};
      std::array<cv::Point2d, 4> cut;
      int n = 0;
      for (int e = 0; e < 4; ++e) {
        const double a = c[e] - level, b = c[(e + 1) % 4] - level;
        if ((a < 0) != (b < 0)) {
          const double t = a / (a - b);
          cut[static_cast<std::size_t>(n++)] = corner[e] + t * (corner[(e + 1) % 4] - corner[e]);
        }
      }
      if (n == 2) out.emplace_back(cut[0], cut[1]);
      if (n == 4) {  // saddle: pair the cuts by the centre value
        const double centre = 0.25 * (c[0] + c[1] + c[2] + c[3]) - level;
        if ((centre < 0) == (c[0] - level < 0)) {
          out.emplace_back(cut[0], cut[1]);
          out.emplace_back(cut[2], cut[3]);
        } else {
          out.emplace_back(cut[0], cut[3]);
          out.emplace_back(cut[1], cut[2]);
        }
      }
    }
}

void ExtentHeatmap(const Axes::Series& s, SeriesExtent& e) {
  e.x.Add(s.grid.x0);
  e.x.Add(s.grid.x1);
  e.y.Add(s.grid.y0);
  e.y.Add(s.grid.y1);
  e.tight = true;
  if (!e.heat) e.heat = &s;
}

void DrawHeatmap(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  const Grid& g = s.grid;
  for (int r = 0; r < area.rows; ++r) {
    const double dy = m.y.Inverse(r);
    auto* row = area.ptr<cv::Vec3b>(r);
    for (int c = 0; c < area.cols; ++c) {
      const double dx = m.x.Inverse(c);
      const double fx = (dx - g.x0) / (g.x1 - g.x0), fy = (dy - g.y0) / (g.y1 - g.y0);
      if (fx < 0.0 || fx > 1.0 || fy < 0.0 || fy > 1.0) continue;
      const double v = Bilinear(g, dx, dy);
      const Color col = Fin(v) ? MapColor(s.heat.colormap, (v - canvas.cmin) / (canvas.cmax - canvas.cmin)) : Theme::kNan;
      row[c] = cv::Vec3b(col.b, col.g, col.r);
    }
  }
  if (s.heat.contours) {
    std::vector<std::pair<cv::Point2d, cv::Point2d>> segs;
    for (double level : canvas.cticks.values)
      if (level > canvas.cmin && level < canvas.cmax) Contour(g, level, segs);
    cv::Mat layer = area.clone();
    for (const auto& [a, b] : segs) {
      auto to_px = [&](cv::Point2d q) {
        return m(g.x0 + q.x / (g.nx - 1) * (g.x1 - g.x0), g.y0 + q.y / (g.ny - 1) * (g.y1 - g.y0));
      };
      DrawPolyline(layer, std::array{to_px(a), to_px(b)}, Color{255, 255, 255}, 1.0, false);
    }
    Blend(area, layer, 0.7);
  }
}

}  // namespace

const SeriesOps kHeatmapOps{&ExtentHeatmap, &DrawHeatmap};

}  // namespace libfit::plot::detail

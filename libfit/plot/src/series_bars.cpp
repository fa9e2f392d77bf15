// Histograms (bin edges and counts) and bars.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <vector>

#include "axes_series.hpp"

namespace libfit::plot::detail {
namespace {

void ExtentHistogram(const Axes::Series& s, SeriesExtent& e) {
  e.x.Add(s.x.front());
  e.x.Add(s.x.back());
  for (double c : s.y) e.y.Add(c);
  e.y.Add(0.0);
  e.zero_base = true;
}

void DrawHistogram(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  cv::Mat layer = area.clone();
  std::vector<cv::Point2d> outline;
  const double base = m.y(std::max(0.0, m.y.d0));
  outline.emplace_back(m.x(s.x.front()), base);
  for (std::size_t i = 0; i < s.y.size(); ++i) {
    const double top = m.y(s.y[i]);
    outline.emplace_back(m.x(s.x[i]), top);
    outline.emplace_back(m.x(s.x[i + 1]), top);
    if (s.y[i] > 0.0) {
      const cv::Point2d q[4] = {{m.x(s.x[i]), base}, {m.x(s.x[i]), top}, {m.x(s.x[i + 1]), top}, {m.x(s.x[i + 1]), base}};
      FillPolygon(layer, q, s.color);
    }
  }
  outline.emplace_back(m.x(s.x.back()), base);
  Blend(area, layer, s.style.alpha);
  DrawPolyline(area, outline, s.color, std::max(1.0, s.style.line_width_px), s.style.dashed);
}

void ExtentBars(const Axes::Series& s, SeriesExtent& e) {
  for (std::size_t i = 0; i < s.x.size(); ++i)
    if (Fin(s.x[i]) && Fin(s.y[i])) {
      e.x.Add(s.x[i] - s.width / 2);
      e.x.Add(s.x[i] + s.width / 2);
      e.y.Add(s.y[i]);
      if (s.y[i] < 0) e.nonneg = false;
    }
  e.y.Add(0.0);
  e.zero_base = true;
}

void DrawBars(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  cv::Mat layer = area.clone();
  const double base = m.y(std::clamp(0.0, m.y.d0, m.y.d1));
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    if (!Fin(s.x[i]) || !Fin(s.y[i])) continue;
    const double xa = m.x(s.x[i] - s.width / 2), xb = m.x(s.x[i] + s.width / 2), top = m.y(s.y[i]);
    const cv::Point2d q[4] = {{xa, base}, {xa, top}, {xb, top}, {xb, base}};
    FillPolygon(layer, q, s.color);
  }
  Blend(area, layer, s.style.alpha);
}

}  // namespace

const SeriesOps kHistogramOps{&ExtentHistogram, &DrawHistogram};
const SeriesOps kBarsOps{&ExtentBars, &DrawBars};

}  // namespace libfit::plot::detail

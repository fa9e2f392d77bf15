// Filled bands (lo..hi), error bars, vertical spans.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>

#include "axes_series.hpp"

namespace libfit::plot::detail {
namespace {

void ExtentBand(const Axes::Series& s, SeriesExtent& e) {
  for (std::size_t i = 0; i < s.x.size(); ++i)
    if (Fin(s.x[i]) && Fin(s.y[i]) && Fin(s.y2[i])) {
      e.x.Add(s.x[i]);
      e.y.Add(s.y[i]);
      e.y.Add(s.y2[i]);
    }
}

void DrawBand(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  cv::Mat layer = area.clone();
  std::vector<cv::Point2d> poly;
  auto flush = [&](std::size_t b, std::size_t e) {  // finite run [b, e)
    if (e - b < 2) return;
    poly.clear();
    for (std::size_t i = b; i < e; ++i) poly.push_back(m(s.x[i], s.y2[i]));
    for (std::size_t i = e; i-- > b;) poly.push_back(m(s.x[i], s.y[i]));
    FillPolygon(layer, poly, s.color);
  };
  std::size_t b = 0;
  for (std::size_t i = 0; i <= s.x.size(); ++i)
    if (i == s.x.size() || !Fin(s.x[i]) || !Fin(s.y[i]) || !Fin(s.y2[i])) {
      flush(b, i);
      b = i + 1;
    }
  Blend(area, layer, s.style.alpha);
}

void DrawErrorBars(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  const double cap = 5.0, w = std::max(1.0, s.style.line_width_px);
  for (std::size_t i = 0; i < s.x.size(); ++i) {
    const cv::Point2d a = m(s.x[i], s.y[i]), b = m(s.x[i], s.y2[i]);
    if (!Fin(a.x) || !Fin(a.y) || !Fin(b.y)) continue;
    DrawPolyline(area, std::array{a, b}, s.color, w, false);
    DrawPolyline(area, std::array{a - cv::Point2d(cap, 0), a + cv::Point2d(cap, 0)}, s.color, w, false);
    DrawPolyline(area, std::array{b - cv::Point2d(cap, 0), b + cv::Point2d(cap, 0)}, s.color, w, false);
  }
}

void DrawVSpan(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  if (!Fin(s.x[0]) || !Fin(s.x[1])) return;
  cv::Mat layer = area.clone();
  const double xa = m.x(s.x[0]), xb = m.x(s.x[1]);
  const cv::Point2d q[4] = {{xa, -2.0}, {xb, -2.0}, {xb, area.rows + 2.0}, {xa, area.rows + 2.0}};
  FillPolygon(layer, q, s.color);
  Blend(area, layer, s.style.alpha);
}

}  // namespace

const SeriesOps kBandOps{&ExtentBand, &DrawBand};
const SeriesOps kErrorBarsOps{&ExtentBand, &DrawErrorBars};
const SeriesOps kVSpanOps{&ExtentXOnly, &DrawVSpan};

}  // namespace libfit::plot::detail

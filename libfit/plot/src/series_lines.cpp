// Line and scatter series (markers), horizontal and vertical reference lines, text.
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>

#include "axes_series.hpp"

namespace libfit::plot::detail {
namespace {

void ExtentLine(const Axes::Series& s, SeriesExtent& e) {
  for (std::size_t i = 0; i < s.x.size(); ++i)
    if (Fin(s.x[i]) && Fin(s.y[i]) && std::fabs(s.x[i]) < kHugeCoordinate && std::fabs(s.y[i]) < kHugeCoordinate) {
      e.x.Add(s.x[i]);
      e.y.Add(s.y[i]);
    }
}

void DrawLine(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  std::vector<cv::Point2d> pts(s.x.size());
  for (std::size_t i = 0; i < s.x.size(); ++i) pts[i] = m(s.x[i], s.y[i]);
  cv::Mat layer = s.style.alpha < 1.0 ? area.clone() : area;
  DrawPolyline(layer, pts, s.color, s.style.line_width_px, s.style.dashed);
  if (s.style.marker != Marker::kNone)
    for (const auto& p : pts) DrawMarker(layer, p, s.style.marker, s.style.marker_size_px, s.color);
  if (s.style.alpha < 1.0) Blend(area, layer, s.style.alpha);
}

void ExtentHLine(const Axes::Series& s, SeriesExtent& e) {
  e.y.Add(s.y[0]);
}

void DrawHLine(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  const double py = m.y(s.y[0]);
  DrawPolyline(area, std::array{cv::Point2d{0.0, py}, cv::Point2d{area.cols - 1.0, py}}, s.color,
               std::max(1.0, s.style.line_width_px > 0 ? s.style.line_width_px : 1.0), s.style.dashed);
}

void DrawVLine(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  const double px = m.x(s.x[0]);
  DrawPolyline(area, std::array{cv::Point2d{px, 0.0}, cv::Point2d{px, area.rows - 1.0}}, s.color,
               std::max(1.0, s.style.line_width_px > 0 ? s.style.line_width_px : 1.0), s.style.dashed);
}

void ExtentText(const Axes::Series& s, SeriesExtent& e) {
  e.x.Add(s.x[0]);
  e.y.Add(s.y[0]);
}

void DrawTextSeries(const Axes::Series& s, const SeriesCanvas& canvas) {
  cv::Mat& area = canvas.area;
  const LocalMap& m = canvas.m;
  const cv::Point2d p = m(s.x[0], s.y[0]);
  if (Fin(p.x)) detail::DrawText(area, s.text, p, Theme::kTickScale, Theme::kTickThick, s.color, HAlign::kLeft, VAlign::kCenter);
}

}  // namespace

void ExtentXOnly(const Axes::Series& s, SeriesExtent& e) {
  for (double v : s.x) e.x.Add(v);
}

const SeriesOps kLineOps{&ExtentLine, &DrawLine};
const SeriesOps kHLineOps{&ExtentHLine, &DrawHLine};
const SeriesOps kVLineOps{&ExtentXOnly, &DrawVLine};
const SeriesOps kTextOps{&ExtentText, &DrawTextSeries};

}  // namespace libfit::plot::detail

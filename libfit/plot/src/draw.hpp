// Drawing helpers shared by the plot module (not installed): theme, text,
// clipped antialiased polylines, markers, alpha fills.
#pragma once

#include <opencv2/core.hpp>

#include <span>
#include <string>
#include <vector>

#include "libfit/plot/color.hpp"
#include "libfit/plot/figure.hpp"

namespace libfit::plot::detail {

// The one look (sizes for 1200 x 800 figures).
struct Theme {
  static constexpr int kFont = 0;  // cv::FONT_HERSHEY_SIMPLEX
  static constexpr double kTickScale = 0.5, kLabelScale = 0.58, kTitleScale = 0.62, kSuptitleScale = 0.75;
  static constexpr int kTickThick = 1, kLabelThick = 1, kTitleThick = 2, kSuptitleThick = 2;
  static constexpr Color kBackground{255, 255, 255}, kText{35, 35, 35}, kFrame{70, 70, 70},
      kGrid{226, 226, 226}, kNan{205, 205, 205};
  static constexpr int kTickLen = 5;
  static constexpr int kShift = 4;  // sub-pixel bits for cv drawing
};

cv::Scalar Bgr(const Color& c);

enum class HAlign { kLeft, kCenter, kRight };
enum class VAlign { kTop, kCenter, kBottom };

cv::Size TextSize(const std::string& s, double scale, int thick);
// Draws s with its box aligned to anchor (pixel coordinates).
void DrawText(cv::Mat& img, const std::string& s, cv::Point2d anchor, double scale, int thick, const Color& c,
              HAlign h, VAlign v);
// Text rotated 90 degrees counter-clockwise (reads bottom to top), centred at centre.
void DrawTextVertical(cv::Mat& img, const std::string& s, cv::Point2d center, double scale, int thick,
                      const Color& c);

// Liang-Barsky: clips segment a-b to box; false if nothing is left.
bool ClipSegment(cv::Point2d& a, cv::Point2d& b, const cv::Rect2d& box);

// Antialiased polyline through pixel points (NaN breaks it), clipped to img.
void DrawPolyline(cv::Mat& img, std::span<const cv::Point2d> pts, const Color& c, double width_px, bool dashed);
void DrawMarker(cv::Mat& img, cv::Point2d p, Marker m, double size_px, const Color& c);
// Blends src_with_drawing into img with opacity alpha (both same size).
void Blend(cv::Mat& img, const cv::Mat& drawn, double alpha);
// Filled antialiased polygon.
void FillPolygon(cv::Mat& img, std::span<const cv::Point2d> pts, const Color& c);

}  // namespace libfit::plot::detail

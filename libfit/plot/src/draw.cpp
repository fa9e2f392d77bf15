#include "draw.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

namespace libfit::plot::detail {

cv::Scalar Bgr(const Color& c) { return cv::Scalar(c.b, c.g, c.r); }

cv::Size TextSize(const std::string& s, double scale, int thick) {
  int baseline = 0;
  cv::Size sz = cv::getTextSize(s, Theme::kFont, scale, thick, &baseline);
  return {sz.width, sz.height + baseline};
}

void DrawText(cv::Mat& img, const std::string& s, cv::Point2d anchor, double scale, int thick, const Color& c,
              HAlign h, VAlign v) {
  if (s.empty()) return;
  int baseline = 0;
  const cv::Size sz = cv::getTextSize(s, Theme::kFont, scale, thick, &baseline);
  double x = anchor.x, y = anchor.y;  // y: baseline of the text
  if (h == HAlign::kCenter) x -= sz.width / 2.0;
  if (h == HAlign::kRight) x -= sz.width;
  // Box = cap height above the baseline plus the descender below.
  if (v == VAlign::kTop) y += sz.height;
  if (v == VAlign::kCenter) y += sz.height / 2.0;
  if (v == VAlign::kBottom) y -= baseline;
  cv::putText(img, s, cv::Point(static_cast<int>(std::lround(x)), static_cast<int>(std::lround(y))), Theme::kFont,
              scale, Bgr(c), thick, cv::LINE_AA);
}

void DrawTextVertical(cv::Mat& img, const std::string& s, cv::Point2d center, double scale, int thick,
                      const Color& c) {
  if (s.empty()) return;
  int baseline = 0;
  const cv::Size sz = cv::getTextSize(s, Theme::kFont, scale, thick, &baseline);
  cv::Mat patch(sz.height + baseline + 4, sz.width + 4, CV_8UC3, Bgr(Theme::kBackground));
  cv::putText(patch, s, cv::Point(2, 2 + sz.height), Theme::kFont, scale, Bgr(c), thick, cv::LINE_AA);
  cv::Mat rot;
  cv::rotate(patch, rot, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int x0 = static_cast<int>(std::lround(center.x - rot.cols / 2.0));
  const int y0 = static_cast<int>(std::lround(center.y - rot.rows / 2.0));
  const cv::Rect dst = cv::Rect(x0, y0, rot.cols, rot.rows) & cv::Rect(0, 0, img.cols, img.rows);
  if (dst.empty()) return;
  const cv::Rect src(dst.x - x0, dst.y - y0, dst.width, dst.height);
  cv::Mat target = img(dst);
  cv::min(target, rot(src), target);  // dark text over a light background
}

bool ClipSegment(cv::Point2d& a, cv::Point2d& b, const cv::Rect2d& box) {
  double t0 = 0.0, t1 = 1.0;
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double p[4] = {-dx, dx, -dy, dy};
  const double q[4] = {a.x - box.x, box.x + box.width - a.x, a.y - box.y, box.y + box.height - a.y};
  for (int i = 0; i < 4; ++i) {
    if (p[i] == 0.0) {
      if (q[i] < 0.0) return false;
      continue;
    }
    const double r = q[i] / p[i];
    if (p[i] < 0.0) {
      if (r > t1) return false;
      t0 = std::max(t0, r);
    } else {
      if (r < t0) return false;
      t1 = std::min(t1, r);
    }
  }
  const cv::Point2d a0 = a;
  a = a0 + t0 * cv::Point2d(dx, dy);
  b = a0 + t1 * cv::Point2d(dx, dy);
  return true;
}

namespace {

cv::Point Fixed(cv::Point2d p) {
  constexpr double k = 1 << Theme::kShift;
  return {static_cast<int>(std::lround(p.x * k)), static_cast<int>(std::lround(p.y * k))};
}

bool Finite(cv::Point2d p) { return std::isfinite(p.x) && std::isfinite(p.y); }

void Flush(cv::Mat& img, std::vector<cv::Point>& run, const Color& c, int thick) {
  if (run.size() >= 2) {
    const cv::Point* pts = run.data();
    const int n = static_cast<int>(run.size());
    cv::polylines(img, &pts, &n, 1, false, Bgr(c), thick, cv::LINE_AA, Theme::kShift);
  }
  run.clear();
}

}  // namespace

void DrawPolyline(cv::Mat& img, std::span<const cv::Point2d> pts, const Color& c, double width_px, bool dashed) {
  if (width_px <= 0.0) return;
  const int thick = std::max(1, static_cast<int>(std::lround(width_px)));
  const cv::Rect2d box(-50.0, -50.0, img.cols + 100.0, img.rows + 100.0);
  std::vector<cv::Point> run;
  constexpr double kDash = 10.0, kGap = 6.0;
  double phase = 0.0;  // distance along the current dash pattern
  for (std::size_t i = 1; i < pts.size(); ++i) {
    cv::Point2d a = pts[i - 1], b = pts[i];
    if (!Finite(a) || !Finite(b)) {
      Flush(img, run, c, thick);
      continue;
    }
    const cv::Point2d a0 = a, b0 = b;
    if (!ClipSegment(a, b, box)) {
      Flush(img, run, c, thick);
      continue;
    }
    if (!dashed) {
      if (a != a0) Flush(img, run, c, thick);
      if (run.empty()) run.push_back(Fixed(a));
      run.push_back(Fixed(b));
      if (b != b0) Flush(img, run, c, thick);
      continue;
    }
    // Dashes: walk the segment, drawing while inside the "on" part of the pattern.
    const double len = cv::norm(b - a);
    double s = 0.0;
    while (s < len) {
      const bool on = phase < kDash;
      const double left = on ? kDash - phase : kDash + kGap - phase;
      const double step = std::min(left, len - s);
      if (on) {
        const cv::Point2d p = a + (b - a) * (s / len), q = a + (b - a) * ((s + step) / len);
        cv::line(img, Fixed(p), Fixed(q), Bgr(c), thick, cv::LINE_AA, Theme::kShift);
      }
      s += step;
      phase += step;
      if (phase >= kDash + kGap) phase = 0.0;
    }
  }
  Flush(img, run, c, thick);
}

void DrawMarker(cv::Mat& img, cv::Point2d p, Marker m, double size_px, const Color& c) {
  if (!Finite(p) || p.x < -size_px - 2 || p.y < -size_px - 2 || p.x > img.cols + size_px + 2 ||
      p.y > img.rows + size_px + 2)
    return;
  const cv::Scalar col = Bgr(c);
  const double r = size_px;
  constexpr double k = 1 << Theme::kShift;
  switch (m) {
    case Marker::kNone:
      return;
    case Marker::kDot:
      cv::circle(img, Fixed(p), static_cast<int>(std::lround(1.2 * k)), col, cv::FILLED, cv::LINE_AA, Theme::kShift);
      return;
    case Marker::kCircle:
      cv::circle(img, Fixed(p), static_cast<int>(std::lround(r * k)), col, cv::FILLED, cv::LINE_AA, Theme::kShift);
      return;
    case Marker::kSquare: {
      const cv::Point2d q[4] = {p + cv::Point2d(-r, -r), p + cv::Point2d(r, -r), p + cv::Point2d(r, r),
                                p + cv::Point2d(-r, r)};
      FillPolygon(img, q, c);
      return;
    }
    case Marker::kTriangle: {
      const cv::Point2d q[3] = {p + cv::Point2d(0, -1.2 * r), p + cv::Point2d(1.1 * r, 0.8 * r),
                                p + cv::Point2d(-1.1 * r, 0.8 * r)};
      FillPolygon(img, q, c);
      return;
    }
    case Marker::kCross:
      cv::line(img, Fixed(p + cv::Point2d(-r, -r)), Fixed(p + cv::Point2d(r, r)), col, 2, cv::LINE_AA, Theme::kShift);
      cv::line(img, Fixed(p + cv::Point2d(-r, r)), Fixed(p + cv::Point2d(r, -r)), col, 2, cv::LINE_AA, Theme::kShift);
      return;
  }
}

void Blend(cv::Mat& img, const cv::Mat& drawn, double alpha) {
  cv::addWeighted(drawn, alpha, img, 1.0 - alpha, 0.0, img);
}

void FillPolygon(cv::Mat& img, std::span<const cv::Point2d> pts, const Color& c) {
  if (pts.size() < 3) return;
  std::vector<cv::Point> q;
  q.reserve(pts.size());
  const cv::Rect2d box(-1e5, -1e5, 2e5 + img.cols, 2e5 + img.rows);
  for (const auto& p : pts) {
    if (!Finite(p)) return;
    q.push_back(Fixed({std::clamp(p.x, box.x, box.x + box.width), std::clamp(p.y, box.y, box.y + box.height)}));
  }
  const cv::Point* ptr = q.data();
  const int n = static_cast<int>(q.size());
  cv::fillPoly(img, &ptr, &n, 1, Bgr(c), cv::LINE_AA, Theme::kShift);
}

}  // namespace libfit::plot::detail

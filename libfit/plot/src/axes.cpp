// Axes: the series adders, the layout (limits, ticks, margins), the frame,
// colour bar, notes and legend. Each kind of series draws itself
// (axes_series.hpp, series_*.cpp).
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "axes_series.hpp"
#include "draw.hpp"
#include "libfit/plot/figure.hpp"

namespace libfit::plot {

using namespace detail;

Axes::Axes() = default;
Axes::~Axes() = default;
Axes::Axes(Axes&&) noexcept = default;
Axes& Axes::operator=(Axes&&) noexcept = default;

Color Axes::NextColor() { return PaletteColor(next_color_++); }

namespace {

void RequireSameSize(std::size_t a, std::size_t b, const char* what) {
  if (a != b) throw std::invalid_argument(std::string("libfit::plot: ") + what + ": arrays differ in length");
}

}  // namespace

void Axes::line(std::span<const double> x, std::span<const double> y, std::string label, Style style) {
  RequireSameSize(x.size(), y.size(), "line");
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kLine;
  s->ops = &kLineOps;
  s->label = std::move(label);
  s->style = style;
  s->color = style.color ? *style.color : NextColor();
  s->x.assign(x.begin(), x.end());
  s->y.assign(y.begin(), y.end());
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!Fin(x[i]) || !Fin(y[i])) ++skipped_;
  series_.push_back(std::move(s));
}

void Axes::scatter(std::span<const double> x, std::span<const double> y, std::string label, Style style) {
  RequireSameSize(x.size(), y.size(), "scatter");
  if (style.marker == Marker::kNone) style.marker = Marker::kCircle;
  style.line_width_px = 0.0;
  line(x, y, std::move(label), style);
  series_.back()->kind = Series::Kind::kScatter;  // same ops as a line
}

void Axes::band(std::span<const double> x, std::span<const double> lo, std::span<const double> hi, std::string label,
                Style style) {
  RequireSameSize(x.size(), lo.size(), "band");
  RequireSameSize(x.size(), hi.size(), "band");
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kBand;
  s->ops = &kBandOps;
  s->label = std::move(label);
  if (style.alpha >= 1.0) style.alpha = 0.25;
  s->style = style;
  s->color = style.color ? *style.color : NextColor();
  s->x.assign(x.begin(), x.end());
  s->y.assign(lo.begin(), lo.end());
  s->y2.assign(hi.begin(), hi.end());
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!Fin(x[i]) || !Fin(lo[i]) || !Fin(hi[i])) ++skipped_;
  series_.push_back(std::move(s));
}

void Axes::errorbars(std::span<const double> x, std::span<const double> lo, std::span<const double> hi,
                     std::string label, Style style) {
  band(x, lo, hi, std::move(label), style);
  series_.back()->kind = Series::Kind::kErrorBars;
  series_.back()->ops = &kErrorBarsOps;
  series_.back()->style.alpha = 1.0;
}

HistogramCounts Axes::histogram(std::span<const double> values, int bins, double lo, double hi, std::string label,
                                Style style) {
  if (bins < 1 || !Fin(lo) || !Fin(hi) || !(hi > lo))
    throw std::invalid_argument("libfit::plot: histogram needs bins >= 1 and a finite range lo < hi");
  HistogramCounts h;
  h.edges.resize(static_cast<std::size_t>(bins) + 1);
  for (int i = 0; i <= bins; ++i) h.edges[static_cast<std::size_t>(i)] = lo + (hi - lo) * i / bins;
  h.counts.assign(static_cast<std::size_t>(bins), 0);
  for (double v : values) {
    if (!Fin(v)) {
      ++h.nonfinite;
      continue;
    }
    if (v < lo) {
      ++h.below;
      continue;
    }
    if (v > hi) {
      ++h.above;
      continue;
    }
    const auto b = std::min(static_cast<std::size_t>((v - lo) / (hi - lo) * bins), h.counts.size() - 1);
    ++h.counts[b];
  }
  skipped_ += h.nonfinite;
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kHistogram;
  s->ops = &kHistogramOps;
  s->label = std::move(label);
  if (style.alpha >= 1.0) style.alpha = 0.3;
  s->style = style;
  s->color = style.color ? *style.color : NextColor();
  s->x = h.edges;
  s->y.assign(h.counts.begin(), h.counts.end());
  series_.push_back(std::move(s));
  return h;
}

void Axes::bars(std::span<const double> x, std::span<const double> height, double width, std::string label,
                Style style) {
  RequireSameSize(x.size(), height.size(), "bars");
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kBars;
  s->ops = &kBarsOps;
  s->label = std::move(label);
  if (style.alpha >= 1.0) style.alpha = 0.85;
  s->style = style;
  s->color = style.color ? *style.color : NextColor();
  s->x.assign(x.begin(), x.end());
  s->y.assign(height.begin(), height.end());
  s->width = width;
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!Fin(x[i]) || !Fin(height[i])) ++skipped_;
  series_.push_back(std::move(s));
}

void Axes::heatmap(const Grid& grid, HeatmapOptions options) {
  if (grid.nx < 2 || grid.ny < 2 || grid.values.size() != static_cast<std::size_t>(grid.nx) * grid.ny ||
      !Fin(grid.x0) || !Fin(grid.x1) || !Fin(grid.y0) || !Fin(grid.y1) || grid.x0 == grid.x1 || grid.y0 == grid.y1)
    throw std::invalid_argument("libfit::plot: heatmap grid needs nx, ny >= 2, nx*ny values and a finite extent");
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kHeatmap;
  s->ops = &kHeatmapOps;
  s->grid = grid;
  s->heat = std::move(options);
  for (double v : grid.values)
    if (!Fin(v)) ++skipped_;
  series_.push_back(std::move(s));
}

void Axes::hline(double y, Style style) {
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kHLine;
  s->ops = &kHLineOps;
  s->style = style;
  s->color = style.color.value_or(Theme::kFrame);
  s->y = {y};
  if (!Fin(y)) ++skipped_;
  series_.push_back(std::move(s));
}

void Axes::vline(double x, Style style) {
  hline(x, style);
  series_.back()->kind = Series::Kind::kVLine;
  series_.back()->ops = &kVLineOps;
  series_.back()->x = {x};
}

void Axes::vspan(double x0, double x1, std::string label, Style style) {
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kVSpan;
  s->ops = &kVSpanOps;
  s->label = std::move(label);
  if (style.alpha >= 1.0) style.alpha = 0.15;
  s->style = style;
  s->color = style.color.value_or(Color{128, 128, 128});
  s->x = {x0, x1};
  if (!Fin(x0) || !Fin(x1)) ++skipped_;
  series_.push_back(std::move(s));
}

void Axes::text(double x, double y, std::string str, std::optional<Color> color) {
  auto s = std::make_unique<Series>();
  s->kind = Series::Kind::kText;
  s->ops = &kTextOps;
  s->color = color.value_or(Theme::kText);
  s->x = {x};
  s->y = {y};
  s->text = std::move(str);
  if (!Fin(x) || !Fin(y)) ++skipped_;
  series_.push_back(std::move(s));
}

void Axes::note(std::string s) {
  std::size_t start = 0;
  while (start <= s.size()) {
    const std::size_t end = s.find('\n', start);
    notes_.push_back(s.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
}

void Axes::set_xticks(std::vector<double> values, std::vector<std::string> labels) {
  RequireSameSize(values.size(), labels.size(), "set_xticks");
  custom_xticks_ = std::move(values);
  custom_xlabels_ = std::move(labels);
}

// ---------------------------------------------------------------- layout

namespace {

int MaxLabelWidth(const Ticks& t) {
  int w = 0;
  for (double v : t.values) w = std::max(w, TextSize(FormatTick(v, t), Theme::kTickScale, Theme::kTickThick).width);
  return w;
}

}  // namespace

void Axes::Layout(const cv::Rect& cell) {
  cell_ = cell;
  SeriesExtent ext;
  for (const auto& sp : series_) sp->ops->extent(*sp, ext);
  Range& xr = ext.x;
  const Range& yr = ext.y;
  const bool zero_base = ext.zero_base, tight = ext.tight, nonneg = ext.nonneg;
  const Series* heat = ext.heat;
  for (double v : custom_xticks_) xr.Add(v);
  const double pad = tight ? 0.0 : 0.04;
  auto [xlo, xhi] = xlim_ ? *xlim_ : (xr.Valid() ? PaddedLimits(xr.lo, xr.hi, pad) : std::pair{0.0, 1.0});
  auto [ylo, yhi] = ylim_ ? *ylim_ : (yr.Valid() ? PaddedLimits(yr.lo, yr.hi, pad) : std::pair{0.0, 1.0});
  if (!ylim_ && zero_base && nonneg && yr.Valid() && yr.lo >= 0.0) {
    ylo = 0.0;
    yhi = yr.hi > 0.0 ? yr.hi * 1.08 : 1.0;
  }
  if (xlo > xhi) std::swap(xlo, xhi);
  if (ylo > yhi) std::swap(ylo, yhi);
  if (xlo == xhi) std::tie(xlo, xhi) = PaddedLimits(xlo, xhi, 0.0);
  if (ylo == yhi) std::tie(ylo, yhi) = PaddedLimits(ylo, yhi, 0.0);

  // Colour limits and colour bar ticks.
  if (heat) {
    Range cr;
    for (double v : heat->grid.values) cr.Add(v);
    cmin_ = heat->heat.cmin.value_or(cr.Valid() ? cr.lo : 0.0);
    cmax_ = heat->heat.cmax.value_or(cr.Valid() ? cr.hi : 1.0);
    if (!(cmax_ > cmin_)) std::tie(cmin_, cmax_) = PaddedLimits(cmin_, cmax_, 0.0);
  }

  // Margins (pixels): title on top, tick labels and axis label below and left,
  // colour bar and outside legend on the right.
  const int tick_h = TextSize("0", Theme::kTickScale, Theme::kTickThick).height;
  const int label_h = TextSize("Ag", Theme::kLabelScale, Theme::kLabelThick).height;
  const int title_h = TextSize("Ag", Theme::kTitleScale, Theme::kTitleThick).height;
  const int top = title_.empty() ? 14 : title_h + 20;
  const int bottom = Theme::kTickLen + 6 + tick_h + (xlabel_.empty() ? 10 : label_h + 18);
  const int h = std::max(40, cell.height - top - bottom);
  int right = 18;
  if (heat) {
    cticks_ = NiceTicks(cmin_, cmax_, std::max(2, h / 55));
    right += 14 + 18 + Theme::kTickLen + 4 + MaxLabelWidth(cticks_) + (heat->heat.colorbar_label.empty() ? 4 : label_h + 14);
  }
  if (legend_loc_ == LegendLoc::kOutsideRight) {
    int w = 0;
    for (const auto& s : series_)
      if (!s->label.empty()) w = std::max(w, TextSize(s->label, Theme::kTickScale, Theme::kTickThick).width);
    if (w > 0) right += w + 62;
  }

  auto left_for = [&](const Ticks& yt) {
    return Theme::kTickLen + 6 + MaxLabelWidth(yt) + (ylabel_.empty() ? 10 : label_h + 16);
  };
  yticks_ = NiceTicks(ylo, yhi, std::max(4, h / 60));
  int left = left_for(yticks_);
  int w = std::max(40, cell.width - left - right);

  if (equal_aspect_) {
    // Widen the range that has fewer data units per pixel so that both match.
    // Pixel spans are size - 1 (the first and last pixel centres map to the limits).
    const double ux = (xhi - xlo) / (w - 1), uy = (yhi - ylo) / (h - 1);
    if (ux > uy) {
      const double c = 0.5 * (ylo + yhi), half = 0.5 * ux * (h - 1);
      ylo = c - half;
      yhi = c + half;
    } else {
      const double c = 0.5 * (xlo + xhi), half = 0.5 * uy * (w - 1);
      xlo = c - half;
      xhi = c + half;
    }
    yticks_ = NiceTicks(ylo, yhi, std::max(4, h / 60));
    const int left2 = left_for(yticks_);
    if (left2 != left) {  // keep the aspect exact with the final width
      left = left2;
      w = std::max(40, cell.width - left - right);
      const double c = 0.5 * (xlo + xhi), half = 0.5 * (yhi - ylo) / (h - 1) * (w - 1);
      xlo = c - half;
      xhi = c + half;
    }
  }

  // X ticks: as many as fit with a label gap of ~3 characters.
  if (custom_xticks_.empty()) {
    int max_count = std::max(2, w / 90);
    for (;;) {
      xticks_ = NiceTicks(xlo, xhi, max_count);
      const int lw = MaxLabelWidth(xticks_) + 24;
      if (max_count <= 2 || static_cast<int>(xticks_.values.size()) * lw <= w) break;
      --max_count;
    }
  } else {
    xticks_ = Ticks{};
    xticks_.values = custom_xticks_;
  }

  plot_ = cv::Rect(cell.x + left, cell.y + top, w, h);
  xmap_ = LinearMap{xlo, xhi, static_cast<double>(plot_.x), static_cast<double>(plot_.x + plot_.width - 1)};
  ymap_ = LinearMap{ylo, yhi, static_cast<double>(plot_.y + plot_.height - 1), static_cast<double>(plot_.y)};
}

// ---------------------------------------------------------------- drawing

namespace {

Color Mix(const Color& a, const Color& b, double t) {
  auto m = [t](std::uint8_t u, std::uint8_t v) {
    return static_cast<std::uint8_t>(std::lround(u + (v - u) * t));
  };
  return {m(a.r, b.r), m(a.g, b.g), m(a.b, b.b)};
}

enum class EntryKind { kLine, kPatch };

}  // namespace

void Axes::Draw(cv::Mat& img) const {
  const cv::Rect area_rect = plot_ & cv::Rect(0, 0, img.cols, img.rows);
  if (area_rect.empty()) return;
  cv::Mat area = img(area_rect);
  // Maps to area-local pixels.
  LocalMap m{xmap_, ymap_};
  m.x.p0 -= area_rect.x;
  m.x.p1 -= area_rect.x;
  m.y.p0 -= area_rect.y;
  m.y.p1 -= area_rect.y;

  if (grid_) {
    // Categorical ticks (custom labels) get no vertical grid lines.
    for (double v : custom_xticks_.empty() ? xticks_.values : std::vector<double>{}) {
      const double px = m.x(v);
      cv::Point2d a{px, 0.0}, b{px, area.rows - 1.0};
      DrawPolyline(area, std::array{a, b}, Theme::kGrid, 1.0, false);
    }
    for (double v : yticks_.values) {
      const double py = m.y(v);
      cv::Point2d a{0.0, py}, b{area.cols - 1.0, py};
      DrawPolyline(area, std::array{a, b}, Theme::kGrid, 1.0, false);
    }
  }

  const SeriesCanvas canvas{area, m, cmin_, cmax_, cticks_};
  for (const auto& sp : series_) sp->ops->draw(*sp, canvas);

  // Frame, ticks, tick labels.
  const cv::Point tl = plot_.tl(), br(plot_.x + plot_.width - 1, plot_.y + plot_.height - 1);
  cv::rectangle(img, tl, br, Bgr(Theme::kFrame), 1, cv::LINE_8);
  for (std::size_t i = 0; i < xticks_.values.size(); ++i) {
    const double px = xmap_(xticks_.values[i]);
    if (px < plot_.x - 0.5 || px > br.x + 0.5) continue;
    const int ix = static_cast<int>(std::lround(px));
    cv::line(img, {ix, br.y}, {ix, br.y + Theme::kTickLen}, Bgr(Theme::kFrame), 1, cv::LINE_8);
    const std::string lab = custom_xlabels_.empty() ? FormatTick(xticks_.values[i], xticks_) : custom_xlabels_[i];
    DrawText(img, lab, {px, br.y + Theme::kTickLen + 5.0}, Theme::kTickScale, Theme::kTickThick, Theme::kText,
             HAlign::kCenter, VAlign::kTop);
  }
  for (double v : yticks_.values) {
    const double py = ymap_(v);
    if (py < plot_.y - 0.5 || py > br.y + 0.5) continue;
    const int iy = static_cast<int>(std::lround(py));
    cv::line(img, {tl.x - Theme::kTickLen, iy}, {tl.x, iy}, Bgr(Theme::kFrame), 1, cv::LINE_8);
    DrawText(img, FormatTick(v, yticks_), {tl.x - Theme::kTickLen - 5.0, py}, Theme::kTickScale, Theme::kTickThick,
             Theme::kText, HAlign::kRight, VAlign::kCenter);
  }

  // Title and axis labels.
  const int tick_h = TextSize("0", Theme::kTickScale, Theme::kTickThick).height;
  DrawText(img, title_, {plot_.x + plot_.width / 2.0, plot_.y - 12.0}, Theme::kTitleScale, Theme::kTitleThick,
           Theme::kText, HAlign::kCenter, VAlign::kBottom);
  DrawText(img, xlabel_, {plot_.x + plot_.width / 2.0, br.y + Theme::kTickLen + 12.0 + tick_h}, Theme::kLabelScale,
           Theme::kLabelThick, Theme::kText, HAlign::kCenter, VAlign::kTop);
  if (!ylabel_.empty()) {
    const int label_h = TextSize("Ag", Theme::kLabelScale, Theme::kLabelThick).height;
    DrawTextVertical(img, ylabel_, {cell_.x + 6.0 + label_h / 2.0, plot_.y + plot_.height / 2.0}, Theme::kLabelScale,
                     Theme::kLabelThick, Theme::kText);
  }

  // Colour bar.
  const Series* heat = nullptr;
  for (const auto& s : series_)
    if (s->kind == Series::Kind::kHeatmap) {
      heat = s.get();
      break;
    }
  int right_edge = br.x;
  if (heat) {
    const cv::Rect bar(br.x + 14, plot_.y, 18, plot_.height);
    const LinearMap cm{cmin_, cmax_, static_cast<double>(bar.y + bar.height - 1), static_cast<double>(bar.y)};
    for (int r = bar.y; r < bar.y + bar.height; ++r) {
      if (r < 0 || r >= img.rows) continue;
      const Color c = MapColor(heat->heat.colormap, (cm.Inverse(r) - cmin_) / (cmax_ - cmin_));
      cv::line(img, {bar.x, r}, {bar.x + bar.width - 1, r}, Bgr(c), 1, cv::LINE_8);
    }
    cv::rectangle(img, bar.tl(), {bar.x + bar.width - 1, bar.y + bar.height - 1}, Bgr(Theme::kFrame), 1, cv::LINE_8);
    int lw = 0;
    for (double v : cticks_.values) {
      const double py = cm(v);
      const int iy = static_cast<int>(std::lround(py));
      const int x = bar.x + bar.width - 1;
      cv::line(img, {x, iy}, {x + Theme::kTickLen, iy}, Bgr(Theme::kFrame), 1, cv::LINE_8);
      const std::string lab = FormatTick(v, cticks_);
      lw = std::max(lw, TextSize(lab, Theme::kTickScale, Theme::kTickThick).width);
      DrawText(img, lab, {x + Theme::kTickLen + 4.0, py}, Theme::kTickScale, Theme::kTickThick, Theme::kText,
               HAlign::kLeft, VAlign::kCenter);
    }
    right_edge = bar.x + bar.width + Theme::kTickLen + 4 + lw;
    if (!heat->heat.colorbar_label.empty()) {
      const int label_h = TextSize("Ag", Theme::kLabelScale, Theme::kLabelThick).height;
      DrawTextVertical(img, heat->heat.colorbar_label, {right_edge + 8.0 + label_h / 2.0, plot_.y + plot_.height / 2.0},
                       Theme::kLabelScale, Theme::kLabelThick, Theme::kText);
      right_edge += label_h + 14;
    }
  }

  // Notes (top-left box).
  const int line_h = TextSize("Ag", Theme::kTickScale, Theme::kTickThick).height + 6;
  cv::Rect note_box;
  if (!notes_.empty()) {
    int w = 0;
    for (const auto& n : notes_) w = std::max(w, TextSize(n, Theme::kTickScale, Theme::kTickThick).width);
    note_box = cv::Rect(plot_.x + 8, plot_.y + 8, w + 16, static_cast<int>(notes_.size()) * line_h + 10);
    const cv::Rect nb = note_box & cv::Rect(0, 0, img.cols, img.rows);
    cv::Mat roi = img(nb);
    cv::Mat white(roi.size(), roi.type(), Bgr(Theme::kBackground));
    Blend(roi, white, 0.85);
    cv::rectangle(img, note_box, Bgr(Color{190, 190, 190}), 1, cv::LINE_8);
    for (std::size_t i = 0; i < notes_.size(); ++i)
      DrawText(img, notes_[i], {note_box.x + 8.0, note_box.y + 5.0 + (i + 0.5) * line_h}, Theme::kTickScale,
               Theme::kTickThick, Theme::kText, HAlign::kLeft, VAlign::kCenter);
  }

  // Legend.
  struct Entry {
    const Series* s;
    EntryKind kind;
  };
  std::vector<Entry> entries;
  for (const auto& s : series_) {
    if (s->label.empty()) continue;
    const bool patch = s->kind == Series::Kind::kBand || s->kind == Series::Kind::kHistogram ||
                       s->kind == Series::Kind::kBars || s->kind == Series::Kind::kVSpan;
    entries.push_back({s.get(), patch ? EntryKind::kPatch : EntryKind::kLine});
  }
  if (entries.empty() || legend_loc_ == LegendLoc::kHidden) return;
  int text_w = 0;
  for (const auto& e : entries) text_w = std::max(text_w, TextSize(e.s->label, Theme::kTickScale, Theme::kTickThick).width);
  constexpr int kSample = 30;
  const cv::Size box_size(10 + kSample + 8 + text_w + 10, static_cast<int>(entries.size()) * line_h + 10);
  std::vector<cv::Point> candidates;
  const int inset = 8;
  const cv::Point ur(br.x - inset - box_size.width, plot_.y + inset), ul(plot_.x + inset, plot_.y + inset),
      lr(br.x - inset - box_size.width, br.y - inset - box_size.height), ll(plot_.x + inset, br.y - inset - box_size.height);
  switch (legend_loc_) {
    case LegendLoc::kUpperRight: candidates = {ur}; break;
    case LegendLoc::kUpperLeft: candidates = {ul}; break;
    case LegendLoc::kLowerLeft: candidates = {ll}; break;
    case LegendLoc::kLowerRight: candidates = {lr}; break;
    case LegendLoc::kOutsideRight: candidates = {cv::Point(right_edge + 16, plot_.y)}; break;
    default: candidates = {ur, ul, lr, ll}; break;
  }
  cv::Point best = candidates.front();
  if (candidates.size() > 1) {
    // The corner that hides the fewest data points (and not the note).
    double best_score = std::numeric_limits<double>::infinity();
    for (const auto& c : candidates) {
      const cv::Rect box(c, box_size);
      double score = (box & note_box).area() > 0 ? 1e9 : 0.0;
      for (const auto& sp : series_) {
        const Series& s = *sp;
        if (s.kind != Series::Kind::kLine && s.kind != Series::Kind::kScatter && s.kind != Series::Kind::kBand &&
            s.kind != Series::Kind::kHistogram && s.kind != Series::Kind::kBars)
          continue;
        const std::size_t n = s.x.size();
        const std::size_t stride = std::max<std::size_t>(1, n / 4000);
        double hits = 0;
        for (std::size_t i = 0; i < n; i += stride) {
          const double yv = s.y[std::min(i, s.y.size() - 1)];
          const double xv = s.kind == Series::Kind::kHistogram ? 0.5 * (s.x[i] + s.x[std::min(i + 1, n - 1)]) : s.x[i];
          const cv::Point2d p(xmap_(xv), ymap_(yv));
          if (Fin(p.x) && Fin(p.y) && box.contains(cv::Point(static_cast<int>(p.x), static_cast<int>(p.y)))) hits += 1;
          if (s.kind == Series::Kind::kBand) {
            const cv::Point2d q(xmap_(xv), ymap_(s.y2[i]));
            if (Fin(q.x) && Fin(q.y) && box.contains(cv::Point(static_cast<int>(q.x), static_cast<int>(q.y)))) hits += 1;
          }
        }
        score += hits * static_cast<double>(stride) / std::max<std::size_t>(1, n);
      }
      if (score < best_score - 1e-12) {
        best_score = score;
        best = c;
      }
    }
  }
  const cv::Rect box(best, box_size);
  const cv::Rect clipped = box & cv::Rect(0, 0, img.cols, img.rows);
  if (clipped.empty()) return;
  {
    cv::Mat roi = img(clipped);
    cv::Mat white(roi.size(), roi.type(), Bgr(Theme::kBackground));
    Blend(roi, white, 0.88);
  }
  cv::rectangle(img, box, Bgr(Color{190, 190, 190}), 1, cv::LINE_8);
  for (std::size_t i = 0; i < entries.size(); ++i) {
    const Series& s = *entries[i].s;
    const double cy = box.y + 5.0 + (i + 0.5) * line_h;
    const double x0 = box.x + 10.0, x1 = x0 + kSample;
    if (entries[i].kind == EntryKind::kPatch) {
      const cv::Point2d q[4] = {{x0, cy - 6}, {x1, cy - 6}, {x1, cy + 6}, {x0, cy + 6}};
      const double a = std::clamp(s.style.alpha * 1.6, 0.25, 1.0);
      FillPolygon(img, q, Mix(Theme::kBackground, s.color, a));
      if (s.kind == Series::Kind::kHistogram)
        DrawPolyline(img, std::array{q[0], q[1], q[2], q[3], q[0]}, s.color, 1.0, false);
    } else {
      const Color c = s.style.alpha < 1.0 ? Mix(Theme::kBackground, s.color, std::max(0.5, s.style.alpha)) : s.color;
      DrawPolyline(img, std::array{cv::Point2d{x0, cy}, cv::Point2d{x1, cy}}, c, s.style.line_width_px, s.style.dashed);
      if (s.style.marker != Marker::kNone)
        DrawMarker(img, {(x0 + x1) / 2, cy}, s.style.marker, std::max(3.0, s.style.marker_size_px), c);
    }
    DrawText(img, s.label, {x1 + 8.0, cy}, Theme::kTickScale, Theme::kTickThick, Theme::kText, HAlign::kLeft,
             VAlign::kCenter);
  }
}

}  // namespace libfit::plot

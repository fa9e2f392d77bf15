#include "libfit/plot/figure.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <stdexcept>

#include "draw.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/error.hpp"

namespace libfit::plot {

using namespace detail;

Figure::Figure(int width_px, int height_px, int rows, int cols)
    : width_(width_px), height_(height_px), rows_(rows), cols_(cols) {
  if (width_px < 100 || height_px < 100 || width_px > 20000 || height_px > 20000 || rows < 1 || cols < 1)
    throw std::invalid_argument("libfit::plot::Figure: size must be 100..20000 px and the grid at least 1 x 1");
}

Axes& Figure::axes(int row, int col, int row_span, int col_span) {
  if (row < 0 || col < 0 || row_span < 1 || col_span < 1 || row + row_span > rows_ || col + col_span > cols_)
    throw std::out_of_range("libfit::plot::Figure::axes: cell outside the grid");
  for (auto& c : cells_)
    if (c->row == row && c->col == col && c->row_span == row_span && c->col_span == col_span) return c->axes;
  cells_.push_back(std::make_unique<Cell>(Cell{row, col, row_span, col_span, Axes{}}));
  return cells_.back()->axes;
}

cv::Mat Figure::Render() {
  cv::Mat img(height_, width_, CV_8UC3, Bgr(Theme::kBackground));
  int top = 4;
  if (!title_.empty()) {
    const int h = TextSize(title_, Theme::kSuptitleScale, Theme::kSuptitleThick).height;
    DrawText(img, title_, {width_ / 2.0, 12.0}, Theme::kSuptitleScale, Theme::kSuptitleThick, Theme::kText,
             HAlign::kCenter, VAlign::kTop);
    top = h + 20;
  }
  constexpr int kPad = 6;  // outer margin
  const double cw = (width_ - 2.0 * kPad) / cols_, ch = (height_ - top - kPad) / static_cast<double>(rows_);
  for (auto& c : cells_) {
    const int x0 = kPad + static_cast<int>(c->col * cw), x1 = kPad + static_cast<int>((c->col + c->col_span) * cw);
    const int y0 = top + static_cast<int>(c->row * ch), y1 = top + static_cast<int>((c->row + c->row_span) * ch);
    c->axes.Layout(cv::Rect(x0, y0, x1 - x0, y1 - y0));
  }
  for (auto& c : cells_) c->axes.Draw(img);
  return img;
}

std::vector<unsigned char> Figure::EncodePng() {
  std::vector<unsigned char> buf;
  if (!cv::imencode(".png", Render(), buf)) throw std::runtime_error("libfit::plot: PNG encoding failed");
  return buf;
}

void Figure::Save(const std::string& path) {
  const std::vector<unsigned char> png = EncodePng();
  io::WriteFileAtomic(path, std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
}

std::size_t Figure::skipped_points() const {
  std::size_t n = 0;
  for (const auto& c : cells_) n += c->axes.skipped_points();
  return n;
}

}  // namespace libfit::plot

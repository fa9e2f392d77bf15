#include "libfit/plot/color.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>

namespace libfit::plot {

Color PaletteColor(int i) noexcept {
  static constexpr std::array<Color, 10> kTab10 = {{{31, 119, 180},
                                                    {255, 127, 14},
                                                    {44, 160, 44},
                                                    {214, 39, 40},
                                                    {148, 103, 189},
                                                    {140, 86, 75},
                                                    {227, 119, 194},
                                                    {127, 127, 127},
                                                    {188, 189, 34},
                                                    {23, 190, 207}}};
  const int n = static_cast<int>(kTab10.size());
  return kTab10[static_cast<std::size_t>(((i % n) + n) % n)];
}

namespace {

// 256-entry table from OpenCV's own colour maps (same data as matplotlib's).
struct Lut {
  std::array<Color, 256> c;
  explicit Lut(int cv_map) {
    cv::Mat ramp(1, 256, CV_8UC1), out;
    for (int i = 0; i < 256; ++i) ramp.at<unsigned char>(0, i) = static_cast<unsigned char>(i);
    cv::applyColorMap(ramp, out, cv_map);
    for (int i = 0; i < 256; ++i) {
      const cv::Vec3b bgr = out.at<cv::Vec3b>(0, i);
      c[static_cast<std::size_t>(i)] = Color{bgr[2], bgr[1], bgr[0]};
    }
  }
};

}  // namespace

Color MapColor(Colormap map, double t) noexcept {
  if (std::isnan(t)) return Color{160, 160, 160};
  static const Lut viridis(cv::COLORMAP_VIRIDIS), inferno(cv::COLORMAP_INFERNO), cividis(cv::COLORMAP_CIVIDIS);
  const Lut& lut = map == Colormap::kInferno ? inferno : map == Colormap::kCividis ? cividis : viridis;
  const int i = static_cast<int>(std::lround(std::clamp(t, 0.0, 1.0) * 255.0));
  return lut.c[static_cast<std::size_t>(i)];
}

}  // namespace libfit::plot

// Rendering checks that do not rely on snapshots: the PNG decodes with the
// expected size, a known line lights exactly the pixels where it should,
// non-finite points are skipped and counted, fills stay inside their region.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "libfit/io/error.hpp"
#include "libfit/plot/figure.hpp"

namespace libfit::plot {
namespace {

namespace fs = std::filesystem;

bool IsBackground(const cv::Vec3b& p) { return p[0] > 245 && p[1] > 245 && p[2] > 245; }

fs::path TempDir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("libfit_plot_" + name + "_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

// Interior of the plot area, away from the frame by margin px.
cv::Rect Interior(const Axes& ax, int margin) {
  const cv::Rect r = ax.plot_rect();
  return {r.x + margin, r.y + margin, r.width - 2 * margin, r.height - 2 * margin};
}

TEST(Figure, PngDecodesWithExpectedSize) {
  Figure fig(1200, 800);
  Axes& ax = fig.axes();
  const std::vector<double> x{0, 1, 2}, y{0, 1, 4};
  ax.line(x, y, "y = x^2");
  ax.set_xlabel("x (mm)");
  ax.set_ylabel("y (mm)");
  const fs::path dir = TempDir("decode");
  const std::string path = (dir / "a.png").string();
  fig.Save(path);
  const cv::Mat img = cv::imread(path, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1200);
  EXPECT_EQ(img.rows, 800);
  // No temporary file left beside it.
  int files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  fs::remove_all(dir);
}

TEST(Figure, DataToPixelMapping) {
  Figure fig(1200, 800);
  Axes& ax = fig.axes();
  ax.set_xlim(-5, 15);
  ax.set_ylim(100, 200);
  const std::vector<double> x{0, 1}, y{150, 160};
  ax.line(x, y);
  fig.Render();
  const cv::Rect r = ax.plot_rect();
  EXPECT_GT(r.width, 900);  // the plot uses most of a 1200 px figure
  EXPECT_GT(r.height, 600);
  EXPECT_DOUBLE_EQ(ax.x_map()(-5), r.x);
  EXPECT_DOUBLE_EQ(ax.x_map()(15), r.x + r.width - 1);
  EXPECT_DOUBLE_EQ(ax.y_map()(100), r.y + r.height - 1);  // y grows upwards
  EXPECT_DOUBLE_EQ(ax.y_map()(200), r.y);
  EXPECT_NEAR(ax.x_map()(5), r.x + (r.width - 1) * 0.5, 1e-9);
  // Ticks fall inside the limits at 1-2-5 steps.
  for (double v : ax.x_ticks().values) {
    EXPECT_GE(v, -5);
    EXPECT_LE(v, 15);
  }
  EXPECT_GE(ax.y_ticks().values.size(), 4u);
}

// A line from (0, 2.5) to (10, 7.5) on [0,10]^2 with the grid off: every lit
// pixel inside the plot area lies within 2 px of the ideal line, and every
// column of the area has lit pixels on it.
TEST(Figure, KnownLineLightsExactlyItsPixels) {
  Figure fig(1200, 800);
  Axes& ax = fig.axes();
  ax.set_grid(false);
  ax.set_xlim(0, 10);
  ax.set_ylim(0, 10);
  const std::vector<double> x{0, 10}, y{2.5, 7.5};
  ax.line(x, y, "", Style{.color = Color{214, 39, 40}, .line_width_px = 2});
  const cv::Mat img = fig.Render();
  const cv::Rect in = Interior(ax, 3);
  const LinearMap& mx = ax.x_map();
  const LinearMap& my = ax.y_map();
  const cv::Point2d a(mx(0), my(2.5)), b(mx(10), my(7.5));
  const cv::Point2d d = (b - a) / cv::norm(b - a);
  int lit = 0;
  for (int r = in.y; r < in.y + in.height; ++r)
    for (int c = in.x; c < in.x + in.width; ++c) {
      if (IsBackground(img.at<cv::Vec3b>(r, c))) continue;
      ++lit;
      const cv::Point2d p(c - a.x, r - a.y);
      const double dist = std::fabs(p.x * d.y - p.y * d.x);
      // Half the 2 px width plus up to 1.5 px of antialiasing fringe.
      EXPECT_LE(dist, 2.5) << "stray pixel at " << c << "," << r;
    }
  EXPECT_GT(lit, in.width);  // the line is about 2 px thick
  for (int c = in.x; c < in.x + in.width; ++c) {
    const double row = my(2.5 + 5.0 * mx.Inverse(c) / 10.0);
    const cv::Vec3b p = img.at<cv::Vec3b>(static_cast<int>(std::lround(row)), c);
    EXPECT_FALSE(IsBackground(p)) << "gap at column " << c;
    EXPECT_GT(p[2], p[0] + 40) << "not the line's red at column " << c;  // BGR
  }
}

TEST(Figure, NonFinitePointsAreSkippedAndCounted) {
  Figure fig(1200, 800);
  Axes& ax = fig.axes();
  ax.set_grid(false);
  ax.set_xlim(0, 10);
  ax.set_ylim(0, 10);
  std::vector<double> x, y;
  for (int i = 0; i <= 10; ++i) {
    x.push_back(i);
    y.push_back(5.0);
  }
  y[5] = std::nan("");
  x[8] = INFINITY;  // breaks segments 7-8 and 8-9
  ax.line(x, y);
  const std::vector<double> sx{1, std::nan(""), 3}, sy{1, 2, -INFINITY};
  ax.scatter(sx, sy);
  EXPECT_EQ(ax.skipped_points(), 4u);
  EXPECT_EQ(fig.skipped_points(), 4u);
  const cv::Mat img = fig.Render();
  const int row = static_cast<int>(std::lround(ax.y_map()(5.0)));
  auto lit_at = [&](double xv) {
    const int c = static_cast<int>(std::lround(ax.x_map()(xv)));
    return !IsBackground(img.at<cv::Vec3b>(row, c));
  };
  EXPECT_TRUE(lit_at(2.0));
  EXPECT_TRUE(lit_at(3.8));
  EXPECT_FALSE(lit_at(4.2));  // segments 4-5 and 5-6 dropped: NaN at x = 5
  EXPECT_FALSE(lit_at(5.0));
  EXPECT_FALSE(lit_at(5.8));
  EXPECT_TRUE(lit_at(6.5));
  EXPECT_FALSE(lit_at(7.3));  // segments 7-8 and 8-9 dropped: inf at index 8
  EXPECT_FALSE(lit_at(8.5));
  EXPECT_TRUE(lit_at(9.5));
  // Nothing lit far from y = 5 except the one finite scatter point at (1, 1).
  const cv::Rect in = Interior(ax, 3);
  const cv::Point2d dot(ax.x_map()(1), ax.y_map()(1));
  for (int r = in.y; r < in.y + in.height; ++r)
    for (int c = in.x; c < in.x + in.width; ++c) {
      if (IsBackground(img.at<cv::Vec3b>(r, c))) continue;
      const bool on_line = std::abs(r - row) <= 2;
      const bool on_dot = std::hypot(c - dot.x, r - dot.y) <= 6.0;
      EXPECT_TRUE(on_line || on_dot) << c << "," << r;
    }
}

TEST(Figure, HugeCoordinatesAreClippedNotWrapped) {
  Figure fig(800, 600);
  Axes& ax = fig.axes();
  ax.set_grid(false);
  ax.set_xlim(0, 1);
  ax.set_ylim(0, 1);
  const std::vector<double> x{0.5, 0.5}, y{0.5, 1e200};  // vertical line shooting up and out
  ax.line(x, y);
  const cv::Mat img = fig.Render();
  const int c = static_cast<int>(std::lround(ax.x_map()(0.5)));
  const cv::Rect in = Interior(ax, 3);
  EXPECT_FALSE(IsBackground(img.at<cv::Vec3b>(in.y + 2, c)));                 // reaches the top
  EXPECT_TRUE(IsBackground(img.at<cv::Vec3b>(in.y + in.height - 5, c)));      // not below 0.5
  EXPECT_TRUE(IsBackground(img.at<cv::Vec3b>(in.y + in.height / 4, in.x + 10)));
}

TEST(Figure, BandFillsOnlyBetweenItsBounds) {
  Figure fig(1000, 700);
  Axes& ax = fig.axes();
  ax.set_grid(false);
  ax.set_xlim(0, 10);
  ax.set_ylim(0, 10);
  const std::vector<double> x{1, 9}, lo{3, 3}, hi{6, 6};
  ax.band(x, lo, hi, "", Style{.color = Color{0, 0, 255}});
  const cv::Mat img = fig.Render();
  auto px = [&](double xv, double yv) {
    return img.at<cv::Vec3b>(static_cast<int>(std::lround(ax.y_map()(yv))), static_cast<int>(std::lround(ax.x_map()(xv))));
  };
  const cv::Vec3b inside = px(5, 4.5);
  EXPECT_FALSE(IsBackground(inside));
  EXPECT_GT(inside[0], inside[2] + 30);  // blue tint (BGR), translucent
  EXPECT_GT(inside[2], 100);             // not opaque
  EXPECT_TRUE(IsBackground(px(5, 7)));
  EXPECT_TRUE(IsBackground(px(5, 2)));
  EXPECT_TRUE(IsBackground(px(0.5, 4.5)));
  EXPECT_TRUE(IsBackground(px(9.5, 4.5)));
}

TEST(Figure, HistogramCountsAndRanges) {
  Figure fig(800, 600);
  Axes& ax = fig.axes();
  const std::vector<double> v{0.05, 0.15, 0.15, 0.95, 1.0, -0.1, 2.0, std::nan("")};
  const HistogramCounts h = ax.histogram(v, 10, 0.0, 1.0, "h");
  ASSERT_EQ(h.counts.size(), 10u);
  EXPECT_EQ(h.counts[0], 1u);
  EXPECT_EQ(h.counts[1], 2u);
  EXPECT_EQ(h.counts[9], 2u);  // 0.95 and the upper edge 1.0
  EXPECT_EQ(h.below, 1u);
  EXPECT_EQ(h.above, 1u);
  EXPECT_EQ(h.nonfinite, 1u);
  EXPECT_EQ(ax.skipped_points(), 1u);
  EXPECT_DOUBLE_EQ(h.edges[3], 0.3);
  fig.Render();
  EXPECT_DOUBLE_EQ(ax.y_map().d0, 0.0);  // counts start at zero
  EXPECT_THROW(ax.histogram(v, 0, 0, 1), std::invalid_argument);
}

TEST(Figure, HeatmapColoursFollowTheColourMap) {
  Figure fig(1000, 700);
  Axes& ax = fig.axes();
  Grid g{0, 10, 0, 5, 11, 6, {}};
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i) g.values.push_back(i);  // value = x
  g.values[static_cast<std::size_t>(3 * g.nx + 7)] = std::nan("");
  HeatmapOptions opt;
  opt.colorbar_label = "dz (mm)";
  opt.contours = false;
  ax.heatmap(g, opt);
  EXPECT_EQ(ax.skipped_points(), 1u);
  const cv::Mat img = fig.Render();
  auto at = [&](double xv, double yv) {
    return img.at<cv::Vec3b>(static_cast<int>(std::lround(ax.y_map()(yv))), static_cast<int>(std::lround(ax.x_map()(xv))));
  };
  auto near = [](const cv::Vec3b& p, const Color& c) {
    return std::abs(p[2] - c.r) <= 6 && std::abs(p[1] - c.g) <= 6 && std::abs(p[0] - c.b) <= 6;
  };
  EXPECT_TRUE(near(at(2.0, 1.0), MapColor(Colormap::kViridis, 0.2)));
  EXPECT_TRUE(near(at(9.0, 4.0), MapColor(Colormap::kViridis, 0.9)));
  const cv::Vec3b hole = at(7.0, 3.0);  // the NaN node: neutral grey, not a colour of the map
  EXPECT_EQ(hole[0], hole[1]);
  EXPECT_EQ(hole[1], hole[2]);
  // Colour bar right of the plot: top is the map's top colour.
  const cv::Rect r = ax.plot_rect();
  EXPECT_TRUE(near(img.at<cv::Vec3b>(r.y + 2, r.x + r.width + 14 + 9), MapColor(Colormap::kViridis, 1.0)));
  EXPECT_TRUE(near(img.at<cv::Vec3b>(r.y + r.height - 3, r.x + r.width + 14 + 9), MapColor(Colormap::kViridis, 0.0)));
}

TEST(Figure, EqualAspectGivesEqualScales) {
  Figure fig(1200, 800);
  Axes& ax = fig.axes();
  ax.set_equal_aspect(true);
  const std::vector<double> x{0, 1000}, y{0, 100};
  ax.line(x, y);
  fig.Render();
  const double ux = (ax.x_map().d1 - ax.x_map().d0) / (ax.x_map().p1 - ax.x_map().p0);
  const double uy = (ax.y_map().d1 - ax.y_map().d0) / (ax.y_map().p0 - ax.y_map().p1);
  EXPECT_NEAR(ux / uy, 1.0, 1e-9);
  EXPECT_LE(ax.x_map().d0, 0.0);
  EXPECT_GE(ax.x_map().d1, 1000.0);
}

TEST(Figure, SaveIsAtomic) {
  const fs::path dir = TempDir("atomic");
  const std::string path = (dir / "keep.png").string();
  { std::ofstream(path) << "old"; }
  Figure fig(200, 150);
  fig.axes();
  EXPECT_THROW(fig.Save((dir / "missing" / "x.png").string()), libfit::io::InputError);
  EXPECT_FALSE(fs::exists(dir / "missing"));
  fig.Save(path);  // replaces the old file in one rename
  const cv::Mat img = cv::imread(path);
  EXPECT_EQ(img.cols, 200);
  fs::remove_all(dir);
}

TEST(Figure, GridCellsAndArgumentChecks) {
  Figure fig(1200, 800, 2, 2);
  Axes& a = fig.axes(0, 0);
  EXPECT_EQ(&a, &fig.axes(0, 0));
  Axes& wide = fig.axes(1, 0, 1, 2);
  const std::vector<double> x{0, 1}, y{0, 1}, bad{0};
  a.line(x, y);
  wide.line(x, y);
  fig.Render();
  EXPECT_LT(a.plot_rect().br().x, 620);
  EXPECT_GT(wide.plot_rect().width, 900);
  EXPECT_GT(wide.plot_rect().y, a.plot_rect().br().y);
  EXPECT_THROW(fig.axes(2, 0), std::out_of_range);
  EXPECT_THROW(a.line(x, bad), std::invalid_argument);
  EXPECT_THROW(Figure(10, 10), std::invalid_argument);
}

}  // namespace
}  // namespace libfit::plot

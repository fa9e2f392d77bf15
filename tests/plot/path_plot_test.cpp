// The interp path plot: from plain data, and (when libfit::interp is built)
// from a real program run with both methods.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "libfit/plot/path_plot.hpp"
#include "libfit/plot/from_interp.hpp"

namespace libfit::plot {
namespace {

namespace fs = std::filesystem;

bool IsBackground(const cv::Vec3b& p) { return p[0] > 245 && p[1] > 245 && p[2] > 245; }

TEST(PathPlot, PlainDataRendersAllThreePanels) {
  PathPlotData d;
  d.programmed_x_mm = {{0, 100}, {100, 100}};
  d.programmed_y_mm = {{0, 0}, {0, 100}};
  PathTrace t;
  t.name = "dual";
  for (int i = 0; i <= 200; ++i) {
    const double s = i / 200.0 * 200.0;
    t.t_s.push_back(i * 0.01);
    t.x_mm.push_back(std::min(s, 100.0));
    t.y_mm.push_back(std::max(0.0, s - 100.0));
    t.err_mm.push_back(i == 50 ? std::nan("") : 0.0);
  }
  d.traces.push_back(t);
  d.overlap_windows_s = {{0.9, 1.1}};
  Figure fig = RenderPathPlot(d);
  const cv::Mat img = fig.Render();
  EXPECT_EQ(img.cols, 1200);
  EXPECT_EQ(img.rows, 800);
  EXPECT_EQ(fig.skipped_points(), 1u);
  // (b) zooms on the end of the first programmed segment, the corner (100, 0).
  const Axes& zoom = fig.axes(0, 1);
  EXPECT_NEAR(0.5 * (zoom.x_map().d0 + zoom.x_map().d1), 100.0, 1e-9);
  EXPECT_NEAR(0.5 * (zoom.y_map().d0 + zoom.y_map().d1), 0.0, 1e-9);
  EXPECT_LT(zoom.x_map().d1 - zoom.x_map().d0, 50.0);
  // The corner is drawn in (b): the pixel at (100, 0) is lit.
  const cv::Vec3b c = img.at<cv::Vec3b>(static_cast<int>(std::lround(zoom.y_map()(0.0))),
                                        static_cast<int>(std::lround(zoom.x_map()(100.0))));
  EXPECT_FALSE(IsBackground(c));
}

// LP - CP - LP on a SCARA (links 600/600/300), acc = dec = overlap so that the
// single method runs too.
interp::Program CornerProgram() {
  interp::Program p;
  p.robot.type = interp::RobotType::kScara;
  p.robot.link_mm = {600, 600, 300};
  p.robot.elbow = 1;
  p.sample_time_s = 0.001;
  p.start = {800, -300, 90, 0};
  auto seg = [](interp::SegmentType ty, double x, double y) {
    interp::SegmentSpec s;
    s.type = ty;
    s.to = {x, y, 90, 0};
    s.speed_mm_s = 500;
    s.acc_s = s.dec_s = s.overlap_s = 0.2;
    return s;
  };
  p.segments.push_back(seg(interp::SegmentType::kLp, 800, 100));
  interp::SegmentSpec cp = seg(interp::SegmentType::kCp, 600, 300);
  cp.via_x_mm = 600 + 200 * std::cos(M_PI / 4);
  cp.via_y_mm = 100 + 200 * std::sin(M_PI / 4);
  p.segments.push_back(cp);
  p.segments.push_back(seg(interp::SegmentType::kLp, 200, 300));
  return p;
}

TEST(InterpPlot, BothMethodsWithWindowsAndErrors) {
  std::string notes;
  const PathPlotData d = MakePathPlotData(CornerProgram(), &notes);
  ASSERT_EQ(d.traces.size(), 2u) << notes;
  EXPECT_EQ(d.traces[0].name, "single");
  EXPECT_EQ(d.traces[1].name, "dual");
  EXPECT_EQ(d.programmed_x_mm.size(), 3u);
  EXPECT_EQ(d.overlap_windows_s.size(), 2u);  // two junctions
  // Dual: on the programmed geometry outside the overlap windows.
  const PathTrace& dual = d.traces[1];
  double max_outside = 0.0, max_single = 0.0;
  for (std::size_t i = 0; i < dual.t_s.size(); ++i) {
    bool inside = false;
    for (const auto& [a, b] : d.overlap_windows_s) inside = inside || (dual.t_s[i] >= a - 1e-9 && dual.t_s[i] <= b + 1e-9);
    if (!inside) max_outside = std::max(max_outside, std::fabs(dual.err_mm[i]));
  }
  for (double e : d.traces[0].err_mm) max_single = std::max(max_single, std::fabs(e));
  EXPECT_LE(max_outside, 1e-6);
  EXPECT_GT(max_single, 1.0);  // the conventional method leaves the path
  // The trace's own error agrees with an independent distance: LP1 is the line x = 800.
  for (std::size_t i = 0; i < dual.t_s.size() && dual.y_mm[i] < 0.0; ++i)
    EXPECT_NEAR(std::fabs(dual.err_mm[i]), std::fabs(dual.x_mm[i] - 800.0), 1e-9);

  std::ostringstream png;
  WriteInterpPlot(CornerProgram(), png, "corner test");
  const std::string bytes = png.str();
  const cv::Mat img = cv::imdecode(std::vector<unsigned char>(bytes.begin(), bytes.end()), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1200);
  EXPECT_EQ(img.rows, 800);
  const fs::path gallery = fs::path(LIBFIT_BINARY_DIR) / "plot-gallery";
  fs::create_directories(gallery);
  std::ofstream(gallery / "interp_corner.png", std::ios::binary) << bytes;
}

TEST(InterpPlot, SingleLeftOutWhenItCannotRun) {
  interp::Program p = CornerProgram();
  p.segments[0].overlap_s = 0.1;  // single needs acc = dec = overlap
  std::string notes;
  const PathPlotData d = MakePathPlotData(p, &notes);
  ASSERT_EQ(d.traces.size(), 1u);
  EXPECT_EQ(d.traces[0].name, "dual");
  EXPECT_NE(notes.find("single"), std::string::npos);
}

}  // namespace
}  // namespace libfit::plot

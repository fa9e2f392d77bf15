// The fit plots from plain data: every figure renders and decodes at the
// requested size, files are written atomically, binned profiles (the
// diagnosis's bins, fit::BinResidual) are exact.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "libfit/fit/binned.hpp"
#include "libfit/io/error.hpp"
#include "libfit/plot/fit_plots.hpp"
#include "libfit/plot/from_fit.hpp"
#include "libfit/plot/labels.hpp"
#include "synthetic.hpp"

namespace libfit::plot {
namespace {

namespace fs = std::filesystem;

TEST(Profile, CategoricalBinsAreExact) {
  const std::vector<double> x{1, 1, 1, 2, 2, 3};
  const std::vector<double> r{1, 2, 3, 10, 20, 5};  // the single point at x = 3 is left out of the plot
  const fit::BinnedResidual b = fit::BinResidual(x, r, 12);
  ASSERT_EQ(b.bins.size(), 3u);
  EXPECT_EQ(b.bins[2].n, 1);
  EXPECT_TRUE(std::isnan(b.bins[2].se_mm));
  const BinnedProfile p = MakeProfile(b);
  EXPECT_TRUE(p.categorical);
  ASSERT_EQ(p.center.size(), 2u);
  EXPECT_DOUBLE_EQ(p.center[0], 1);
  EXPECT_DOUBLE_EQ(p.mean[0], 2);
  EXPECT_DOUBLE_EQ(p.hi[0] - p.mean[0], 2.0 * 1.0 / std::sqrt(3.0));  // sd 1, n 3
  EXPECT_DOUBLE_EQ(p.mean[1], 15);
  EXPECT_DOUBLE_EQ(p.mean[1] - p.lo[1], 2.0 * std::sqrt(50.0) / std::sqrt(2.0));
  EXPECT_EQ(p.count[1], 2);
}

TEST(Profile, ContinuousBinsFollowALinearTrend) {
  std::vector<double> x, r;
  for (int i = 0; i < 1000; ++i) {
    x.push_back(i * 0.01);
    r.push_back(3.0 * x.back() + 1.0);
  }
  x.push_back(std::nan(""));
  r.push_back(0.0);
  const fit::BinnedResidual bins = fit::BinResidual(x, r, 10);  // equal-count bins
  EXPECT_EQ(bins.groups, 1000);
  EXPECT_EQ(bins.levels, 1000);
  const BinnedProfile p = MakeProfile(bins);
  EXPECT_FALSE(p.categorical);
  ASSERT_EQ(p.center.size(), 10u);
  for (std::size_t b = 0; b < 10; ++b) {
    EXPECT_NEAR(p.mean[b], 3.0 * p.center[b] + 1.0, 1e-9);  // linear: bin mean = line at bin centroid
    EXPECT_EQ(p.count[b], 100);
    EXPECT_DOUBLE_EQ(bins.bins[b].lo, 0.01 * (100.0 * static_cast<double>(b)));
  }
}

TEST(Labels, UnitsFromNames) {
  EXPECT_EQ(ChannelLabel("x_mm"), "x (mm)");
  EXPECT_EQ(ChannelLabel("theta_deg"), "theta (deg)");
  EXPECT_EQ(ChannelLabel("t_s"), "time (s)");
  EXPECT_EQ(ChannelLabel("T_mm:velocity"), "T velocity (mm/s)");
  EXPECT_EQ(ChannelLabel("x_mm:direction"), "x direction of motion (-1, 0, +1)");
  EXPECT_EQ(ChannelLabel("arm"), "arm");
  EXPECT_EQ(SafeFileName("T_mm:velocity"), "T_mm_velocity");
  EXPECT_EQ(SafeFileName("../x"), ".._x");
}

TEST(FitPlots, RenderEveryFigureAtTheRequestedSize) {
  FitPlotData d = test::SyntheticFitPlotData(7);
  d.residual_after_mm[3] = std::nan("");
  const auto plots = RenderFitPlots(d, 1200, 800);
  // 4 channels + histogram + 3 surfaces + stations.
  ASSERT_EQ(plots.size(), 9u);
  const fs::path gallery = fs::path(LIBFIT_BINARY_DIR) / "plot-gallery";
  fs::create_directories(gallery);
  for (const auto& p : plots) {
    const cv::Mat img = cv::imdecode(p.png, cv::IMREAD_COLOR);
    ASSERT_FALSE(img.empty()) << p.info.file;
    EXPECT_EQ(img.cols, 1200);
    EXPECT_EQ(img.rows, 800);
    EXPECT_FALSE(p.info.caption.empty());
    std::ofstream(gallery / p.info.file, std::ios::binary).write(reinterpret_cast<const char*>(p.png.data()),
                                                                  static_cast<std::streamsize>(p.png.size()));
  }
  EXPECT_EQ(plots[0].info.file, "residual_x_mm.png");
  // The NaN residual is counted once in each residual figure (not drawn), and in the histogram.
  EXPECT_EQ(plots[0].info.skipped_points, 1u);
  EXPECT_EQ(plots[4].info.file, "residual_histogram.png");
  EXPECT_EQ(plots[4].info.skipped_points, 1u);
  EXPECT_EQ(plots[5].info.file, "dz_surface_theta_0.0.png");
}

TEST(FitPlots, WriteCreatesTheDirectoryAndRefusesAFile) {
  const fs::path dir = fs::temp_directory_path() / ("libfit_fitplots_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  FitPlotData d = test::SyntheticFitPlotData(3, 1);
  d.surfaces.resize(1);
  const auto files = WriteFitPlots(d, (dir / "plots").string());
  EXPECT_EQ(files.size(), 7u);
  for (const auto& f : files) EXPECT_TRUE(fs::exists(dir / "plots" / f.file)) << f.file;
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir / "plots")) ++n;
  EXPECT_EQ(n, 7);  // no temporaries left
  { std::ofstream(dir / "afile") << "x"; }
  EXPECT_THROW(WriteFitPlots(d, (dir / "afile").string()), libfit::io::InputError);
  fs::remove_all(dir);
}

TEST(FitPlots, MismatchedChannelLengthIsRefused) {
  FitPlotData d = test::SyntheticFitPlotData(3);
  d.channels[0].values.pop_back();
  EXPECT_THROW(RenderFitPlots(d), std::invalid_argument);
}

}  // namespace
}  // namespace libfit::plot

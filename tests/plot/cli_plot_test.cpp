// The CLI's plot outputs end to end: `deflect interp --plot`, `deflect fit
// --plots --html` on bundled data; failures leave no file behind.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace {

namespace fs = std::filesystem;
const std::string kDeflect = std::string(LIBFIT_BINARY_DIR) + "/apps/deflect";
const std::string kData = std::string(LIBFIT_SOURCE_DIR) + "/data";

class CliPlot : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(LIBFIT_BINARY_DIR) /
           ("cli_plot_test_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  int Run(const std::string& args) {
    const std::string cmd = kDeflect + " " + args + " > '" + (dir_ / "stdout.txt").string() + "' 2> '" +
                            (dir_ / "stderr.txt").string() + "'";
    const int rc = std::system(cmd.c_str());
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  std::string Read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  std::string P(const std::string& name) { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(CliPlot, InterpPlotOfThePaperPath) {
  ASSERT_EQ(Run("interp " + kData + "/paths/paper_lp_cp.json --method dual --out " + P("traj.csv") + " --plot " + P("path.png")), 0)
      << Read(dir_ / "stderr.txt");
  const cv::Mat img = cv::imread(P("path.png"), cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 1200);
  EXPECT_EQ(img.rows, 800);
  EXPECT_TRUE(fs::exists(dir_ / "traj.csv"));
}

TEST_F(CliPlot, InterpBadPathLeavesNoPlot) {
  { std::ofstream(dir_ / "bad.json") << R"({"robot": {"type": "scara", "link_mm": [1, 2]}, "start": {}})"; }
  EXPECT_EQ(Run("interp " + P("bad.json") + " --out " + P("traj.csv") + " --plot " + P("path.png")), 2);
  EXPECT_FALSE(fs::exists(dir_ / "path.png"));
  EXPECT_FALSE(fs::exists(dir_ / "traj.csv"));
}

TEST_F(CliPlot, FitPlotsAndHtmlReport) {
  ASSERT_EQ(Run("fit " + kData + "/xcubed/log.csv --out " + P("comp.json") + " --report " + P("report.json") +
                " --plots " + P("plots") + " --html " + P("report.html") + " --quiet"),
            0)
      << Read(dir_ / "stderr.txt");
  int pngs = 0;
  bool histogram = false, surface = false, stations = false, residual_x = false;
  for (const auto& e : fs::directory_iterator(dir_ / "plots")) {
    const std::string name = e.path().filename().string();
    ASSERT_EQ(e.path().extension(), ".png") << name;  // nothing else, no temporaries
    const cv::Mat img = cv::imread(e.path().string(), cv::IMREAD_COLOR);
    EXPECT_EQ(img.cols, 1200) << name;
    EXPECT_EQ(img.rows, 800) << name;
    histogram |= name == "residual_histogram.png";
    surface |= name.rfind("dz_surface_theta_", 0) == 0;
    stations |= name == "registration_stations.png";
    residual_x |= name == "residual_x_mm.png";
    ++pngs;
  }
  EXPECT_TRUE(histogram && surface && stations && residual_x);
  const std::string html = Read(dir_ / "report.html");
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  std::size_t imgs = 0;
  for (std::size_t p = html.find("src=\"data:image/png;base64,"); p != std::string::npos;
       p = html.find("src=\"data:image/png;base64,", p + 1))
    ++imgs;
  EXPECT_EQ(imgs, static_cast<std::size_t>(pngs));
  EXPECT_NE(html.find("deflect-report/1"), std::string::npos);
}

TEST_F(CliPlot, FitHtmlIntoMissingDirectoryWritesNothing) {
  EXPECT_EQ(Run("fit " + kData + "/clean/log.csv --out " + P("comp.json") + " --report " + P("report.json") +
                " --html " + P("missing/report.html") + " --quiet"),
            2);
  EXPECT_FALSE(fs::exists(dir_ / "comp.json"));
  EXPECT_FALSE(fs::exists(dir_ / "report.json"));
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir_)) ++n;
  EXPECT_EQ(n, 2);  // stdout.txt, stderr.txt
}

}  // namespace

// Glue from a fit result to the plot data, on a hand-built problem and fit
// results: groups, channels, directions, surface values (against the model
// evaluated independently per basis function) and station residuals.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "libfit/plot/from_fit.hpp"

namespace libfit::plot {
namespace {

struct Case {
  fit::FitProblem problem;
  fit::FitResult baseline, final_fit;
};

Case MakeCase() {
  Case c;
  auto& p = c.problem;
  p.sessions = {"a.csv"};
  p.stations = {{0, 0, "a.csv#0"}, {0, 1, "a.csv#1"}};
  p.channel_names = {"t_s", "z_mm", "x_mm", "theta_deg", "T_mm", "comp_mm", "station", "payload_kg"};
  const double thetas[4] = {0.0, 90.0, 180.0, 360.2};  // 360.2 is the 0 direction again
  int g = 0;
  for (double th : thetas)
    for (double z : {100.0, 500.0})
      for (double x : {0.0, 700.0, 1400.0}) {
        fit::DwellGroup gr;
        gr.station = g % 2;
        gr.z_mm = z;
        gr.x_mm = x;
        gr.theta_deg = th;
        gr.t_s = g;
        p.groups.push_back(gr);
        for (double v : {double(g), z, x, th, 0.0, 0.0, double(g % 2), 5.0 * (g % 3)}) p.channels.push_back(v);
        fit::GroupResidual rb, rf;
        rb.active = rf.active = rb.has_pose = rf.has_pose = true;
        rb.vertical_mm = 0.01 * g;
        rf.vertical_mm = -0.001 * g;
        rf.r_tracker_mm = Eigen::Vector3d(0.001 * g, -0.002 * g, 0.003);
        c.baseline.residuals.push_back(rb);
        c.final_fit.residuals.push_back(rf);
        ++g;
      }
  c.baseline.residuals[5].active = false;  // held out: not a unit of the plots
  c.final_fit.residuals[5].active = false;
  model::Model m;
  model::Block bx{"x", {model::Factor{model::kSlotX, model::Basis::Power({2, 3}, 1500.0)}}, true, 0, 0};
  model::Block bz{"z", {model::Factor{model::kSlotZ, model::Basis::Power({1}, 1000.0)}}, true, 0, 0};
  m.AddBlock(bx);
  m.AddBlock(bz);
  m.coefficients() = {2.0, 0.3, -0.1};
  c.final_fit.model = m;
  c.final_fit.coefficient_covariance.resize(3, 3);
  c.final_fit.coefficient_covariance << 1e-4, 2e-5, 0, 2e-5, 4e-5, 1e-6, 0, 1e-6, 9e-6;
  return c;
}

TEST(FromFit, GroupsChannelsAndNotes) {
  const Case c = MakeCase();
  FitPlotOptions opt;
  opt.title = "a.csv";
  opt.flagged = {{"payload_kg", "payload scaling"}, {"humidity", "?"}};
  std::string notes;
  const FitPlotData d = MakeFitPlotData(c.problem, c.baseline, c.final_fit, opt, &notes);
  ASSERT_EQ(d.residual_before_mm.size(), 23u);  // 24 groups, one held out
  EXPECT_DOUBLE_EQ(d.residual_before_mm[5], 0.06);  // group 6 (group 5 skipped)
  EXPECT_DOUBLE_EQ(d.residual_after_mm[5], -0.006);
  ASSERT_EQ(d.channels.size(), 4u);  // x, z, theta (T constant: left out), payload
  EXPECT_EQ(d.channels[0].name, "x_mm");
  EXPECT_EQ(d.channels[2].name, "theta_deg");
  EXPECT_EQ(d.channels[3].name, "payload_kg");
  EXPECT_FALSE(d.channels[3].model_variable);
  EXPECT_EQ(d.channels[3].reason, "payload scaling");
  EXPECT_DOUBLE_EQ(d.channels[3].values[5], 5.0 * (6 % 3));
  // Binned profiles: the diagnosis's bins (one per payload level), the used groups only.
  const BinnedProfile& pb = d.channels[3].before;
  EXPECT_TRUE(pb.categorical);
  ASSERT_EQ(pb.center.size(), 3u);
  EXPECT_DOUBLE_EQ(pb.center[1], 5.0);
  EXPECT_EQ(pb.count[0] + pb.count[1] + pb.count[2], 23);
  EXPECT_EQ(d.channels[3].after.count, pb.count);
  EXPECT_NE(notes.find("humidity"), std::string::npos);
  ASSERT_EQ(d.stations.size(), 2u);
  EXPECT_EQ(d.stations[0].name, "a.csv#0");
  EXPECT_EQ(d.stations[0].dx_mm.size() + d.stations[1].dx_mm.size(), 23u);
  EXPECT_DOUBLE_EQ(d.stations[1].dy_mm[0], -0.002);  // group 1
}

TEST(FromFit, SurfacesMatchTheModelPerBasisFunction) {
  const Case c = MakeCase();
  FitPlotOptions opt;
  opt.grid_x = 8;
  opt.grid_z = 5;
  const FitPlotData d = MakeFitPlotData(c.problem, c.baseline, c.final_fit, opt);
  ASSERT_EQ(d.surfaces.size(), 3u);  // 0 (with 360.2), 90, 180
  EXPECT_NEAR(d.surfaces[0].theta_deg, 0.0, 1e-12);
  EXPECT_NEAR(d.surfaces[1].theta_deg, 90.0, 1e-12);
  EXPECT_EQ(d.surfaces[0].sample_x_mm.size(), 11u);  // 6 at 0 deg (one held out) + 6 at 360.2 deg
  EXPECT_EQ(d.surfaces[1].sample_x_mm.size(), 6u);
  // Basis values by unit coefficient vectors: independent of the fit's design row.
  const model::Model& m = c.final_fit.model;
  const Eigen::MatrixXd& C = c.final_fit.coefficient_covariance;
  for (const auto& s : d.surfaces) {
    const Grid& g = s.dz_mm;
    EXPECT_DOUBLE_EQ(g.x0, 0.0);
    EXPECT_DOUBLE_EQ(g.x1, 1400.0);
    EXPECT_DOUBLE_EQ(g.y0, 100.0);
    EXPECT_DOUBLE_EQ(g.y1, 500.0);
    ASSERT_EQ(g.nx, 8);
    ASSERT_EQ(g.ny, 5);
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i) {
        const double in[3] = {100.0 + 400.0 * j / 4, 1400.0 * i / 7, s.theta_deg};
        Eigen::Vector3d phi;
        for (int k = 0; k < 3; ++k) {
          model::Model unit = m;
          unit.coefficients() = {0, 0, 0};
          unit.coefficients()[static_cast<std::size_t>(k)] = 1.0;
          phi[k] = unit.Evaluate(in);
        }
        const double dz = 2.0 * phi[0] + 0.3 * phi[1] - 0.1 * phi[2];
        const std::size_t at = static_cast<std::size_t>(j * g.nx + i);
        EXPECT_NEAR(g.values[at], dz, 1e-12);
        EXPECT_NEAR(s.sigma_mm.values[at], std::sqrt(phi.dot(C * phi)), 1e-12);
      }
  }
  // The plots render from it.
  const auto plots = RenderFitPlots(d);
  EXPECT_EQ(plots.size(), 3u + 1u + 3u + 1u);
  for (const auto& p : plots) EXPECT_FALSE(cv::imdecode(p.png, cv::IMREAD_COLOR).empty()) << p.info.file;
}

TEST(FromFit, WithoutCovarianceSigmaIsNaNAndNoted) {
  Case c = MakeCase();
  c.final_fit.coefficient_covariance.resize(0, 0);
  const FitPlotData d = MakeFitPlotData(c.problem, c.baseline, c.final_fit);
  ASSERT_FALSE(d.surfaces.empty());
  for (double v : d.surfaces[0].sigma_mm.values) EXPECT_TRUE(std::isnan(v));
  const auto plots = RenderFitPlots(d);
  EXPECT_FALSE(plots.empty());
}

namespace fs = std::filesystem;

int CountFiles(const fs::path& dir) {
  int n = 0;
  if (fs::exists(dir))
    for ([[maybe_unused]] const auto& e : fs::recursive_directory_iterator(dir)) ++n;
  return n;
}

TEST(FromFit, FlaggedChannelsNameTheirEffects) {
  std::vector<FlaggedChannel> f;
  AddFlagged("payload scaling", {"payload_kg"}, &f);
  AddFlagged("x^3 bending x payload", {"x_mm", "payload_kg"}, &f);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0].name, "payload_kg");
  EXPECT_EQ(f[0].reason, "payload scaling, x^3 bending x payload");
  EXPECT_EQ(f[1].name, "x_mm");
  EXPECT_EQ(f[1].reason, "x^3 bending x payload");
}

TEST(FitVisuals, StagedUntilCommitThenAllInPlace) {
  const Case c = MakeCase();
  const fs::path dir = fs::temp_directory_path() / ("libfit_visuals_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const nlohmann::json report = nlohmann::json::parse(
      R"({"format": "deflect-report/1", "effects": [{"name": "payload scaling", "channels": ["payload_kg"],
          "compensable": true, "holdout_rms_before_mm": 0.02, "holdout_rms_after_mm": 0.01}],
          "final": {"holdout_rms_mm": 0.01}})");
  FitVisualsRequest r;
  r.problem = &c.problem;
  r.baseline = &c.baseline;
  r.final_fit = &c.final_fit;
  r.report = &report;
  r.text_report = "TEXT REPORT";
  AddFlagged("payload scaling", {"payload_kg"}, &r.options.flagged);
  ASSERT_EQ(r.options.flagged.size(), 1u);
  EXPECT_EQ(r.options.flagged[0].name, "payload_kg");
  EXPECT_EQ(r.options.flagged[0].reason, "payload scaling");
  r.plots_dir = (dir / "plots").string();
  r.html_path = (dir / "report.html").string();
  {
    libfit::io::OutputSet abandoned;  // a run that fails later: nothing may remain, not even the directory
    FitVisuals v(r, abandoned);
    EXPECT_FALSE(fs::exists(dir / "report.html"));
  }
  EXPECT_FALSE(fs::exists(dir / "plots"));
  EXPECT_FALSE(fs::exists(dir / "report.html"));
  EXPECT_EQ(CountFiles(dir), 0);
  {
    libfit::io::OutputSet out;
    FitVisuals v(r, out);
    EXPECT_EQ(v.files().size(), 4u + 1u + 3u + 1u);  // x, z, theta, payload; histogram; 3 surfaces; stations
    out.Commit();
    for (const auto& f : v.files()) EXPECT_TRUE(fs::exists(dir / "plots" / f.file)) << f.file;
    EXPECT_EQ(CountFiles(dir / "plots"), static_cast<int>(v.files().size()));  // no temporaries
  }
  std::ifstream in(dir / "report.html");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string html = ss.str();
  EXPECT_NE(html.find("TEXT REPORT"), std::string::npos);
  EXPECT_NE(html.find("payload scaling"), std::string::npos);
  std::size_t imgs = 0;
  for (std::size_t p = html.find("data:image/png;base64,"); p != std::string::npos; p = html.find("data:image/png;base64,", p + 1)) ++imgs;
  EXPECT_EQ(imgs, 9u);
  fs::remove_all(dir);
}

TEST(FitVisuals, OneModelHasNoBeforeAfterPair) {
  const Case c = MakeCase();
  FitVisualsRequest r;
  r.problem = &c.problem;
  r.baseline = &c.baseline;
  const fs::path dir = fs::temp_directory_path() / ("libfit_visuals1_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  r.plots_dir = dir.string();
  libfit::io::OutputSet out;
  FitVisuals v(r, out);
  out.Commit();
  EXPECT_EQ(v.files().size(), 3u + 1u + 3u + 1u);
  EXPECT_EQ(v.files()[0].skipped_points, 0u);  // no NaN "final" residuals drawn or counted
  fs::remove_all(dir);
  r.baseline = nullptr;
  libfit::io::OutputSet none;
  EXPECT_THROW(FitVisuals(r, none), std::invalid_argument);
}

}  // namespace
}  // namespace libfit::plot

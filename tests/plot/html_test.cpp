// The HTML report: self-contained (no scripts, no external references),
// images round-trip through base64, REPORT.json values appear in the tables.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "libfit/io/error.hpp"
#include "libfit/plot/html.hpp"
#include "libfit/plot/report_html.hpp"
#include "synthetic.hpp"

namespace libfit::plot {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Independent decoder (RFC 4648) for the round trip.
std::vector<unsigned char> Unbase64(const std::string& s) {
  auto val = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    return -1;
  };
  std::vector<unsigned char> out;
  unsigned buf = 0;
  int bits = 0;
  for (char c : s) {
    const int v = val(c);
    if (v < 0) break;  // '=' padding
    buf = (buf << 6) | static_cast<unsigned>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<unsigned char>((buf >> bits) & 0xFF));
    }
  }
  return out;
}

std::vector<unsigned char> Bytes(const std::string& s) { return {s.begin(), s.end()}; }

TEST(Html, Base64MatchesRfc4648Vectors) {
  EXPECT_EQ(Base64(Bytes("")), "");
  EXPECT_EQ(Base64(Bytes("f")), "Zg==");
  EXPECT_EQ(Base64(Bytes("fo")), "Zm8=");
  EXPECT_EQ(Base64(Bytes("foo")), "Zm9v");
  EXPECT_EQ(Base64(Bytes("foob")), "Zm9vYg==");
  EXPECT_EQ(Base64(Bytes("fooba")), "Zm9vYmE=");
  EXPECT_EQ(Base64(Bytes("foobar")), "Zm9vYmFy");
  std::vector<unsigned char> all(256);
  for (int i = 0; i < 256; ++i) all[static_cast<std::size_t>(i)] = static_cast<unsigned char>(i);
  EXPECT_EQ(Unbase64(Base64(all)), all);
}

TEST(Html, EscapesMarkup) {
  EXPECT_EQ(HtmlEscape("<b a=\"1\">&'x'</b>"), "&lt;b a=&quot;1&quot;&gt;&amp;&#39;x&#39;&lt;/b&gt;");
}

json SampleReport() {
  return json::parse(R"({
    "format": "deflect-report/1",
    "samples": {"total": 60000, "used": 51234, "by_class": {"settled": 51234, "moving": 8766}},
    "uncompensated": {"rms_mm": 1.23456, "max_abs_mm": 2.5},
    "baseline": {"model": "paper", "holdout_rms_mm": 0.0456, "rms_mm": 0.04},
    "effects": [{"name": "x^3 bending", "channels": ["x_mm"], "compensable": true,
                 "holdout_rms_before_mm": 0.0456, "holdout_rms_after_mm": 0.0123}],
    "final": {"holdout_rms_mm": 0.0123, "rms_mm": 0.0111, "max_abs_mm": 0.0391,
              "estimates": [{"name": "r0_mm", "value": 412.5, "std_error": 0.0031}]},
    "solver": {"termination": "CONVERGENCE", "iterations": 7},
    "registration": {"stations": [{"label": "a.csv#0", "rms_mm": 0.004}]}
  })");
}

TEST(FitReportHtml, SelfContainedWithTablesAndImages) {
  const FitPlotData d = test::SyntheticFitPlotData(11);
  auto plots = RenderFitPlots(d);
  plots.resize(2);
  const std::string html = RenderFitReportHtml(SampleReport(), "fit report <text> & more", plots);
  // Self-contained: no script, no link, every src is a data URI, no remote URL.
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("url("), std::string::npos);
  int images = 0;
  for (std::size_t pos = html.find("src=\""); pos != std::string::npos; pos = html.find("src=\"", pos)) {
    pos += 5;
    const std::size_t end = html.find('"', pos);
    ASSERT_NE(end, std::string::npos);
    const std::string v = html.substr(pos, end - pos);
    ASSERT_EQ(v.rfind("data:image/png;base64,", 0), 0u) << v.substr(0, 40);
    const auto png = Unbase64(v.substr(22));
    EXPECT_EQ(png, plots[static_cast<std::size_t>(images)].png);
    const cv::Mat img = cv::imdecode(png, cv::IMREAD_COLOR);
    EXPECT_EQ(img.cols, 1200);
    ++images;
  }
  EXPECT_EQ(images, 2);
  // REPORT.json content in the tables.
  for (const char* s : {"1.23456", "0.0456", "0.0123", "x^3 bending", "x_mm", "51234", "by_class: settled", "r0_mm",
                        "0.0031", "CONVERGENCE", "a.csv#0", "deflect-report/1"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  EXPECT_NE(html.find("fit report &lt;text&gt; &amp; more"), std::string::npos);
  EXPECT_NE(html.find("1 effect(s) added"), std::string::npos);
  const fs::path gallery = fs::path(LIBFIT_BINARY_DIR) / "plot-gallery";
  fs::create_directories(gallery);
  std::ofstream(gallery / "report_synthetic.html") << html;
}

TEST(FitReportHtml, NoEffectsSaysSo) {
  json r = SampleReport();
  r["effects"] = json::array();
  const std::string html = RenderFitReportHtml(r, "", {});
  EXPECT_NE(html.find("no effect added"), std::string::npos);
  EXPECT_NE(html.find("None added."), std::string::npos);
  EXPECT_EQ(html.find("<img"), std::string::npos);
}

TEST(FitReportHtml, IdenticalEstimatesShownOnceAndDiagnosisStatus) {
  json r = SampleReport();
  r["baseline"]["estimates"] = r["final"]["estimates"];
  r["diagnosis"] = {{"status", "not available in this build"}};
  const std::string html = RenderFitReportHtml(r, "", {});
  EXPECT_NE(html.find("(baseline = final fit)"), std::string::npos);
  std::size_t n = 0;
  for (std::size_t p = html.find("Estimates with standard errors"); p != std::string::npos;
       p = html.find("Estimates with standard errors", p + 1))
    ++n;
  EXPECT_EQ(n, 1u);
  EXPECT_NE(html.find("Residual diagnosis: not available in this build."), std::string::npos);
  r["baseline"]["estimates"][0]["value"] = 1.0;  // different: both shown
  const std::string two = RenderFitReportHtml(r, "", {});
  EXPECT_NE(two.find("(baseline fit)"), std::string::npos);
  EXPECT_NE(two.find("(final fit)"), std::string::npos);
}

TEST(FitReportHtml, WriteIsAtomic) {
  const fs::path dir = fs::temp_directory_path() / ("libfit_html_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "r.html").string();
  EXPECT_THROW(WriteFitReportHtml((dir / "no" / "r.html").string(), SampleReport(), "", {}), libfit::io::InputError);
  WriteFitReportHtml(path, SampleReport(), "text", {});
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(ss.str().rfind("<!DOCTYPE html>", 0), 0u);
  int n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  EXPECT_EQ(n, 1);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace libfit::plot

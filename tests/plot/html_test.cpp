// The HTML report: self-contained (no scripts, no external references),
// images round-trip through base64, REPORT.json values appear in the tables
// at the digits number_format.hpp allows, structured values never as JSON
// text. The browser check of a real fit's report: report_browser_test.py.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "libfit/io/error.hpp"
#include "libfit/plot/html.hpp"
#include "libfit/plot/number_format.hpp"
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

TEST(NumberFormat, DigitsTheMeasurementSupports) {
  EXPECT_EQ(fmt::Mm(4.901075716186956), "4.901");
  EXPECT_EQ(fmt::Mm(0.0297592), "0.030");
  EXPECT_EQ(fmt::Mm(-0.0001), "0.000");  // no "-0.000"
  EXPECT_EQ(fmt::Mm(-1.2345), "-1.234");
  EXPECT_EQ(fmt::MmUnit(1.37147), "1.371 mm");
  EXPECT_EQ(fmt::MmUnit(std::nan("")), "n/a");
  EXPECT_EQ(fmt::Se(0.0031234), "0.0031");
  EXPECT_EQ(fmt::Se(0.0996), "0.10");  // rounding carries into the next decade
  EXPECT_EQ(fmt::Se(12.34), "12");
  EXPECT_EQ(fmt::Se(1234.0), "1200");
  EXPECT_EQ(fmt::Se(0.0), "0");
  EXPECT_EQ(fmt::ValueAtSe(412.512345, 0.0031), "412.5123");
  EXPECT_EQ(fmt::ValueAtSe(412.512345, 12.3), "413");
  EXPECT_EQ(fmt::ValueAtSe(4125.0, 123.0), "4130");  // s.e. 120: tens
  EXPECT_EQ(fmt::ValueAtSe(0.25, std::nan("")), "0.25");
  EXPECT_EQ(fmt::ValueAtSe(9000.001837661186, 0.00068, 3), "9000.002");  // a length: 0.001 mm at most
  EXPECT_EQ(fmt::Count(341), "341");
  EXPECT_EQ(fmt::Count(1234), "1234");
  EXPECT_EQ(fmt::Count(14478), "14\u202f478");
  EXPECT_EQ(fmt::Count(1234567), "1\u202f234\u202f567");
  EXPECT_EQ(fmt::General(1.37147), "1.371");
  EXPECT_EQ(fmt::General(12345.6), "12346");
  EXPECT_EQ(fmt::General(2.0), "2");
  EXPECT_EQ(fmt::Percent(0.123), "12 %");
  EXPECT_EQ(fmt::Ratio(0.9113), "0.91");
  EXPECT_EQ(fmt::Ratio(1109.6), "1100");
  EXPECT_EQ(fmt::MmInText("explained: 0.0123 mm held out, 1.23 times the noise floor (0.0094 mm); 2.5 mm"),
            "explained: 0.012 mm held out, 1.23 times the noise floor (0.009 mm); 2.5 mm");
  // REPORT.json values by their key.
  EXPECT_EQ(fmt::Json(json(0.0456789), "holdout_rms_mm"), "0.046");
  EXPECT_EQ(fmt::Json(json(0.0003456), "holdout_rms_se_mm"), "0.00035");
  EXPECT_EQ(fmt::Json(json(0.0003456), "std_error"), "0.00035");
  EXPECT_EQ(fmt::Json(json(60000), "total"), "60\u202f000");
  EXPECT_EQ(fmt::Json(json::array({1.23456, 2.0}), "c_mm"), "1.235, 2.000");
  EXPECT_EQ(fmt::Json(json(nullptr)), "n/a");
  EXPECT_EQ(fmt::Json(json(true)), "yes");
}

json SampleReport() {
  return json::parse(R"J({
    "format": "deflect-report/1",
    "samples": {"total": 60000, "used": 51000, "trimmed": 190, "small_groups": 34, "groups": 341, "stations": 2,
                "sessions": 1, "downweighted_groups": 3,
                "by_class": {"settled": 51234, "dynamic": 6000, "no_measurement": 2700, "relock": 66}},
    "uncompensated": {"rms_mm": 1.23456, "max_abs_mm": 2.5},
    "baseline": {"model": "paper", "holdout_rms_mm": 0.0456, "rms_mm": 0.04},
    "effects": [{"name": "x^3 bending", "channels": ["x_mm"], "compensable": true,
                 "holdout_rms_before_mm": 0.0456, "holdout_rms_after_mm": 0.0123,
                 "contribution": {"groups": 341, "max_abs_mm": 4.901075716186956, "rms_mm": 1.16696123,
                                  "sigma_rms_mm": 0.00412}},
                {"name": "drift vs temp_C", "channels": ["temp_C"], "compensable": false,
                 "holdout_rms_before_mm": 0.0123, "holdout_rms_after_mm": 0.0101,
                 "advice": "let the machine warm up before logging"}],
    "final": {"name": "paper+x3+drift", "holdout_rms_mm": 0.0123, "holdout_rms_se_mm": 0.00081, "rms_mm": 0.0111,
              "max_abs_mm": 0.0391, "holdout_max_abs_mm": 0.0452,
              "observability": {"rank": 2, "parameters": 3, "condition_number": 1e9,
                                "non_identifiable": ["null direction 2: +0.71 e_mm -0.71 r0_mm"]},
              "estimates": [{"name": "r0_mm", "value": 412.512345, "std_error": 0.0031},
                            {"name": "e_mm", "value": 3.0, "std_error": null},
                            {"name": "x3[0]", "value": 1.4987654, "std_error": 0.0123}],
              "registration": [{"station": "a.csv#0", "leveled": false, "c_mm": [1000.12345, -2.5, 3],
                                "rotation_angle_deg": 0.3123456, "residual_3d": {"n": 170, "rms_mm": 0.0041234,
                                "max_abs_mm": 0.02}}],
              "solver": {"termination": "CONVERGENCE", "iterations": 7},
              "correlations": {"strong_pairs": [{"a": "r0_mm", "b": "e_mm", "rho": -0.95},
                                                {"a": "r0_mm", "b": "x3[0]", "rho": 0.912345}]}},
    "verdict": {"status": "explained", "noise_floor_mm": 0.0094, "holdout_rms_mm": 0.0119, "holdout_rms_se_mm": 0.0008,
                "ratio": 1.266, "factor": 2.0, "groups": 341, "downweighted_groups": 3, "outliers_excluded": 3,
                "correlates": [], "message": "explained: 0.0119 mm held out, 1.27 times the noise floor (0.0094 mm)",
                "next_step": "export the compensation file, verify it with `deflect check`; the nuisance terms leave 0.01234 mm after compensation"},
    "model_selection": {"criterion": "hold-out rms by pass folds", "chosen": "paper+x3",
                        "candidates": [{"name": "paper", "coefficients": 12, "usable": true, "holdout_rms_mm": 0.0456,
                                        "holdout_rms_se_mm": 0.002, "rms_mm": 0.04, "notes": []},
                                       {"name": "paper+x3", "coefficients": 13, "usable": true,
                                        "holdout_rms_mm": 0.0123, "holdout_rms_se_mm": 0.0008, "rms_mm": 0.011,
                                        "notes": []}]},
    "diagnosis": {"stop_reason": "no candidate explains the residual significantly",
                  "rounds": [{"round": 1, "holdout_rms_mm": 0.0456, "result": "added 'x^3 bending'",
                              "holdouts": [{"name": "x^3 bending", "holdout_rms_mm": 0.01234, "explained_rms_mm": 0.04,
                                            "relative_improvement": 0.73, "z": 8.25, "accepted": true,
                                            "unidentifiable_folds": 0},
                                           {"name": "rail error along T", "holdout_rms_mm": 0.0450, "accepted": false,
                                            "explained_rms_mm": 0.001, "relative_improvement": 0.01, "z": 0.4,
                                            "unidentifiable_folds": 2}]}]},
    "solver_extra": {"termination": "CONVERGENCE", "nested": [{"a": 1, "b": {"c": 0.123456789}}],
                     "deeper": {"x": [{"y": [{"z": 1}]}]}}
  })J");
}

// The text between the first occurrence of `from` and `to`.
std::string Between(const std::string& s, const std::string& from, const std::string& to) {
  const std::size_t a = s.find(from);
  if (a == std::string::npos) return {};
  const std::size_t b = s.find(to, a);
  return s.substr(a, b == std::string::npos ? std::string::npos : b - a);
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
  // Each plot says what to look for.
  for (const auto& p : plots) {
    ASSERT_FALSE(p.info.look_for.empty()) << p.info.file;
    EXPECT_NE(html.find(HtmlEscape(p.info.look_for)), std::string::npos) << p.info.file;
  }
  // REPORT.json content, at the digits the rules allow.
  for (const char* s : {"1.235 mm", "2.500 mm", "0.046", "0.012", "x^3 bending", "x_mm", "r0_mm", "412.512", "0.0031",
                        "CONVERGENCE", "a.csv#0", "1000.123", "deflect-report/1", "60\u202f000"})
    EXPECT_NE(html.find(s), std::string::npos) << s;
  for (const char* s : {"1.23456", "4.901075716186956", "1.16696", "0.0123 mm", "0.123456789", "1000.12345"})
    EXPECT_EQ(html.find(s), std::string::npos) << s;
  // No JSON text anywhere outside the text report.
  const std::string body = html.substr(0, html.find("<section id=\"text-report\">"));
  for (const char* s : {"{\"", "\":", "[{"}) EXPECT_EQ(body.find(s), std::string::npos) << s;
  EXPECT_NE(html.find("fit report &lt;text&gt; &amp; more"), std::string::npos);
}

TEST(FitReportHtml, FirstScreenAnswersTheEngineer) {
  const std::string html = RenderFitReportHtml(SampleReport(), "", {});
  const std::string first = Between(html, "<section id=\"summary\">", "</section>");
  ASSERT_FALSE(first.empty());
  // The verdict, before/after, effects (one line each), next step, in that order.
  const std::size_t v = first.find("id=\"verdict\""), ba = first.find("id=\"before-after\""),
                    ef = first.find("id=\"effects\""), ns = first.find("id=\"next-step\"");
  ASSERT_NE(v, std::string::npos);
  ASSERT_NE(ba, std::string::npos);
  ASSERT_NE(ef, std::string::npos);
  ASSERT_NE(ns, std::string::npos);
  EXPECT_LT(v, ba);
  EXPECT_LT(ba, ef);
  EXPECT_LT(ef, ns);
  EXPECT_NE(first.find("class=\"verdict explained\""), std::string::npos);
  EXPECT_NE(first.find("1.3 &times;</b> the noise floor of 0.009 mm"), std::string::npos);
  EXPECT_NE(first.find("3 outlier dwell groups left out"), std::string::npos);
  EXPECT_NE(first.find("1.235 mm rms"), std::string::npos);             // before
  EXPECT_NE(first.find("0.012 &plusmn; 0.00081 mm rms"), std::string::npos);  // after, held out
  EXPECT_NE(first.find("max |error| 0.045 mm held out, 0.039 mm in the fit"), std::string::npos);
  const std::string effects = Between(first, "id=\"effects\"", "</ul>");
  std::size_t items = 0;
  for (std::size_t p = effects.find("<li>"); p != std::string::npos; p = effects.find("<li>", p + 1)) ++items;
  EXPECT_EQ(items, 2u);
  EXPECT_NE(effects.find("size 1.167 mm rms, max 4.901 mm (&plusmn; 0.0041 mm)"), std::string::npos);
  EXPECT_NE(effects.find("compensable, exported"), std::string::npos);
  EXPECT_NE(effects.find("nuisance: fitted, not exported"), std::string::npos);
  EXPECT_NE(effects.find("Advice:</i> let the machine warm up"), std::string::npos);
  EXPECT_NE(first.find("the nuisance terms leave 0.012 mm after compensation"), std::string::npos);
  EXPECT_NE(first.find("verify it with <code>deflect check</code>"), std::string::npos);
}

TEST(FitReportHtml, SamplesAsAFlowInPipelineOrder) {
  const std::string html = RenderFitReportHtml(SampleReport(), "", {});
  const std::string flow = Between(html, "id=\"sample-flow\"", "</ol>");
  ASSERT_FALSE(flow.empty());
  std::size_t last = 0;
  for (const char* s : {"rows in the log", "60\u202f000", "&minus;2700 without a tracker measurement", "measured",
                        "57\u202f300", "&minus;66 right after a beam break", "&minus;6000 moving", "settled",
                        "51\u202f234", "&minus;190 outliers trimmed", "&minus;34 in dwell groups with too few",
                        "&minus;10 not in any dwell group", "used", "51\u202f000", "in 341 dwell groups"}) {
    const std::size_t p = flow.find(s, last);
    ASSERT_NE(p, std::string::npos) << s;
    last = p;
  }
  EXPECT_EQ(html.find("by_class"), std::string::npos);
  EXPECT_EQ(html.find("small_groups"), std::string::npos);
}

TEST(FitReportHtml, EstimatesMarkNullDirectionsAndSelectionMarksChosen) {
  const std::string html = RenderFitReportHtml(SampleReport(), "", {});
  const std::string est = Between(html, "<section id=\"estimates\">", "</section>");
  ASSERT_FALSE(est.empty());
  EXPECT_NE(est.find("<td>r0_mm</td><td class=\"num\">412.512</td><td class=\"num\">0.0031</td><td>null direction"),
            std::string::npos);
  EXPECT_NE(est.find("<td>e_mm</td><td class=\"num\">3</td><td class=\"num\">n/a</td><td>null direction"),
            std::string::npos);
  EXPECT_NE(est.find("<td>x3[0]</td><td class=\"num\">1.499</td><td class=\"num\">0.012</td><td></td>"),
            std::string::npos);
  const std::string sel = Between(html, "<section id=\"model-selection\">", "</section>");
  EXPECT_NE(sel.find("<tr class=\"chosen\"><td>paper+x3 (chosen)</td>"), std::string::npos);
  EXPECT_EQ(sel.find("<tr class=\"chosen\"><td>paper<"), std::string::npos);
  // The diagnosis' rounds: what each held out, the one added.
  EXPECT_NE(sel.find("Round 1: hold-out rms 0.046 mm before; added &#39;x^3 bending&#39;"), std::string::npos);
  EXPECT_NE(sel.find("<tr class=\"chosen\"><td>x^3 bending (added)</td><td class=\"num\">0.012</td>"
                     "<td class=\"num\">0.040</td><td class=\"num\">73 %</td><td class=\"num\">8.2</td>"),
            std::string::npos);
  EXPECT_NE(sel.find("<tr><td>rail error along T</td><td class=\"num\">0.045</td>"), std::string::npos);
  EXPECT_NE(sel.find("Stopped: no candidate explains"), std::string::npos);
  // Correlated pairs: one row per parameter.
  EXPECT_NE(html.find("<td>r0_mm</td><td>e_mm (-0.950), x3[0] (0.912)</td>"), std::string::npos);
  EXPECT_NE(html.find("(|rho| &gt;= 0.9): 2 pairs"), std::string::npos);
  // Unknown nested values become tables, at the rules' digits.
  const std::string app = Between(html, "<section id=\"appendix\">", "</section>");
  EXPECT_NE(app.find("solver_extra"), std::string::npos);
  EXPECT_NE(app.find("c 0.1235"), std::string::npos);
  EXPECT_NE(app.find("1 rows, in REPORT.json at solver_extra.deeper.x"), std::string::npos);
}

TEST(FitReportHtml, NoEffectsSaysSo) {
  json r = SampleReport();
  r["effects"] = json::array();
  const std::string html = RenderFitReportHtml(r, "", {});
  EXPECT_NE(html.find("None: the paper's model"), std::string::npos);
  EXPECT_EQ(html.find("<img"), std::string::npos);
}

TEST(FitReportHtml, UnexplainedVerdictNamesWhatRemainsAndIdenticalEstimatesShownOnce) {
  json r = SampleReport();
  r["verdict"]["status"] = "unexplained";
  r["verdict"]["ratio"] = 5.43;
  r["verdict"]["outliers_excluded"] = 0;
  r["verdict"]["downweighted_fraction"] = 0.2;
  r["verdict"]["correlates"] = json::array({{{"channel", "T_mm"}, {"variance_explained", 0.41}, {"p_value", 1e-9}}});
  r["baseline"]["estimates"] = r["final"]["estimates"];
  const std::string html = RenderFitReportHtml(r, "", {});
  EXPECT_NE(html.find("class=\"verdict unexplained\""), std::string::npos);
  EXPECT_NE(html.find("Unexplained structure remains"), std::string::npos);
  EXPECT_NE(html.find("<b>5.4 &times;</b>"), std::string::npos);
  EXPECT_NE(html.find("depends most on <b>T_mm</b> (41 % of its variance)"), std::string::npos);
  EXPECT_NE(html.find("down-weights 3 of 341 groups (20 %): misfit, not outliers"), std::string::npos);
  EXPECT_NE(html.find("Exported model (= the paper&#39;s baseline)"), std::string::npos);
  EXPECT_EQ(html.find("Baseline: the paper&#39;s model"), std::string::npos);
  r["baseline"]["estimates"][0]["value"] = 1.0;  // different: both shown
  const std::string two = RenderFitReportHtml(r, "", {});
  EXPECT_NE(two.find("Baseline: the paper&#39;s model"), std::string::npos);
  // Without a verdict the first screen says so.
  r.erase("verdict");
  EXPECT_NE(RenderFitReportHtml(r, "", {}).find("No verdict in this report"), std::string::npos);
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

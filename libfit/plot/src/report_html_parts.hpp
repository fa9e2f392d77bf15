// Internal to the HTML fit report (report_html*.cpp): REPORT.json access,
// trusted-markup tables, any JSON value as tables, sentence helpers, and the
// report's sections (report_html_summary.cpp: verdict and plots;
// report_html_sections.cpp: samples to fit details).
#pragma once

#include <nlohmann/json.hpp>

#include <limits>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "libfit/plot/fit_plots.hpp"
#include "libfit/plot/html.hpp"

namespace libfit::plot::report {

using nlohmann::json;

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string E(std::string_view s);  // HTML-escaped

// Members of a JSON object, or null / NaN / "" / fallback / false when absent or of another type.
const json* Get(const json* o, const char* k);
const json* Get(const json& o, const char* k);
double Num(const json* o, const char* k);
std::string Str(const json* o, const char* k);
long long Int(const json* o, const char* k, long long fallback = -1);
bool Bool(const json* o, const char* k);

// Trusted-markup table: cells are HTML already escaped by the caller.
struct HtmlTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<bool> numeric;
  std::vector<std::string> row_class;
  std::string caption;
  std::string id;
};
std::string Render(const HtmlTable& t);

// Any JSON value as tables, never JSON text (report_html_tables.cpp).
bool Inline(const json& v);  // fits one cell
std::string InlineHtml(const json& v, const std::string& key);
void Tables(std::string& h, const std::string& path, const json& v, int depth);

// Sentences: `command` (already escaped) as <code>; "n things"; rms +- se.
std::string Code(const std::string& html);
std::string Plural(long long n, const char* one, const char* many);
std::string RmsWithSe(double rms, double se);

// The sections, in report order.
void Summary(HtmlDocument& doc, const json& r);
void Plots(HtmlDocument& doc, const std::vector<RenderedPlot>& plots);
void Samples(HtmlDocument& doc, const json& r, std::set<std::string>& done);
void Registration(HtmlDocument& doc, const json& r);
void Estimates(HtmlDocument& doc, const json& r);
void ModelSelection(HtmlDocument& doc, const json& r);
void Errors(HtmlDocument& doc, const json& r);
void FitDetails(HtmlDocument& doc, const json& r);

}  // namespace libfit::plot::report

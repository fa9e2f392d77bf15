#include "libfit/plot/report_html.hpp"

#include <set>

#include "libfit/io/output_set.hpp"
#include "libfit/plot/html.hpp"
#include "report_html_parts.hpp"

namespace libfit::plot {

using nlohmann::json;
using namespace report;

std::string RenderFitReportHtml(const json& report, const std::string& text_report, const std::vector<RenderedPlot>& plots,
                                const std::string& title) {
  HtmlDocument doc(title);
  std::set<std::string> done{"verdict", "uncompensated", "effects", "baseline", "final", "model_selection", "strokes",
                             "warnings"};
  Summary(doc, report);
  Plots(doc, plots);
  Samples(doc, report, done);
  Registration(doc, report);
  Estimates(doc, report);
  ModelSelection(doc, report);
  Errors(doc, report);
  FitDetails(doc, report);

  // Everything else of REPORT.json as tables, so nothing the fit reports is
  // hidden; then the text report.
  std::vector<std::string> rest;
  for (auto it = report.begin(); report.is_object() && it != report.end(); ++it)
    if (!done.count(it.key())) rest.push_back(it.key());
  if (!rest.empty()) {
    doc.BeginSection("appendix", "Appendix: other values of REPORT.json");
    std::string h, scalars;
    HtmlTable t;
    t.header = {"key", "value"};
    for (const auto& k : rest)
      if (Inline(report.at(k))) t.rows.push_back({E(k), InlineHtml(report.at(k), k)});
    if (!t.rows.empty()) h += Render(t);
    for (const auto& k : rest)
      if (!Inline(report.at(k))) {
        h += "<h3>" + E(k) + "</h3>\n";
        Tables(h, k, report.at(k), 0);
      }
    doc.Raw(h);
    doc.EndSection();
  }
  if (!text_report.empty()) {
    doc.BeginSection("text-report", "Text report");
    doc.Preformatted(text_report);
    doc.EndSection();
  }
  return doc.Render();
}

void WriteFitReportHtml(const std::string& path, const json& report, const std::string& text_report,
                        const std::vector<RenderedPlot>& plots, const std::string& title) {
  io::WriteFileAtomic(path, RenderFitReportHtml(report, text_report, plots, title));
}

}  // namespace libfit::plot

// `deflect fit --html FILE`: one self-contained HTML report from REPORT.json
// (docs/formats.md and whatever the fit adds), the text report and the
// rendered plots.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libfit/plot/fit_plots.hpp"

namespace libfit::plot {

// Laid out for a person (issue 20). First screen: the
// verdict, before / after the exported compensation, the effects found (one
// line each), the next step. Then the plots (each with what to look for), the
// sample accounting as a flow, registration per station, estimates with
// standard errors (null directions marked), model selection, the errors at
// every stage, fit details, every other REPORT.json key as tables (never JSON
// text), the text report (docs/field_procedure.md). Numbers through
// number_format.hpp.
std::string RenderFitReportHtml(const nlohmann::json& report, const std::string& text_report,
                                const std::vector<RenderedPlot>& plots,
                                const std::string& title = "Static deflection calibration report");

// Writes it atomically; throws libfit::io::InputError.
void WriteFitReportHtml(const std::string& path, const nlohmann::json& report, const std::string& text_report,
                        const std::vector<RenderedPlot>& plots,
                        const std::string& title = "Static deflection calibration report");

}  // namespace libfit::plot

// `deflect fit --html FILE`: one self-contained HTML report from REPORT.json
// (docs/formats.md and whatever the fit adds), the text report and the
// rendered plots.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libfit/plot/fit_plots.hpp"

namespace libfit::plot {

// Sections: key figures, errors side by side (uncompensated / baseline /
// final), effects added, samples, estimates with standard errors (any
// "estimates" array at the top level or in baseline/final), the plots with
// captions, the text report, then every other REPORT.json key as tables.
std::string RenderFitReportHtml(const nlohmann::json& report, const std::string& text_report,
                                const std::vector<RenderedPlot>& plots,
                                const std::string& title = "Static deflection calibration report");

// Writes it atomically; throws libfit::io::InputError.
void WriteFitReportHtml(const std::string& path, const nlohmann::json& report, const std::string& text_report,
                        const std::vector<RenderedPlot>& plots,
                        const std::string& title = "Static deflection calibration report");

// A JSON scalar as table text: integers as such, reals with 6 significant digits.
std::string JsonCellText(const nlohmann::json& v);

}  // namespace libfit::plot

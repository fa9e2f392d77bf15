// Tracker exports (tracker_export.hpp): format names and recognition from
// the header line.
#include <string>

#include "libfit/io/error.hpp"
#include "tracker_export_internal.hpp"

namespace libfit::io {

const char* ToString(ExportFormat f) noexcept {
  switch (f) {
    case ExportFormat::kAuto: return "auto";
    case ExportFormat::kLeica: return "leica";
    case ExportFormat::kPoints: return "points";
  }
  return "?";
}

bool ExportFormatFromString(std::string_view s, ExportFormat* out) noexcept {
  for (ExportFormat f : {ExportFormat::kAuto, ExportFormat::kLeica, ExportFormat::kPoints})
    if (s == ToString(f)) {
      *out = f;
      return true;
    }
  return false;
}

namespace export_text {

ExportFormat DetectFromTable(const Table& t) {
  const Line& h = t.lines.front();
  bool tracker_contract = false, bracket_xyz[3] = {false, false, false}, leica_name = false;
  int axes = 0;
  for (const Cell& c : h.cells) {
    const std::string s(Trim(c.text));
    if (s == "t_s" || s == "X_mm") tracker_contract = tracker_contract || s == "t_s";
    auto [nm, unit] = NameUnit(c.text);
    const std::string k = Lower(nm);
    // Leica writes two blanks before the unit: "X  [mm]".
    if (!unit.empty() && (k == "x" || k == "y" || k == "z") && s.find("  [") != std::string::npos)
      bracket_xyz[k[0] - 'x'] = true;
    if (k == "time stamp" || k == "otg applied" || k.rfind("u(95)", 0) == 0 || k == "image rms") leica_name = true;
    char axis;
    double scale;
    if (AxisName(c.text, &axis, &scale)) ++axes;
  }
  if (tracker_contract) return ExportFormat::kAuto;
  if ((bracket_xyz[0] && bracket_xyz[1] && bracket_xyz[2]) || leica_name) return ExportFormat::kLeica;
  if (axes >= 3) return ExportFormat::kPoints;
  // Headerless point list: text, then three numbers.
  double v;
  if (h.cells.size() >= 4 && h.cells.size() <= 5 && !ParseNumber(h.cells[0].text, t.sep, &v) &&
      ParseNumber(h.cells[1].text, t.sep, &v) && ParseNumber(h.cells[2].text, t.sep, &v) &&
      ParseNumber(h.cells[3].text, t.sep, &v))
    return ExportFormat::kPoints;
  return ExportFormat::kAuto;
}

}  // namespace export_text

ExportFormat DetectExportFormat(std::string_view bytes) {
  try {
    const export_text::Text text = export_text::Decode(bytes, "");
    bool crlf = false;
    const export_text::Table t = export_text::Tabulate(text.utf8, "", &crlf);
    return export_text::DetectFromTable(t);
  } catch (const InputError&) {
    return ExportFormat::kAuto;
  }
}

}  // namespace libfit::io

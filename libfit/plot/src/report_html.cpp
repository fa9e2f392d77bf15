#include "libfit/plot/report_html.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "libfit/io/output_set.hpp"
#include "libfit/plot/html.hpp"

namespace libfit::plot {

using nlohmann::json;

std::string JsonCellText(const json& v) {
  if (v.is_null()) return "-";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer()) return std::to_string(v.get<long long>());
  if (v.is_number_unsigned()) return std::to_string(v.get<unsigned long long>());
  if (v.is_number_float()) {
    const double d = v.get<double>();
    if (!std::isfinite(d)) return "-";
    char b[64];
    std::snprintf(b, sizeof b, "%.6g", d);
    return b;
  }
  if (v.is_string()) return v.get<std::string>();
  if (v.is_array()) {
    std::string s;
    bool all_scalar = true;
    for (const auto& e : v) all_scalar = all_scalar && !e.is_structured();
    if (!all_scalar) return v.dump();
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + JsonCellText(v[i]);
    return s;
  }
  return v.dump();
}

namespace {

bool IsNumber(const json& v) { return v.is_number(); }

// Key/value rows of an object, nested objects flattened as "a: b".
void Flatten(const json& obj, const std::string& prefix, std::vector<std::vector<std::string>>& rows) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    const std::string key = prefix.empty() ? it.key() : prefix + ": " + it.key();
    const json& v = it.value();
    if (v.is_object()) {
      Flatten(v, key, rows);
    } else if (v.is_array() && !v.empty() && v.front().is_object()) {
      rows.push_back({key, std::to_string(v.size()) + " entries (see below)"});
    } else {
      rows.push_back({key, JsonCellText(v)});
    }
  }
}

// An array of objects as a table: columns = union of the objects' keys (first-seen order).
void ArrayTable(HtmlDocument& doc, const json& arr, const std::string& caption,
                const std::vector<std::string>& preferred = {}) {
  std::vector<std::string> cols;
  std::set<std::string> seen;
  for (const auto& k : preferred)
    for (const auto& e : arr)
      if (e.is_object() && e.contains(k) && seen.insert(k).second) {
        cols.push_back(k);
        break;
      }
  for (const auto& e : arr) {
    if (!e.is_object()) continue;
    for (auto it = e.begin(); it != e.end(); ++it)
      if (seen.insert(it.key()).second) cols.push_back(it.key());
  }
  std::vector<bool> numeric(cols.size(), true);
  std::vector<std::vector<std::string>> rows;
  for (const auto& e : arr) {
    std::vector<std::string> r;
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const json* v = e.is_object() && e.contains(cols[c]) ? &e.at(cols[c]) : nullptr;
      if (v && !v->is_null() && !IsNumber(*v)) numeric[c] = false;
      r.push_back(v ? JsonCellText(*v) : "");
    }
    rows.push_back(std::move(r));
  }
  doc.Table(cols, rows, caption, numeric);
}

const json* Find(const json& j, const char* key) {
  return j.is_object() && j.contains(key) ? &j.at(key) : nullptr;
}

std::string Mm(const json* obj, const char* key) {
  if (!obj || !obj->is_object() || !obj->contains(key) || !obj->at(key).is_number()) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.4f mm", obj->at(key).get<double>());
  return b;
}

}  // namespace

std::string RenderFitReportHtml(const json& report, const std::string& text_report, const std::vector<RenderedPlot>& plots,
                                const std::string& title) {
  HtmlDocument doc(title);
  std::set<std::string> done{"format"};
  const json* unc = Find(report, "uncompensated");
  const json* base = Find(report, "baseline");
  const json* fin = Find(report, "final");
  const json* effects = Find(report, "effects");

  // Key figures in one sentence each.
  doc.Heading("Summary");
  std::string model = base && base->contains("model") ? JsonCellText(base->at("model")) : "paper";
  doc.Paragraph("Uncompensated error: rms " + Mm(unc, "rms_mm") + ", max |error| " + Mm(unc, "max_abs_mm") + ".");
  doc.Paragraph("Baseline (" + model + " model, least squares): hold-out rms " + Mm(base, "holdout_rms_mm") + ".");
  const std::size_t n_eff = effects && effects->is_array() ? effects->size() : 0;
  doc.Paragraph("Final model: hold-out rms " + Mm(fin, "holdout_rms_mm") + ", rms " + Mm(fin, "rms_mm") +
                ", max |residual| " + Mm(fin, "max_abs_mm") + "; " +
                (n_eff == 0 ? std::string("no effect added beyond the baseline.")
                            : std::to_string(n_eff) + " effect(s) added by the diagnosis."));
  const json* diag = Find(report, "diagnosis");
  if (diag && diag->is_object() && diag->contains("status"))
    doc.Paragraph("Residual diagnosis: " + JsonCellText(diag->at("status")) + ".");
  if (const json* f = Find(report, "format")) doc.Paragraph("Report format: " + JsonCellText(*f) + ".");

  // Errors side by side.
  {
    const std::vector<std::pair<std::string, const json*>> stages{{"uncompensated", unc}, {"baseline", base}, {"final", fin}};
    std::vector<std::string> cols;
    std::set<std::string> seen;
    for (const char* k : {"rms_mm", "max_abs_mm", "holdout_rms_mm", "holdout_max_mm"})
      for (const auto& [n, o] : stages)
        if (o && o->is_object() && o->contains(k) && seen.insert(k).second) cols.push_back(k);
    for (const auto& [n, o] : stages)
      if (o && o->is_object())
        for (auto it = o->begin(); it != o->end(); ++it)
          if (it.value().is_number() && seen.insert(it.key()).second) cols.push_back(it.key());
    std::vector<std::vector<std::string>> rows;
    for (const auto& [n, o] : stages) {
      std::vector<std::string> r{n};
      for (const auto& c : cols) r.push_back(o && o->is_object() && o->contains(c) ? JsonCellText(o->at(c)) : "");
      rows.push_back(std::move(r));
    }
    std::vector<std::string> header{"stage"};
    header.insert(header.end(), cols.begin(), cols.end());
    std::vector<bool> numeric(header.size(), true);
    numeric[0] = false;
    doc.Heading("Errors: uncompensated, baseline, final");
    doc.Table(header, rows, "", numeric);
    done.insert({"uncompensated", "baseline", "final"});
  }

  doc.Heading("Effects added by the residual diagnosis");
  if (n_eff == 0) {
    doc.Paragraph("None added.");
  } else {
    ArrayTable(doc, *effects, "in the order added",
               {"name", "channels", "compensable", "holdout_rms_before_mm", "holdout_rms_after_mm"});
  }
  done.insert("effects");

  if (const json* s = Find(report, "samples")) {
    std::vector<std::vector<std::string>> rows;
    Flatten(*s, "", rows);
    doc.Heading("Samples");
    doc.Table({"count", "value"}, rows, "", {false, true});
    done.insert("samples");
  }

  // Estimates with standard errors, wherever the report keeps them.
  {
    std::vector<std::pair<std::string, const json*>> found;
    if (const json* e = Find(report, "estimates")) {
      found.emplace_back("final fit", e);
      done.insert("estimates");
    }
    for (const auto& [n, o] : std::vector<std::pair<std::string, const json*>>{{"baseline", base}, {"final", fin}})
      if (const json* e = o ? Find(*o, "estimates") : nullptr) found.emplace_back(n + " fit", e);
    // The same table twice (final = baseline) is shown once.
    if (found.size() == 2 && *found[0].second == *found[1].second) {
      found.pop_back();
      found[0].first = "baseline = final fit";
    }
    for (const auto& [n, e] : found) {
      doc.Heading("Estimates with standard errors (" + n + ")");
      if (e->is_array())
        ArrayTable(doc, *e, "", {"name", "value", "std_error"});
      else if (e->is_object()) {
        std::vector<std::vector<std::string>> rows;
        Flatten(*e, "", rows);
        doc.Table({"parameter", "value"}, rows, "", {false, true});
      }
    }
  }

  if (!plots.empty()) {
    doc.Heading("Plots");
    for (const auto& p : plots) {
      doc.Heading(p.info.title, 3);
      std::string cap = p.info.caption;
      if (p.info.skipped_points) cap += " (" + std::to_string(p.info.skipped_points) + " non-finite value(s) not drawn.)";
      doc.ImagePng(p.png, p.info.title, cap);
    }
  }

  if (!text_report.empty()) {
    doc.Heading("Text report");
    doc.Preformatted(text_report);
  }

  // Everything else of REPORT.json, so nothing the fit reports is hidden.
  bool heading = false;
  for (auto it = report.begin(); report.is_object() && it != report.end(); ++it) {
    if (done.count(it.key())) continue;
    if (!heading) {
      doc.Heading("Details");
      heading = true;
    }
    const json& v = it.value();
    if (v.is_array() && !v.empty() && v.front().is_object()) {
      doc.Heading(it.key(), 3);
      ArrayTable(doc, v, "");
    } else if (v.is_object()) {
      doc.Heading(it.key(), 3);
      std::vector<std::vector<std::string>> rows;
      Flatten(v, "", rows);
      doc.Table({"key", "value"}, rows);
      // Arrays of objects inside (e.g. registration per station) as their own tables.
      for (auto jt = v.begin(); jt != v.end(); ++jt)
        if (jt.value().is_array() && !jt.value().empty() && jt.value().front().is_object())
          ArrayTable(doc, jt.value(), it.key() + ": " + jt.key());
    } else {
      doc.Table({"key", "value"}, {{it.key(), JsonCellText(v)}});
    }
  }
  return doc.Render();
}

void WriteFitReportHtml(const std::string& path, const json& report, const std::string& text_report,
                        const std::vector<RenderedPlot>& plots, const std::string& title) {
  io::WriteFileAtomic(path, RenderFitReportHtml(report, text_report, plots, title));
}

}  // namespace libfit::plot

// The first screen of the HTML fit report: verdict, before / after, the
// effects found, the next step; then the plots with what to look for.
#include <cmath>
#include <string>

#include "libfit/plot/number_format.hpp"
#include "report_html_parts.hpp"

namespace libfit::plot::report {
namespace {

std::string EffectLine(const json& e) {
  const json* c = Get(e, "contribution");
  const bool comp = Bool(&e, "compensable");
  std::string chans;
  if (const json* ch = Get(e, "channels"); ch && ch->is_array())
    for (const auto& x : *ch)
      if (x.is_string()) chans += (chans.empty() ? "" : ", ") + x.get<std::string>();
  std::string s = "<li><b>" + E(Str(&e, "name").empty() ? "unnamed effect" : Str(&e, "name")) + "</b>";
  if (!chans.empty()) s += " (on " + E(chans) + ")";
  s += comp ? " <span class=\"tag comp\">compensable, exported</span>"
            : " <span class=\"tag nuis\">nuisance: fitted, not exported</span>";
  const double before = Num(&e, "holdout_rms_before_mm"), after = Num(&e, "holdout_rms_after_mm");
  std::vector<std::string> parts;
  if (std::isfinite(Num(c, "rms_mm"))) {
    std::string p = "size " + fmt::MmUnit(Num(c, "rms_mm")) + " rms, max " + fmt::MmUnit(Num(c, "max_abs_mm"));
    if (std::isfinite(Num(c, "sigma_rms_mm"))) p += " (&plusmn; " + E(fmt::Se(Num(c, "sigma_rms_mm"))) + " mm)";
    parts.push_back(p);
  }
  if (std::isfinite(before) && std::isfinite(after))
    parts.push_back("hold-out rms " + fmt::Mm(before) + " &rarr; " + fmt::MmUnit(after) + " when added");
  if (!parts.empty()) {
    s += ": ";
    for (std::size_t i = 0; i < parts.size(); ++i) s += (i ? "; " : "") + parts[i];
    s += ".";
  }
  // A tilt's sideways move (diagnosis `lateral`): fitted, not a height.
  if (const json* lat = Get(e, "lateral"); lat && lat->is_array() && !lat->empty()) {
    s += " Lateral part (fitted so it does not tilt the trackers' registration; not a height, not exported):";
    for (const auto& l : *lat) {  // += piecewise: GCC 12 -Wrestrict false positive on " " + std::string
      s += ' ';
      s += E(Str(&l, "axis"));
      s += ' ';
      s += fmt::MmUnit(Num(&l, "rms_mm"));
      s += " rms, max ";
      s += fmt::MmUnit(Num(&l, "max_abs_mm"));
      s += ';';
    }
    s.back() = '.';
  }
  if (!Str(&e, "advice").empty()) s += " <i>Advice:</i> " + E(Str(&e, "advice"));
  return s + "</li>\n";
}

}  // namespace

void Summary(HtmlDocument& doc, const json& r) {
  const json* v = Get(r, "verdict");
  const json* unc = Get(r, "uncompensated");
  const json* base = Get(r, "baseline");
  const json* fin = Get(r, "final");
  const json* noise = Get(r, "noise");
  const json* effects = Get(r, "effects");
  std::string h = "<section id=\"summary\">\n";

  // What was fitted, one line.
  {
    std::string meta;
    if (const json* in = Get(r, "inputs")) {
      std::vector<std::string> logs;
      if (in->is_array())
        for (const auto& x : *in) {
          if (x.is_string()) logs.push_back(x.get<std::string>());
          if (!Str(&x, "path").empty())
            logs.push_back(Str(&x, "path") + (Int(&x, "rows") >= 0 ? " (" + fmt::Count(Int(&x, "rows")) + " rows)" : ""));
        }
      if (const json* l = Get(in, "logs"); l && l->is_array())
        for (const auto& x : *l)
          if (x.is_string()) logs.push_back(x.get<std::string>());
      for (std::size_t i = 0; i < logs.size(); ++i) meta += (i ? ", " : "Log ") + logs[i];
    }
    const json* s = Get(r, "samples");
    if (s) {
      if (!meta.empty()) meta += "; ";
      meta += Plural(Int(s, "groups", 0), "dwell group", "dwell groups") + " from " +
              Plural(Int(s, "stations", 0), "tracker station", "tracker stations");
    }
    if (!Str(fin, "name").empty()) meta += "; exported model " + Str(fin, "name");
    if (!meta.empty()) h += "<p class=\"meta\">" + E(meta) + ".</p>\n";
  }

  // The verdict.
  const std::string status = Str(v, "status");
  h += "<div class=\"verdict " + E(status.empty() ? "none" : status) + "\" id=\"verdict\">\n<div class=\"status\">";
  if (!v) {
    h += "No verdict in this report";
  } else if (!std::isfinite(Num(v, "ratio"))) {
    h += "No verdict: the noise floor could not be estimated";
  } else if (status == "explained") {
    h += "Explained: what the model leaves is at the measurement noise";
  } else {
    h += "Unexplained structure remains";
  }
  h += "</div>\n";
  if (v && std::isfinite(Num(v, "ratio"))) {
    h += "<p>The fitted model leaves " + RmsWithSe(Num(v, "holdout_rms_mm"), Num(v, "holdout_rms_se_mm")) +
         " rms on held-out data, <b>" + E(fmt::Ratio(Num(v, "ratio"))) +
         " &times;</b> the noise floor of " + E(fmt::MmUnit(Num(v, "noise_floor_mm"))) + " (explained up to " +
         E(fmt::General(Num(v, "factor"))) + " &times;).";
    if (const json* cs = Get(v, "correlates"); cs && cs->is_array() && !cs->empty()) {
      h += " What remains depends most on ";
      for (std::size_t k = 0; k < cs->size(); ++k)
        h += std::string(k ? ", " : "") + "<b>" + E(Str(&(*cs)[k], "channel")) + "</b> (" +
             E(fmt::Percent(Num(&(*cs)[k], "variance_explained"))) + " of its variance)";
      h += ".";
    }
    const long long out = Int(v, "outliers_excluded", 0), dw = Int(v, "downweighted_groups", 0);
    if (out > 0) h += " " + E(Plural(out, "outlier dwell group", "outlier dwell groups")) + " left out.";
    if (dw > 0 && out == 0)
      h += " The robust loss down-weights " + E(fmt::Count(dw)) + " of " + E(fmt::Count(Int(v, "groups", 0))) +
           " groups (" + E(fmt::Percent(Num(v, "downweighted_fraction"))) + "): misfit, not outliers.";
    h += "</p>\n";
  } else if (v) {
    h += "<p>" + E(fmt::MmInText(Str(v, "message"))) + "</p>\n";
  }
  h += "</div>\n";

  // Before and after the exported compensation.
  const double ho = std::isfinite(Num(fin, "holdout_rms_mm")) ? Num(fin, "holdout_rms_mm") : Num(v, "exported_holdout_rms_mm");
  const double ho_se = std::isfinite(Num(fin, "holdout_rms_se_mm")) ? Num(fin, "holdout_rms_se_mm")
                                                                     : Num(v, "exported_holdout_rms_se_mm");
  h += "<div class=\"figures\" id=\"before-after\">\n";
  h += "<div class=\"figure-card\"><div class=\"label\">Before: uncompensated sag</div><div class=\"value\">" +
       E(fmt::MmUnit(Num(unc, "rms_mm"))) + " rms</div><div class=\"sub\">max |error| " +
       E(fmt::MmUnit(Num(unc, "max_abs_mm"))) + "</div></div>\n";
  h += "<div class=\"figure-card\"><div class=\"label\">After: the exported compensation, held out</div>"
       "<div class=\"value\">" + RmsWithSe(ho, ho_se) + " rms</div><div class=\"sub\">max |error| " +
       E(fmt::MmUnit(Num(fin, "holdout_max_abs_mm"))) + " held out, " + E(fmt::MmUnit(Num(fin, "max_abs_mm"))) +
       " in the fit; what <code>deflect check</code> should show on a fresh log</div></div>\n";
  {
    const double nf = std::isfinite(Num(v, "noise_floor_mm")) ? Num(v, "noise_floor_mm") : Num(noise, "floor_mm");
    const double gain = Num(unc, "rms_mm") / ho;
    h += "<div class=\"figure-card\"><div class=\"label\">Reduction and noise</div><div class=\"value\">" +
         (std::isfinite(gain) && ho > 0 ? E(fmt::Ratio(gain)) + " &times; smaller" : std::string("n/a")) +
         "</div><div class=\"sub\">noise floor " + E(fmt::MmUnit(nf)) + "; paper model alone " +
         E(fmt::MmUnit(Num(base, "holdout_rms_mm"))) + " held out</div></div>\n";
  }
  h += "</div>\n";

  // Effects found.
  h += "<h2>Effects found beyond the paper's model</h2>\n";
  if (!effects || !effects->is_array() || effects->empty()) {
    h += "<p id=\"effects\">None: the paper's model (12 deltas) holds what the data show.</p>\n";
  } else {
    h += "<ul class=\"effects\" id=\"effects\">\n";
    for (const auto& e : *effects) h += EffectLine(e);
    h += "</ul>\n";
  }

  // Next step.
  std::string next = Str(v, "next_step");
  if (next.empty()) next = "no verdict in this report: check the fit's text output.";
  h += "<div class=\"next-step\" id=\"next-step\"><b>Next step:</b> " + Code(E(fmt::MmInText(next))) + "</div>\n";
  h += "</section>\n";
  doc.Raw(h);
}

void Plots(HtmlDocument& doc, const std::vector<RenderedPlot>& plots) {
  if (plots.empty()) return;
  doc.BeginSection("plots", "Plots");
  for (const auto& p : plots) {
    doc.Heading(p.info.title, 3);
    std::string cap;
    if (!p.info.look_for.empty()) cap += "<b>" + E(p.info.look_for) + "</b>";
    std::string what = p.info.caption;
    if (p.info.skipped_points) what += " (" + fmt::Count(static_cast<long long>(p.info.skipped_points)) + " non-finite value(s) not drawn.)";
    if (!what.empty()) cap += "<span class=\"what\">" + E(what) + "</span>";
    doc.ImagePngHtml(p.png, p.info.title, cap);
  }
  doc.EndSection();
}

}  // namespace libfit::plot::report

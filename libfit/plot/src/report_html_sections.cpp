// The HTML fit report's sections after the first screen: sample accounting,
// registration, estimates (null directions marked), model selection, the
// errors at every stage, fit details.
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>

#include "libfit/plot/number_format.hpp"
#include "report_html_parts.hpp"

namespace libfit::plot::report {
// Rows -> measured -> settled -> used, with what each step drops.
void Samples(HtmlDocument& doc, const json& r, std::set<std::string>& done) {
  const json* s = Get(r, "samples");
  if (!s) return;
  done.insert("samples");
  doc.BeginSection("samples", "Sample accounting");
  const json* bc = Get(s, "by_class");
  auto cls = [&](const char* k) { return std::max<long long>(0, Int(bc, k, 0)); };
  const long long total = Int(s, "total", 0), nomeas = cls("no_measurement"), relock = cls("relock"),
                  dynamic = cls("dynamic"), used = Int(s, "used", 0), trimmed = Int(s, "trimmed", 0),
                  small = Int(s, "small_groups", 0);
  const long long measured = total - nomeas, settled = bc && bc->contains("settled") ? cls("settled") : measured - relock - dynamic;
  std::string h = "<ol class=\"flow\" id=\"sample-flow\">\n";
  auto stage = [&](const char* name, long long n, const std::string& sub) {
    h += "<li class=\"stage\"><div class=\"label\">" + E(name) + "</div><div class=\"value\">" + E(fmt::Count(n)) +
         "</div>" + (sub.empty() ? "" : "<div class=\"sub\">" + E(sub) + "</div>") + "</li>\n";
  };
  auto drop = [&](const std::vector<std::pair<long long, std::string>>& why) {
    std::string t;
    for (const auto& [n, w] : why)
      if (n != 0) t += (t.empty() ? "" : "<br>") + ("&minus;" + E(fmt::Count(n)) + " " + E(w));
    h += "<li class=\"drop\">" + (t.empty() ? std::string("none dropped") : t) + "</li>\n";
  };
  stage("rows in the log", total, "");
  drop({{nomeas, "without a tracker measurement (beam break, direction a station cannot see)"}});
  stage("measured", measured, "");
  drop({{relock, "right after a beam break (re-lock)"}, {dynamic, "moving, or ringing within the settle window"}});
  stage("settled", settled, "");
  const long long other = settled - used - trimmed - small;
  drop({{trimmed, "outliers trimmed within their dwell group"},
        {small, "in dwell groups with too few samples"},
        {other, "not in any dwell group"}});
  stage("used", used, "in " + Plural(Int(s, "groups", 0), "dwell group", "dwell groups"));
  h += "</ol>\n";
  std::string more = Plural(Int(s, "stations", 0), "tracker station", "tracker stations") + ", " +
                     Plural(Int(s, "sessions", 0), "log", "logs") + ".";
  if (Int(s, "downweighted_groups", 0) > 0)
    more += " The robust loss down-weights " + Plural(Int(s, "downweighted_groups", 0), "dwell group", "dwell groups") + ".";
  h += "<p>" + E(more) + "</p>\n";
  // Classes this report does not know, so no count is hidden.
  if (bc && bc->is_object())
    for (auto it = bc->begin(); it != bc->end(); ++it)
      if (!std::set<std::string>{"settled", "no_measurement", "relock", "dynamic"}.count(it.key()))
        h += "<p>Other sample class " + E(it.key()) + ": " + E(fmt::Json(it.value())) + ".</p>\n";
  if (const json* w = Get(s, "warnings"); w && w->is_array() && !w->empty()) {
    h += "<p><b>Warnings:</b></p><ul>";
    for (const auto& x : *w) h += "<li>" + E(fmt::Json(x)) + "</li>";
    h += "</ul>\n";
  }
  if (const json* tb = Get(s, "time_base"); tb && tb->is_array() && !tb->empty()) {
    HtmlTable t;
    t.caption = "How each log's rows were classified";
    t.header = {"log", "sample rate (Hz)", "settle window (s)", "settle basis", "ring-down needs (s)", "beam breaks",
                "motion segments", "time gaps"};
    t.numeric = {false, true, true, false, true, true, true, true};
    for (const auto& x : *tb) {
      const json* st = Get(x, "settle");
      t.rows.push_back({E(Str(&x, "log")), E(fmt::General(Num(&x, "rate_hz"))), E(fmt::Fixed(Num(&x, "settle_s"), 2)),
                        E(Str(st, "basis")), E(fmt::Fixed(Num(st, "needed_s"), 2)),
                        E(fmt::Json(Get(x, "beam_breaks") ? x["beam_breaks"] : json()))
                        , E(fmt::Json(Get(x, "motion_segments") ? x["motion_segments"] : json())),
                        E(fmt::Json(Get(x, "time_gaps") ? x["time_gaps"] : json()))});
    }
    h += Render(t);
  }
  doc.Raw(h);
  doc.EndSection();
}

void Registration(HtmlDocument& doc, const json& r) {
  const json* fin = Get(r, "final");
  const json* reg = Get(fin, "registration");
  if (!reg || !reg->is_array() || reg->empty()) return;
  doc.BeginSection("registration", "Registration per tracker station");
  HtmlTable t;
  t.header = {"station", "leveled", "groups", "3-D residual rms (mm)", "max (mm)", "centre c x (mm)", "c y (mm)",
              "c z (mm)", "rotation (deg)", "noise floor (mm)"};
  t.numeric = {false, false, true, true, true, true, true, true, true, true};
  std::map<std::string, double> floor;
  if (const json* ns = Get(Get(r, "noise"), "stations"); ns && ns->is_array())
    for (const auto& x : *ns) floor[Str(&x, "station")] = Num(&x, "floor_mm");
  for (const auto& st : *reg) {
    const json* res = Get(st, "residual_3d");
    const json* c = Get(st, "c_mm");
    auto ci = [&](std::size_t k) {
      return c && c->is_array() && c->size() > k && (*c)[k].is_number() ? fmt::Mm((*c)[k].get<double>()) : "n/a";
    };
    const std::string name = Str(&st, "station");
    t.rows.push_back({E(name), Bool(&st, "leveled") ? "yes" : "no", E(fmt::Count(Int(res, "n", 0))),
                      E(fmt::Mm(Num(res, "rms_mm"))), E(fmt::Mm(Num(res, "max_abs_mm"))), E(ci(0)), E(ci(1)), E(ci(2)),
                      E(fmt::Fixed(Num(&st, "rotation_angle_deg"), 4)),
                      E(floor.count(name) ? fmt::Mm(floor[name]) : std::string("n/a"))});
  }
  std::string h = Render(t);
  h += "<p>Tracker pose P_tracker = R (P &minus; c): c is the robot-frame point at the tracker origin, the rotation is "
       "R's angle about its axis.</p>\n";
  if (const json* tilt = Get(fin, "robot_tilt")) {
    h += "<p>Robot tilt from gravity (leveled stations): rise " +
         E(fmt::ValueAtSe(Num(tilt, "slope_x_mm_per_m"), Num(tilt, "slope_x_std_mm_per_m"), 3)) + " &plusmn; " +
         E(fmt::Se(Num(tilt, "slope_x_std_mm_per_m"))) + " mm/m along robot +X, " +
         E(fmt::ValueAtSe(Num(tilt, "slope_y_mm_per_m"), Num(tilt, "slope_y_std_mm_per_m"), 3)) + " &plusmn; " +
         E(fmt::Se(Num(tilt, "slope_y_std_mm_per_m"))) + " mm/m along +Y.</p>\n";
  }
  doc.Raw(h);
  doc.EndSection();
}

namespace {

// True when a parameter takes part in a null direction of the fit.
bool InNullDirection(const std::string& name, const json* obs) {
  const json* ni = Get(obs, "non_identifiable");
  if (!ni || !ni->is_array()) return false;
  for (const auto& x : *ni) {
    if (!x.is_string()) continue;
    const std::string s = x.get<std::string>();
    for (std::size_t p = s.find(name); p != std::string::npos; p = s.find(name, p + 1)) {
      const bool left = p == 0 || s[p - 1] == ' ';
      const bool right = p + name.size() == s.size() || s[p + name.size()] == ' ';
      if (left && right) return true;
    }
  }
  return false;
}

std::string EstimatesTable(const json& est, const json* obs, bool* any_null) {
  HtmlTable t;
  t.header = {"parameter", "value", "standard error", "note"};
  t.numeric = {false, true, true, false};
  // The model's parameters first, the station poses after.
  for (int pass = 0; pass < 2; ++pass)
    for (const auto& e : est) {
      const std::string n = Str(&e, "name");
      if ((n.rfind("station[", 0) == 0) != (pass == 1)) continue;
      const double val = Num(&e, "value"), se = Num(&e, "std_error");
      std::string note;
      if (InNullDirection(n, obs)) note = "null direction: not identified by these data";
      else if (!std::isfinite(se)) note = "no standard error";
      if (!note.empty()) *any_null = true;
      const bool mm = n.size() >= 3 && n.compare(n.size() - 3, 3, "_mm") == 0;
      t.rows.push_back({E(n), E(fmt::ValueAtSe(val, se, mm ? 3 : 15)), E(fmt::Se(se)), E(note)});
      t.row_class.push_back(note.empty() ? "" : "null");
    }
  return Render(t);
}

}  // namespace

void Estimates(HtmlDocument& doc, const json& r) {
  const json* base = Get(r, "baseline");
  const json* fin = Get(r, "final");
  const json* fe = Get(fin, "estimates");
  const json* be = Get(base, "estimates");
  if (!fe && !be) return;
  doc.BeginSection("estimates", "Estimates with standard errors");
  std::string h;
  auto block = [&](const char* title, const json* fit, const json* est) {
    if (!est || !est->is_array()) return;
    const json* obs = Get(fit, "observability");
    h += "<h3>" + E(title) + "</h3>\n";
    if (obs) {
      h += "<p>Rank " + E(fmt::Json(Get(obs, "rank") ? (*obs)["rank"] : json())) + " of " +
           E(fmt::Json(Get(obs, "parameters") ? (*obs)["parameters"] : json())) + " parameters, condition number " +
           E(fmt::General(Num(obs, "condition_number"))) + ".</p>\n";
      if (const json* ni = Get(obs, "non_identifiable"); ni && ni->is_array() && !ni->empty()) {
        h += "<p>Not identified by these data:</p><ul>";
        for (const auto& x : *ni) h += "<li>" + E(fmt::Json(x)) + "</li>";
        h += "</ul>\n";
      }
    }
    bool any = false;
    h += EstimatesTable(*est, obs, &any);
  };
  if (fe && be && *fe == *be) {
    block("Exported model (= the paper's baseline)", fin, fe);
  } else {
    block(("Exported model" + (Str(fin, "name").empty() ? std::string() : " (" + Str(fin, "name") + ")")).c_str(), fin, fe);
    block("Baseline: the paper's model", base, be);
  }
  // The baseline's 12 deltas on the paper's grid.
  if (const json* d = Get(base, "delta_mm"); d && d->is_array() && d->size() == 3) {
    HtmlTable t;
    t.caption = "Baseline deltas (mm, value \u00b1 standard error) on the paper's grid";
    t.header = {"z level", "theta -90 deg", "theta 0 deg", "theta 90 deg", "theta 180 deg"};
    t.numeric = {false, true, true, true, true};
    const char* z[3] = {"z = 0", "z = z_m / 2", "z = z_m"};
    for (std::size_t i = 0; i < 3; ++i) {
      std::vector<std::string> row{z[i]};
      for (std::size_t k = 0; k < 4; ++k) {
        const json* c = (*d)[i].is_array() && (*d)[i].size() > k ? &(*d)[i][k] : nullptr;
        const double val = Num(c, "value_mm"), se = Num(c, "std_error_mm");
        row.push_back(E(fmt::ValueAtSe(val, se, 3)) + " &plusmn; " + E(fmt::Se(se)));
      }
      t.rows.push_back(std::move(row));
    }
    h += Render(t);
  }
  doc.Raw(h);
  doc.EndSection();
}

namespace {

// The diagnosis' rounds: the candidates each round held out, the one added.
std::string DiagnosisRounds(const json& r) {
  const json* d = Get(r, "diagnosis");
  const json* rounds = Get(d, "rounds");
  if (!rounds || !rounds->is_array() || rounds->empty()) return {};
  std::string h;
  if (const std::string sel = Str(Get(d, "method"), "selection"); !sel.empty())
    h += "<p>The residual diagnosis adds one effect per round. Selection: " + E(sel) + ".</p>\n";
  for (const auto& rd : *rounds) {
    h += "<h3>Round " + E(fmt::Json(Get(rd, "round") ? rd["round"] : json())) + ": hold-out rms " +
         E(fmt::MmUnit(Num(&rd, "holdout_rms_mm"))) + " before; " + E(fmt::MmInText(Str(&rd, "result"))) + "</h3>\n";
    const json* hs = Get(rd, "holdouts");
    if (!hs || !hs->is_array() || hs->empty()) continue;
    HtmlTable t;
    t.header = {"candidate", "hold-out rms after (mm)", "explains (mm)", "improvement", "z", "accepted",
                "unidentifiable folds"};
    t.numeric = {false, true, true, true, true, false, true};
    const std::string result = Str(&rd, "result");
    for (const auto& c : *hs) {
      const std::string n = Str(&c, "name");
      const bool added = result.rfind("added '" + n + "'", 0) == 0;
      t.rows.push_back({E(n) + (added ? " (added)" : ""), E(fmt::Mm(Num(&c, "holdout_rms_mm"))),
                        E(fmt::Mm(Num(&c, "explained_rms_mm"))), E(fmt::Percent(Num(&c, "relative_improvement"))),
                        E(fmt::Ratio(Num(&c, "z"))), Bool(&c, "accepted") ? "yes" : "no",
                        E(fmt::Count(Int(&c, "unidentifiable_folds", 0)))});
      t.row_class.push_back(added ? "chosen" : "");
    }
    h += Render(t);
  }
  if (!Str(d, "stop_reason").empty()) h += "<p>Stopped: " + E(Str(d, "stop_reason")) + ".</p>\n";
  return h;
}

}  // namespace

void ModelSelection(HtmlDocument& doc, const json& r) {
  const json* ms = Get(r, "model_selection");
  const json* cands = Get(ms, "candidates");
  if (!cands || !cands->is_array() || cands->empty()) {
    const std::string rounds = DiagnosisRounds(r);
    if (rounds.empty()) return;
    doc.BeginSection("model-selection", "Model selection");
    doc.Raw(rounds);
    doc.EndSection();
    return;
  }
  doc.BeginSection("model-selection", "Model selection");
  std::string h;
  if (!Str(ms, "criterion").empty()) h += "<p>Criterion: " + E(Str(ms, "criterion")) + ".</p>\n";
  HtmlTable t;
  t.header = {"candidate", "coefficients", "hold-out rms (mm)", "\u00b1 s.e. (mm)", "hold-out max (mm)", "fit rms (mm)",
              "notes"};
  t.numeric = {false, true, true, true, true, true, false};
  const std::string chosen = Str(ms, "chosen");
  for (const auto& c : *cands) {
    const std::string n = Str(&c, "name");
    std::string notes;
    if (!Bool(&c, "usable")) notes += "not usable. ";
    if (Int(&c, "unidentifiable_folds", 0) > 0)
      notes += Plural(Int(&c, "unidentifiable_folds", 0), "fold", "folds") + " not identifiable. ";
    if (const json* ns = Get(c, "notes"); ns && ns->is_array())
      for (const auto& x : *ns) notes += fmt::MmInText(fmt::Json(x)) + " ";
    t.rows.push_back({E(n) + (n == chosen ? " (chosen)" : ""), E(fmt::Json(Get(c, "coefficients") ? c["coefficients"] : json())),
                      E(fmt::Mm(Num(&c, "holdout_rms_mm"))), E(fmt::Se(Num(&c, "holdout_rms_se_mm"))),
                      E(fmt::Mm(Num(&c, "holdout_max_abs_mm"))), E(fmt::Mm(Num(&c, "rms_mm"))), E(notes)});
    t.row_class.push_back(n == chosen ? "chosen" : "");
  }
  h += Render(t);
  h += DiagnosisRounds(r);
  if (std::isfinite(Num(ms, "between_directions_rms_mm")))
    h += "<p>Between directions (theta folds): " + E(fmt::MmUnit(Num(ms, "between_directions_rms_mm"))) + " rms.</p>\n";
  doc.Raw(h);
  doc.EndSection();
}

void Errors(HtmlDocument& doc, const json& r) {
  const json* unc = Get(r, "uncompensated");
  const json* base = Get(r, "baseline");
  const json* fin = Get(r, "final");
  const json* fitted = Get(fin, "fitted");
  doc.BeginSection("errors", "Vertical error at every stage");
  HtmlTable t;
  t.header = {"stage", "rms (mm)", "max |error| (mm)", "hold-out rms (mm)", "\u00b1 s.e. (mm)", "hold-out max (mm)"};
  t.numeric = {false, true, true, true, true, true};
  auto row = [&](const std::string& name, const json* o, const json* holdout_src) {
    if (!o) return;
    t.rows.push_back({E(name), E(fmt::Mm(Num(o, "rms_mm"))), E(fmt::Mm(Num(o, "max_abs_mm"))),
                      E(fmt::Mm(Num(holdout_src, "holdout_rms_mm"))), E(fmt::Se(Num(holdout_src, "holdout_rms_se_mm"))),
                      E(fmt::Mm(Num(holdout_src, "holdout_max_abs_mm")))});
  };
  row("uncompensated (measured sag)", unc, nullptr);
  row("paper's model (baseline)", base, base);
  row("exported compensation (nuisance terms not applied)", fin, fin);
  if (fitted) row("fitted model with its nuisance terms", fitted, fitted);
  std::string h = Render(t);
  if (const json* e9 = Get(fin, "eq9_second_order"); e9 && std::isfinite(Num(e9, "max_abs_mm")))
    h += "<p>The paper's Eq. 9 (z' = z_r + dz(z_r), <code>--eq9</code>) with the sag fitted at the motor z would "
         "leave max " + E(fmt::MmUnit(Num(e9, "max_abs_mm"))) + " (rms " + E(fmt::MmUnit(Num(e9, "rms_mm"))) +
         ") at these poses; the default exact inverse removes it.</p>\n";
  if (std::isfinite(Num(fin, "predicted_check_rms_mm")))
    h += "<p><code>deflect check</code> on a fresh log of the same program should show about " +
         RmsWithSe(Num(fin, "predicted_check_rms_mm"), Num(fin, "predicted_check_rms_se_mm")) + " rms.</p>\n";
  doc.Raw(h);
  doc.EndSection();
}

void FitDetails(HtmlDocument& doc, const json& r) {
  const json* fin = Get(r, "final");
  const json* sol = Get(fin, "solver");
  doc.BeginSection("fit-details", "Fit details");
  std::string h;
  if (sol)
    h += "<p>Solver: " + E(Str(sol, "termination")) + " after " + E(fmt::Count(Int(sol, "iterations", 0))) +
         " iterations (" + E(fmt::Fixed(Num(sol, "time_s"), 2)) + " s); reduced chi&sup2; " +
         E(fmt::General(Num(sol, "reduced_chi2"))) + "; covariance by " + E(Str(sol, "covariance_algorithm")) + ".</p>\n";
  if (const json* st = Get(r, "strokes"))
    h += "<p>Strokes: x_max " + E(fmt::Fixed(Num(st, "x_max_mm"), 1)) + " mm, z_max " +
         E(fmt::Fixed(Num(st, "z_max_mm"), 1)) + " mm.</p>\n";
  auto list = [&](const std::string& title, const json* a) {
    if (!a || !a->is_array() || a->empty()) return;
    h += "<p><b>" + E(title) + "</b></p><ul>";
    for (const auto& x : *a) h += "<li>" + E(fmt::MmInText(fmt::Json(x))) + "</li>";
    h += "</ul>\n";
  };
  list("Warnings", Get(r, "warnings"));
  list("Baseline notes", Get(Get(r, "baseline"), "notes"));
  list("Exported model notes", Get(fin, "notes"));
  // Strongly correlated pairs, one row per parameter.
  if (const json* sp = Get(Get(fin, "correlations"), "strong_pairs"); sp && sp->is_array() && !sp->empty()) {
    std::vector<std::pair<std::string, std::string>> rows;
    for (const auto& x : *sp) {
      const std::string a = Str(&x, "a"), b = Str(&x, "b") + " (" + fmt::Fixed(Num(&x, "rho"), 3) + ")";
      auto it = std::find_if(rows.begin(), rows.end(), [&](const auto& r) { return r.first == a; });
      if (it == rows.end()) rows.emplace_back(a, b);
      else it->second += ", " + b;
    }
    HtmlTable t;
    t.caption = "Strongly correlated parameters (|rho| >= 0.9): " + fmt::Count(static_cast<long long>(sp->size())) + " pairs";
    t.header = {"parameter", "correlated with (rho)"};
    for (const auto& [a, b] : rows) t.rows.push_back({E(a), E(b)});
    h += Render(t);
  }
  doc.Raw(h);
  doc.EndSection();
}

}  // namespace libfit::plot::report

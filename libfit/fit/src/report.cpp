#include "libfit/fit/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "libfit/model/paper.hpp"

namespace libfit::fit {
namespace {

using nlohmann::json;

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string F(const json& j, int prec = 4) {
  if (!j.is_number()) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, j.get<double>());
  return b;
}

json HoldoutToJson(const HoldoutResult& h) {
  json f = json::array();
  for (double v : h.fold_rms_mm) f.push_back(Num(v));
  return {{"folds_by", ToString(h.kind)}, {"folds", h.folds}, {"groups", h.groups}, {"rms_mm", Num(h.rms_mm)},
          {"max_abs_mm", Num(h.max_abs_mm)}, {"fold_rms_mm", f}, {"failed_folds", h.failed_folds},
          {"unidentifiable_folds", h.unidentifiable_folds}, {"notes", h.notes}};
}

json ModelToJson(const model::Model& m) {
  json blocks = json::array();
  for (const auto& b : m.blocks()) {
    json factors = json::array();
    for (const auto& f : b.factors)
      factors.push_back({{"variable", m.variables()[static_cast<std::size_t>(f.variable)]},
                         {"basis", model::ToString(f.basis.kind())},
                         {"size", f.basis.size()}});
    json c = json::array();
    for (int k = 0; k < b.size; ++k) c.push_back(m.coefficients()[static_cast<std::size_t>(b.offset + k)]);
    blocks.push_back({{"name", b.name}, {"compensable", b.compensable}, {"factors", factors}, {"coefficients", c}});
    if (b.axis != model::kAxisSag) blocks.back()["axis"] = b.axis == model::kAxisX ? "x" : "y";
    if (b.links.empty()) continue;
    json links = json::array();
    for (const auto& l : b.links)
      links.push_back({{"coefficient", l.coefficient},
                       {"block", l.block < 0 ? b.name : m.blocks()[static_cast<std::size_t>(l.block)].name},
                       {"source", l.source}, {"weight", l.weight}});
    blocks.back()["links"] = links;
  }
  return {{"variables", m.variables()}, {"blocks", blocks}, {"coefficients", m.num_coefficients()}};
}

}  // namespace

ResidualStats ComputeResidualStats(const std::vector<double>& v) {
  double ss = 0.0, mx = 0.0, s = 0.0;
  int n = 0;
  std::vector<double> a;
  for (double x : v) {
    if (!std::isfinite(x)) continue;
    ss += x * x;
    s += x;
    mx = std::max(mx, std::abs(x));
    a.push_back(std::abs(x));
    ++n;
  }
  ResidualStats out;
  out.n = n;
  if (n == 0) return out;
  std::sort(a.begin(), a.end());
  out.rms_mm = std::sqrt(ss / n);
  out.max_abs_mm = mx;
  out.mean_mm = s / n;
  out.p95_abs_mm = a[static_cast<std::size_t>(std::min<double>(n - 1, std::ceil(0.95 * n) - 1))];
  return out;
}

json StatsToJson(const ResidualStats& st) {
  if (st.n == 0) return {{"n", 0}, {"rms_mm", nullptr}, {"max_abs_mm", nullptr}};
  return {{"n", st.n}, {"rms_mm", st.rms_mm}, {"max_abs_mm", st.max_abs_mm}, {"mean_mm", st.mean_mm},
          {"p95_abs_mm", st.p95_abs_mm}};
}

// What z' = z_r + dz(z_r) (docs/model.md, paper Eq. 9) leaves when the
// exported sag model is, as fitted, the sag at the motor z: the fork then
// sags dz(z') instead of dz(z_r), a height error of dz(z_r + dz) - dz(z_r)
// (~ dz d(dz)/dz). Evaluated at the fit's active groups, z_r = their z.
static json Eq9SecondOrder(const FitProblem& problem, const FitResult& r) {
  const model::Model& m = r.model;
  const std::vector<int> chmap = ModelChannelMap(problem, m);
  const int nv = m.num_variables();
  std::vector<double> in(static_cast<std::size_t>(nv)), e;
  for (std::size_t g = 0; g < problem.groups.size() && g < r.residuals.size(); ++g) {
    if (!r.residuals[g].active) continue;
    for (int k = 0; k < nv; ++k) in[static_cast<std::size_t>(k)] = problem.channel(static_cast<int>(g), chmap[static_cast<std::size_t>(k)]);
    const double dz = m.EvaluateCompensable(in.data());
    in[model::kSlotZ] += dz;
    const double err = m.EvaluateCompensable(in.data()) - dz;
    if (std::isfinite(err)) e.push_back(err);
  }
  return StatsToJson(ComputeResidualStats(e));
}

std::vector<double> ExportedResidual(const FitProblem& problem, const FitResult& r) {
  const model::Model& m = r.model;
  std::vector<double> out;
  if (r.residuals.size() != problem.groups.size()) return out;
  const std::vector<int> chmap = ModelChannelMap(problem, m);
  std::vector<double> in(chmap.size());
  for (std::size_t g = 0; g < problem.groups.size(); ++g) {
    const GroupResidual& res = r.residuals[g];
    if (!res.active) continue;
    for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = problem.channel(static_cast<int>(g), chmap[k]);
    // vertical = measured - (z - sag); leaving the nuisance sag out raises the
    // prediction by it: residual - nuisance.
    const double nuisance = m.Evaluate(in.data()) - m.EvaluateCompensable(in.data());
    out.push_back(res.vertical_mm - (std::isfinite(nuisance) ? nuisance : 0.0));
  }
  return out;
}

json NoiseToJson(const NoiseFloor& n) {
  json st = json::array();
  for (const auto& s : n.stations)
    st.push_back({{"station", s.label}, {"groups", s.groups}, {"floor_mm", Num(s.floor_mm)},
                  {"sample_scatter_mm", Num(s.sample_scatter_mm)}, {"lag1", {s.lag1[0], s.lag1[1], s.lag1[2]}}});
  return {{"floor_mm", Num(n.floor_mm)}, {"floor_se_mm", Num(n.floor_se_mm)}, {"groups", n.groups},
          {"method", n.method}, {"stations", st}};
}

json FitToJson(const FitProblem& problem, const FitResult& r, bool with_groups) {
  json j;
  const auto& s = r.summary;
  json trace = json::array();
  for (const auto& it : s.trace)
    trace.push_back({{"iteration", it.iteration}, {"cost", it.cost}, {"gradient_max_norm", it.gradient_max_norm},
                     {"step_norm", it.step_norm}});
  j["solver"] = {{"usable", s.usable}, {"termination", s.termination}, {"message", s.message},
                 {"iterations", s.iterations}, {"initial_cost", Num(s.initial_cost)}, {"final_cost", Num(s.final_cost)},
                 {"time_s", s.time_s}, {"groups", s.groups}, {"downweighted_groups", s.downweighted_groups},
                 {"loss_threshold_whitened", Num(s.loss_scale)}, {"chi2", Num(s.chi2)}, {"dof", s.dof},
                 {"reduced_chi2", Num(s.reduced_chi2)}, {"covariance_algorithm", s.covariance_algorithm},
                 {"covariance_message", s.covariance_message}, {"trace", trace}};
  json est = json::array();
  for (const auto& e : r.estimates) est.push_back({{"name", e.name}, {"value", Num(e.value)}, {"std_error", Num(e.std_error)}});
  j["estimates"] = est;
  j["model"] = ModelToJson(r.model);
  // Correlations: the offsets and coefficients in full; strong pairs overall.
  const int np = static_cast<int>(r.parameter_names.size());
  if (r.covariance.rows() == np && np > 0) {
    Eigen::VectorXd sd = r.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
    json strong = json::array();
    for (int a = 0; a < np; ++a)
      for (int b = a + 1; b < np; ++b) {
        if (!(sd[a] > 0 && sd[b] > 0)) continue;
        const double rho = r.covariance(a, b) / (sd[a] * sd[b]);
        if (std::abs(rho) >= 0.9)
          strong.push_back({{"a", r.parameter_names[static_cast<std::size_t>(a)]},
                            {"b", r.parameter_names[static_cast<std::size_t>(b)]}, {"rho", rho}});
      }
    int first = 0;
    while (first < np && r.parameter_names[static_cast<std::size_t>(first)].rfind("station[", 0) == 0) ++first;
    json names = json::array(), mat = json::array();
    for (int a = first; a < np; ++a) {
      names.push_back(r.parameter_names[static_cast<std::size_t>(a)]);
      json row = json::array();
      for (int b = first; b < np; ++b)
        row.push_back(sd[a] > 0 && sd[b] > 0 ? json(r.covariance(a, b) / (sd[a] * sd[b])) : json(nullptr));
      mat.push_back(row);
    }
    j["correlations"] = {{"parameters", names}, {"matrix", mat}, {"strong_pairs", strong}};
  }
  const auto& ob = r.observability;
  j["observability"] = {{"singular_values", ob.singular_values}, {"condition_number", Num(ob.condition_number)},
                        {"rank", ob.rank}, {"parameters", np}, {"non_identifiable", ob.non_identifiable}};
  json reg = json::array();
  for (std::size_t si = 0; si < r.poses.size(); ++si) {
    const auto& p = r.poses[si];
    const Eigen::Vector3d c = p.c_mm();
    const Eigen::AngleAxisd aa(p.q);
    std::vector<double> res;
    for (int g = 0; g < problem.num_groups(); ++g)
      if (problem.groups[static_cast<std::size_t>(g)].station == static_cast<int>(si) && r.residuals[static_cast<std::size_t>(g)].active)
        res.push_back(r.residuals[static_cast<std::size_t>(g)].r_tracker_mm.norm());
    reg.push_back({{"station", problem.stations[si].label}, {"observed", p.observed},
                   {"leveled", problem.stations[si].leveled},
                   {"c_mm", {c.x(), c.y(), c.z()}}, {"quaternion_xyzw", {p.q.x(), p.q.y(), p.q.z(), p.q.w()}},
                   {"rotation_angle_deg", aa.angle() * 180.0 / M_PI},
                   {"rotation_axis", {aa.axis().x(), aa.axis().y(), aa.axis().z()}},
                   {"residual_3d", StatsToJson(ComputeResidualStats(res))}});
  }
  j["registration"] = reg;
  if (r.robot_tilt.estimated) {
    const RobotTilt& t = r.robot_tilt;
    json st = json::array(), res = json::array();
    for (std::size_t k = 0; k < t.stations.size(); ++k) {
      st.push_back(problem.stations[static_cast<std::size_t>(t.stations[k])].label);
      res.push_back(t.level_residual_arcsec[k]);
    }
    j["robot_tilt"] = {{"leveled_stations", st}, {"level_residual_arcsec", res}, {"level_sigma_arcsec", t.level_sigma_arcsec},
                       {"slope_x_mm_per_m", t.slope_x_mm_per_m}, {"slope_x_std_mm_per_m", Num(t.slope_x_std_mm_per_m)},
                       {"slope_y_mm_per_m", t.slope_y_mm_per_m}, {"slope_y_std_mm_per_m", Num(t.slope_y_std_mm_per_m)},
                       {"angle_deg", t.angle_deg()}};
  }
  j["offsets"] = {{"r0_mm", r.r0_mm}, {"e_mm", r.e_mm}};
  std::vector<double> vert;
  for (const auto& g : r.residuals)
    if (g.active) vert.push_back(g.vertical_mm);
  j["residual_vertical"] = StatsToJson(ComputeResidualStats(vert));
  if (with_groups) {
    json groups = json::array();
    for (int g = 0; g < problem.num_groups(); ++g) {
      const auto& gr = problem.groups[static_cast<std::size_t>(g)];
      const auto& rr = r.residuals[static_cast<std::size_t>(g)];
      groups.push_back({{"t_s", gr.t_s}, {"station", gr.station}, {"pass", gr.pass}, {"count", gr.count},
                        {"z_mm", gr.z_mm}, {"x_mm", gr.x_mm}, {"theta_deg", gr.theta_deg}, {"T_mm", gr.T_mm},
                        {"vertical_mm", Num(rr.vertical_mm)}, {"weight", rr.weight}, {"active", rr.active}});
    }
    j["groups"] = groups;
  }
  return j;
}

json BuildReport(const ReportInput& in) {
  const FitProblem& p = *in.problem;
  json j;
  j["format"] = "deflect-report/1";
  json samples = {{"total", p.counts.total}, {"used", p.counts.used}, {"trimmed", p.counts.trimmed},
                  {"small_groups", p.counts.small_groups}, {"groups", p.num_groups()},
                  {"stations", p.stations.size()}, {"sessions", p.sessions.size()}};
  json by_class = json::object();
  for (const auto& [k, v] : p.counts.by_class) by_class[k] = v;
  samples["by_class"] = by_class;
  for (const auto& [k, v] : p.counts.by_class) samples[k] = v;
  samples["downweighted_groups"] = in.final_fit.fit.summary.downweighted_groups;
  // How each log's rows were classified: time base and settle window.
  json timing = json::array();
  for (std::size_t si = 0; si < p.counts.classification.size(); ++si) {
    const prep::ClassifySummary& c = p.counts.classification[si];
    const prep::TimeBase& tb = c.time_base;
    const prep::SettleEstimate& st = c.settle;
    json curve = json::array();
    for (const prep::RingdownBin& b : st.curve) curve.push_back({{"tau_s", b.tau_s}, {"rms_mm", b.rms_mm}, {"dwells", b.dwells}});
    timing.push_back(
        {{"log", si < p.sessions.size() ? p.sessions[si] : std::string()}, {"period_s", Num(tb.period_s)},
         {"rate_hz", Num(tb.rate_hz())}, {"median_step_s", Num(tb.median_step_s)}, {"quantum_s", Num(tb.quantum_s)},
         {"jitter_s", Num(tb.jitter_s)}, {"gap_s", Num(tb.gap_s)}, {"time_gaps", c.time_gaps},
         {"repeated_stamps", tb.repeated}, {"difference_span_s", Num(c.span_s)}, {"beam_breaks", c.beam_breaks},
         {"motion_segments", c.motion_segments}, {"stalled_rows", c.stalled_rows}, {"settle_s", Num(st.window_s)},
         {"settle", {{"basis", st.basis}, {"default_s", Num(st.default_s)}, {"needed_s", Num(st.needed_s)},
                     {"extrapolated", st.extrapolated}, {"noise_mm", Num(st.noise_mm)},
                     {"ringing_at_stop_mm", Num(st.ringing_at_stop_mm)},
                     {"ringing_at_window_mm", Num(st.ringing_at_window_mm)}, {"decay_per_s", Num(st.decay_per_s)},
                     {"dwell_median_s", Num(st.dwell_median_s)}, {"dwells", st.dwells}, {"ringdown", curve}}}});
  }
  samples["time_base"] = timing;
  samples["warnings"] = p.counts.warnings;
  j["samples"] = samples;

  // Uncompensated: the measured sag (what nothing compensated would leave),
  // from the final registration.
  std::vector<double> unc;
  for (const auto& g : in.final_fit.fit.residuals)
    if (g.active) unc.push_back(g.measured_sag_mm);
  j["uncompensated"] = StatsToJson(ComputeResidualStats(unc));

  json base = FitToJson(p, in.baseline.fit);
  base["model"] = "paper";
  base["model_detail"] = ModelToJson(in.baseline.fit.model);
  base["holdout_rms_mm"] = Num(in.baseline.holdout.rms_mm);
  base["holdout_max_abs_mm"] = Num(in.baseline.holdout.max_abs_mm);
  base["holdout"] = HoldoutToJson(in.baseline.holdout);
  base["rms_mm"] = Num(in.baseline.fit.rms_vertical_mm);
  base["max_abs_mm"] = Num(in.baseline.fit.max_abs_vertical_mm);
  base["notes"] = in.baseline.notes;
  const model::Deltas d = model::PaperDeltas(in.baseline.fit.model);
  json dj = json::array();
  for (int i = 0; i < 3; ++i) {
    json row = json::array();
    for (int k = 0; k < 4; ++k)
      row.push_back({{"value_mm", d[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)]},
                     {"std_error_mm", Num(in.baseline.fit.CoefficientStdError(i * 4 + k))}});
    dj.push_back(row);
  }
  base["delta_mm"] = dj;
  j["baseline"] = base;
  j["effects"] = in.effects.is_array() ? in.effects : json::array();
  if (!in.diagnosis.is_null()) j["diagnosis"] = in.diagnosis;
  if (!in.candidates.empty()) {
    json c = json::array();
    for (const auto& m : in.candidates)
      c.push_back({{"name", m.name}, {"coefficients", m.fit.model.num_coefficients()},
                   {"usable", m.fit.summary.usable}, {"rms_mm", Num(m.fit.rms_vertical_mm)},
                   {"holdout_rms_mm", Num(m.holdout.rms_mm)}, {"holdout_rms_se_mm", Num(m.holdout.rms_se_mm)},
                   {"holdout_max_abs_mm", Num(m.holdout.max_abs_mm)},
                   {"unidentifiable_folds", m.holdout.unidentifiable_folds}, {"notes", m.notes}});
    j["model_selection"] = {{"criterion", "hold-out rms by " + in.selection_folds +
                                              " folds; the fewest coefficients within the best rms plus its standard error"},
                            {"folds", in.selection_folds}, {"candidates", c}, {"chosen", in.selected.empty() ? in.final_fit.name : in.selected}};
    if (in.selection_folds == "theta")
      j["model_selection"]["between_directions_rms_mm"] = Num(in.between_directions_rms_mm);
  }
  // final: the exported compensation, what `deflect compensate` applies. Its
  // residual is the fit's with the nuisance terms left uncompensated.
  json fin = FitToJson(p, in.final_fit.fit);
  const HoldoutResult& eh = in.exported_holdout ? *in.exported_holdout : in.final_fit.holdout;
  const std::vector<double> exported = ExportedResidual(p, in.final_fit.fit);
  const ResidualStats es = ComputeResidualStats(exported);
  fin["name"] = in.final_fit.name;
  fin["holdout_rms_mm"] = Num(eh.rms_mm);
  fin["holdout_rms_se_mm"] = Num(eh.rms_se_mm);
  fin["holdout_max_abs_mm"] = Num(eh.max_abs_mm);
  fin["holdout"] = HoldoutToJson(eh);
  fin["rms_mm"] = Num(es.rms_mm);
  fin["max_abs_mm"] = Num(es.max_abs_mm);
  // What a fresh log of the same program should show through `deflect check`.
  if (in.predicted_check) {
    fin["predicted_check_rms_mm"] = Num(in.predicted_check->rms_mm);
    fin["predicted_check_rms_se_mm"] = Num(in.predicted_check->se_mm);
    fin["predicted_check"] = {{"in_sample_rms_mm", Num(in.predicted_check->in_sample_rms_mm)},
                              {"optimism_mm", Num(in.predicted_check->optimism_mm)}};
  } else {
    fin["predicted_check_rms_mm"] = Num(eh.rms_mm);
    fin["predicted_check_rms_se_mm"] = Num(eh.rms_se_mm);
  }
  // The fitted model with its nuisance terms (what the verdict judges).
  fin["fitted"] = {{"rms_mm", Num(in.final_fit.fit.rms_vertical_mm)},
                   {"max_abs_mm", Num(in.final_fit.fit.max_abs_vertical_mm)},
                   {"holdout_rms_mm", Num(in.final_fit.holdout.rms_mm)},
                   {"holdout_rms_se_mm", Num(in.final_fit.holdout.rms_se_mm)},
                   {"holdout", HoldoutToJson(in.final_fit.holdout)}};
  fin["notes"] = in.final_fit.notes;
  fin["eq9_second_order"] = Eq9SecondOrder(p, in.final_fit.fit);
  j["final"] = fin;
  if (in.noise) j["noise"] = NoiseToJson(*in.noise);
  if (!in.verdict.is_null()) j["verdict"] = in.verdict;
  j["strokes"] = {{"x_max_mm", p.x_max_mm}, {"z_max_mm", p.z_max_mm}};
  j["warnings"] = p.warnings;
  j["inputs"] = in.inputs;
  if (!in.clock.is_null()) j["clock"] = in.clock;
  j["options"] = in.options;
  return j;
}

std::string FormatTextReport(const json& r) {
  std::ostringstream os;
  const auto& s = r["samples"];
  os << "deflect fit report\n";
  if (r.contains("verdict") && r["verdict"].is_object()) {
    const auto& v = r["verdict"];
    os << "  verdict: " << v.value("message", std::string("?")) << "\n";
    os << "  after compensation (hold-out of the exported file): " << F(r["final"]["holdout_rms_mm"]) << " mm rms (+- "
       << F(r["final"]["holdout_rms_se_mm"]) << "); uncompensated " << F(r["uncompensated"]["rms_mm"]) << " mm rms\n";
    os << "  a fresh log's `deflect check` should show " << F(r["final"]["predicted_check_rms_mm"]) << " mm rms (+- "
       << F(r["final"]["predicted_check_rms_se_mm"]) << ")\n";
    os << "  next step: " << v.value("next_step", std::string()) << "\n\n";
  }
  os << "  samples: " << s["total"] << " total, " << s["used"] << " used in " << s["groups"] << " dwell groups ("
     << s["trimmed"] << " trimmed, " << s["downweighted_groups"] << " groups down-weighted)";
  os << "; by class:";
  for (const auto& [k, v] : s["by_class"].items()) os << " " << k << " " << v;
  os << "\n";
  for (const auto& tb : s.value("time_base", json::array()))
    os << "  time base of " << tb.value("log", std::string()) << ": period " << F(tb["period_s"], 6) << " s, quantum "
       << F(tb["quantum_s"], 6) << " s, gap above " << F(tb["gap_s"], 6) << " s; settle window " << F(tb["settle_s"], 2)
       << " s (" << tb["settle"].value("basis", std::string()) << ", ring-down needs " << F(tb["settle"]["needed_s"], 2)
       << " s)\n";
  for (const auto& w : s.value("warnings", json::array())) os << "  warning: " << w.get<std::string>() << "\n";
  if (r.contains("clock")) os << "  clock offset: " << F(r["clock"].value("offset_s", json()), 6) << " s\n";
  os << "  strokes: x_max " << F(r["strokes"]["x_max_mm"], 1) << " mm, z_max " << F(r["strokes"]["z_max_mm"], 1) << " mm\n";
  for (const auto& w : r.value("warnings", json::array())) os << "  warning: " << w.get<std::string>() << "\n";
  os << "\n";
  os << "  vertical error (mm)          rms      max |.|   hold-out rms\n";
  auto line = [&](const char* name, const json& rms, const json& mx, const json& ho) {
    char b[160];
    std::snprintf(b, sizeof b, "  %-26s %8s   %8s   %8s\n", name, F(rms).c_str(), F(mx).c_str(), F(ho).c_str());
    os << b;
  };
  line("uncompensated", r["uncompensated"]["rms_mm"], r["uncompensated"]["max_abs_mm"], json());
  line("baseline (paper, 12 delta)", r["baseline"]["rms_mm"], r["baseline"]["max_abs_mm"], r["baseline"]["holdout_rms_mm"]);
  const std::string final_name = r["final"].value("name", std::string("?"));
  std::string final_label = "final (";
  final_label += final_name + ")";
  // A long model name goes on its own line: the column is 26 wide.
  line(final_label.size() <= 26 ? final_label.c_str() : "final", r["final"]["rms_mm"], r["final"]["max_abs_mm"],
       r["final"]["holdout_rms_mm"]);
  if (final_label.size() > 26) os << "  final model: " << final_name << "\n";
  os << "  hold-out folds by " << r["final"]["holdout"]["folds_by"].get<std::string>() << " ("
     << r["final"]["holdout"]["folds"] << " folds)\n";
  if (r["final"].contains("eq9_second_order"))
    os << "  z' = z_r + dz(z_r) (Eq. 9) with the sag fitted at the motor z leaves max "
       << F(r["final"]["eq9_second_order"]["max_abs_mm"]) << " mm (rms " << F(r["final"]["eq9_second_order"]["rms_mm"])
       << " mm) at these poses; the default exact inverse (not --eq9) removes it\n";
  os << "\n";
  os << "  effects added by the diagnosis: " << (r["effects"].empty() ? "none" : "") << "\n";
  for (const auto& e : r["effects"])
    os << "    " << e.value("name", std::string("?")) << " [" << (e.value("compensable", false) ? "compensable" : "nuisance")
       << "] hold-out " << F(e.value("holdout_rms_before_mm", json())) << " -> " << F(e.value("holdout_rms_after_mm", json()))
       << " mm\n";
  if (r.contains("model_selection")) {
    os << "\n  model selection (hold-out rms, mm):\n";
    for (const auto& c : r["model_selection"]["candidates"])
      os << "    " << F(c["holdout_rms_mm"]) << "  " << c["name"].get<std::string>() << " (" << c["coefficients"] << " coeff.)\n";
    os << "    chosen: " << r["model_selection"]["chosen"].get<std::string>() << "\n";
  }
  for (const char* part : {"baseline", "final"}) {
    const auto& b = r[part];
    if (b.contains("notes") && !b["notes"].empty()) {
      os << "\n  " << part << " model notes:\n";
      for (const auto& n : b["notes"]) os << "    " << n.get<std::string>() << "\n";
    }
  }
  const auto& f = r["final"];
  os << "\n  solver: " << f["solver"]["termination"].get<std::string>() << " after " << f["solver"]["iterations"]
     << " iterations, " << F(f["solver"]["time_s"], 3) << " s; reduced chi2 " << F(f["solver"]["reduced_chi2"], 3)
     << "; covariance " << f["solver"]["covariance_algorithm"].get<std::string>() << "\n";
  os << "  observability: rank " << f["observability"]["rank"] << " of " << f["observability"]["parameters"]
     << ", condition number " << F(f["observability"]["condition_number"], 1) << "\n";
  for (const auto& n : f["observability"]["non_identifiable"]) os << "    not identifiable: " << n.get<std::string>() << "\n";
  os << "\n  registration (c_s, mm; rotation angle, deg):\n";
  for (const auto& st : f["registration"])
    os << "    " << st["station"].get<std::string>() << ": c = (" << F(st["c_mm"][0], 3) << ", " << F(st["c_mm"][1], 3)
       << ", " << F(st["c_mm"][2], 3) << "), angle " << F(st["rotation_angle_deg"], 5) << ", 3-D residual rms "
       << F(st["residual_3d"]["rms_mm"]) << (st.value("leveled", false) ? " [leveled]" : "") << "\n";
  if (f.contains("robot_tilt")) {
    const auto& t = f["robot_tilt"];
    os << "  robot tilt from gravity (leveled stations, level sigma " << F(t["level_sigma_arcsec"], 1)
       << " arcsec): rise " << F(t["slope_x_mm_per_m"], 4) << " +- " << F(t["slope_x_std_mm_per_m"], 4)
       << " mm/m along robot +X, " << F(t["slope_y_mm_per_m"], 4) << " +- " << F(t["slope_y_std_mm_per_m"], 4)
       << " mm/m along +Y\n";
    const double sig = t["level_sigma_arcsec"].get<double>();
    for (std::size_t k = 0; k < t["leveled_stations"].size(); ++k) {
      const double res = t["level_residual_arcsec"][k].get<double>();
      os << "    " << t["leveled_stations"][k].get<std::string>() << ": Z axis " << F(t["level_residual_arcsec"][k], 2)
         << " arcsec from gravity" << (res > 3.0 * sig ? " -- more than 3 level sigmas: was it leveled? did it move?" : "")
         << "\n";
    }
  }
  os << "\n  estimates (value +- std error):\n";
  for (const auto& e : f["estimates"]) {
    const std::string n = e["name"].get<std::string>();
    if (n.rfind("station[", 0) == 0) continue;
    char b[200];
    std::snprintf(b, sizeof b, "    %-28s %12s +- %s\n", n.c_str(), F(e["value"], 5).c_str(), F(e["std_error"], 5).c_str());
    os << b;
  }
  return os.str();
}

}  // namespace libfit::fit

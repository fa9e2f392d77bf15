#include "libfit/diag/diagnose.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>

#include "libfit/diag/stats.hpp"
#include "libfit/fit/report.hpp"
#include "libfit/io/progress.hpp"

namespace libfit::diag {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

// Design matrix (rows: groups) of a model's blocks on the problem; rows with a
// non-finite input are NaN.
Eigen::MatrixXd Design(const fit::FitProblem& p, const model::Model& m, const std::vector<int>& rows) {
  const std::vector<int> chmap = fit::ModelChannelMap(p, m);
  const int nv = m.num_variables(), nc = m.num_coefficients();
  Eigen::MatrixXd D(static_cast<Eigen::Index>(rows.size()), nc);
  std::vector<double> in(static_cast<std::size_t>(nv)), row(static_cast<std::size_t>(std::max(nc, 1)));
  for (std::size_t r = 0; r < rows.size(); ++r) {
    bool finite = true;
    for (int k = 0; k < nv; ++k) {
      in[static_cast<std::size_t>(k)] = p.channel(rows[r], chmap[static_cast<std::size_t>(k)]);
      finite = finite && std::isfinite(in[static_cast<std::size_t>(k)]);
    }
    if (!finite) {
      D.row(static_cast<Eigen::Index>(r)).setConstant(kNaN);
      continue;
    }
    m.DesignRow(in.data(), row.data());
    for (int k = 0; k < nc; ++k) D(static_cast<Eigen::Index>(r), k) = row[static_cast<std::size_t>(k)];
  }
  return D;
}

model::Model OneBlock(const Candidate& c) { return WithCandidate(model::Model(), c); }

bool HasBlock(const model::Model& m, const std::string& name) {
  for (const auto& b : m.blocks())
    if (b.name == name) return true;
  return false;
}

// Orthonormal basis of the column space of A (rank by column-pivoted QR).
Eigen::MatrixXd OrthoBasis(const Eigen::MatrixXd& A, double tol = 1e-9) {
  if (A.cols() == 0) return Eigen::MatrixXd(A.rows(), 0);
  Eigen::MatrixXd S = A;
  for (Eigen::Index k = 0; k < S.cols(); ++k) {
    const double n = S.col(k).norm();
    if (n > 0) S.col(k) /= n;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(S);
  qr.setThreshold(tol);
  const Eigen::Index r = qr.rank();
  Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(S.rows(), r);
  return Q;
}

std::vector<double> InSampleVertical(const fit::ModelFit& m) {
  std::vector<double> v;
  for (const auto& r : m.fit.residuals) v.push_back(r.active ? r.vertical_mm : kNaN);
  return v;
}

json ErrorsJson(const fit::ModelFit& m) {
  return {{"rms_mm", Num(m.fit.rms_vertical_mm)}, {"max_abs_mm", Num(m.fit.max_abs_vertical_mm)},
          {"holdout_rms_mm", Num(m.holdout.rms_mm)}, {"holdout_max_abs_mm", Num(m.holdout.max_abs_mm)},
          {"coefficients", m.fit.model.num_coefficients()}};
}

// The added block's contribution over the groups, its propagated sigma and its estimates.
json BlockJson(const fit::FitProblem& p, const fit::ModelFit& m, const std::string& name) {
  const model::Model& mod = m.fit.model;
  const model::Block* blk = nullptr;
  for (const auto& b : mod.blocks())
    if (b.name == name) blk = &b;
  json j;
  if (!blk) return j;
  json est = json::array();
  const std::string prefix = name + "[";
  for (const auto& e : m.fit.estimates)
    if (e.name.rfind(prefix, 0) == 0) est.push_back({{"name", e.name}, {"value", Num(e.value)}, {"std_error", Num(e.std_error)}});
  j["parameters"] = est;
  std::vector<int> rows;
  for (int g = 0; g < p.num_groups(); ++g)
    if (m.fit.residuals[static_cast<std::size_t>(g)].active) rows.push_back(g);
  const Eigen::MatrixXd D = Design(p, mod, rows);
  Eigen::VectorXd c = Eigen::Map<const Eigen::VectorXd>(mod.coefficients().data(), mod.num_coefficients());
  const bool cov = m.fit.coefficient_covariance.rows() == mod.num_coefficients();
  double ss = 0.0, mx = 0.0, ssig = 0.0;
  int n = 0;
  for (Eigen::Index r = 0; r < D.rows(); ++r) {
    const Eigen::VectorXd row = D.row(r).segment(blk->offset, blk->size).transpose();
    if (!row.allFinite()) continue;
    const double v = row.dot(c.segment(blk->offset, blk->size));
    ss += v * v;
    mx = std::max(mx, std::abs(v));
    if (cov) ssig += row.dot(m.fit.coefficient_covariance.block(blk->offset, blk->offset, blk->size, blk->size) * row);
    ++n;
  }
  j["contribution"] = {{"groups", n}, {"rms_mm", n ? json(std::sqrt(ss / n)) : json(nullptr)},
                       {"max_abs_mm", n ? json(mx) : json(nullptr)},
                       {"sigma_rms_mm", n && cov ? json(std::sqrt(ssig / n)) : json(nullptr)}};
  json factors = json::array();
  for (const auto& f : blk->factors)
    factors.push_back({{"variable", mod.variables()[static_cast<std::size_t>(f.variable)]},
                       {"basis", model::ToString(f.basis.kind())}, {"size", f.basis.size()}});
  j["factors"] = factors;
  return j;
}

}  // namespace

bool DiagnosisOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!pipeline.IsValid(error) || !candidates.IsValid(error) || !profile.IsValid(error)) return false;
  if (max_effects < 0) return fail("max_effects must be >= 0");
  if (refits_per_round < 1) return fail("refits_per_round must be >= 1");
  if (!(screen_p_max > 0.0 && screen_p_max <= 1.0)) return fail("screen_p_max must be in (0, 1]");
  if (!(accept_p_max > 0.0 && accept_p_max <= 1.0)) return fail("accept_p_max must be in (0, 1]");
  if (!(min_relative_improvement >= 0.0 && min_relative_improvement < 1.0))
    return fail("min_relative_improvement must be in [0, 1)");
  if (!(min_explained_rms_mm >= 0.0)) return fail("min_explained_rms_mm must be >= 0");
  return true;
}

std::vector<ScreenResult> Screen(const fit::FitProblem& p, const fit::ModelFit& current,
                                 const std::vector<Candidate>& candidates) {
  std::vector<ScreenResult> out;
  const auto& res = current.fit.residuals;
  std::vector<int> rows;
  for (int g = 0; g < p.num_groups(); ++g)
    if (res[static_cast<std::size_t>(g)].active && std::isfinite(res[static_cast<std::size_t>(g)].vertical_mm)) rows.push_back(g);
  const Eigen::Index n = static_cast<Eigen::Index>(rows.size());
  if (n < 3) return out;
  // Weights: the fit's robust weights (a down-weighted group does not drive the screen).
  Eigen::VectorXd w(n), r(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& gr = res[static_cast<std::size_t>(rows[static_cast<std::size_t>(i)])];
    w[i] = std::sqrt(std::max(gr.weight, 1e-6));
    r[i] = -gr.vertical_mm * w[i];  // sag residual: + = fork lower than the model
  }
  // What the fit absorbs: per station offset and tilt (vertical ~ 1, X, Y of
  // the point in the robot frame) and the current model's blocks.
  const int S = static_cast<int>(p.stations.size());
  const Eigen::MatrixXd Dm = Design(p, current.fit.model, rows);
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(n, 3 * S + Dm.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& gr = p.groups[static_cast<std::size_t>(rows[static_cast<std::size_t>(i)])];
    const double th = gr.theta_deg * M_PI / 180.0, rr = current.fit.r0_mm + gr.x_mm, e = current.fit.e_mm;
    const double X = gr.T_mm + rr * std::cos(th) - e * std::sin(th), Y = rr * std::sin(th) + e * std::cos(th);
    N(i, 3 * gr.station) = 1.0;
    N(i, 3 * gr.station + 1) = X * 1e-3;
    N(i, 3 * gr.station + 2) = Y * 1e-3;
    for (Eigen::Index k = 0; k < Dm.cols(); ++k) N(i, 3 * S + k) = std::isfinite(Dm(i, k)) ? Dm(i, k) : 0.0;
  }
  N = w.asDiagonal() * N;
  const Eigen::MatrixXd QN = OrthoBasis(N);
  const Eigen::VectorXd rp = r - QN * (QN.transpose() * r);
  const double rss0 = rp.squaredNorm();
  for (std::size_t ci = 0; ci < candidates.size(); ++ci) {
    ScreenResult s;
    s.candidate = static_cast<int>(ci);
    s.groups = static_cast<int>(n);
    s.rss_before_mm2 = s.rss_after_mm2 = rss0;
    model::Model one;
    try {
      one = OneBlock(candidates[ci]);
    } catch (const std::invalid_argument&) {
      out.push_back(s);
      continue;
    }
    Eigen::MatrixXd D;
    try {
      D = Design(p, one, rows);
    } catch (const std::invalid_argument&) {
      out.push_back(s);
      continue;
    }
    if (!D.allFinite()) {  // a channel missing in some log: not screened
      out.push_back(s);
      continue;
    }
    D = w.asDiagonal() * D;
    const Eigen::MatrixXd Dp = D - QN * (QN.transpose() * D);
    // New directions: columns of Dp not negligible against D.
    Eigen::MatrixXd Dps = Dp;
    for (Eigen::Index k = 0; k < Dps.cols(); ++k) {
      const double nd = D.col(k).norm();
      Dps.col(k) = nd > 0 ? Eigen::VectorXd(Dp.col(k) / nd) : Eigen::VectorXd::Zero(n);
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Dps);
    qr.setThreshold(1e-7);
    const Eigen::Index m = qr.rank();
    s.added_rank = static_cast<int>(m);
    const Eigen::Index dof = n - QN.cols() - m;
    if (m == 0 || dof < 1) {
      out.push_back(s);
      continue;
    }
    const Eigen::MatrixXd QD = qr.householderQ() * Eigen::MatrixXd::Identity(n, m);
    const double gain = (QD.transpose() * rp).squaredNorm();
    s.rss_after_mm2 = std::max(rss0 - gain, 1e-300);
    s.f_stat = (gain / static_cast<double>(m)) / (s.rss_after_mm2 / static_cast<double>(dof));
    s.p_value = FSurvival(s.f_stat, static_cast<double>(m), static_cast<double>(dof));
    s.bic_gain = static_cast<double>(n) * std::log(rss0 / s.rss_after_mm2) - static_cast<double>(m) * std::log(static_cast<double>(n));
    out.push_back(s);
  }
  return out;
}

double PairedImprovementP(const std::vector<double>& before, const std::vector<double>& after, int* n_out) {
  std::vector<double> d;
  for (std::size_t g = 0; g < std::min(before.size(), after.size()); ++g)
    if (std::isfinite(before[g]) && std::isfinite(after[g])) d.push_back(before[g] * before[g] - after[g] * after[g]);
  if (n_out) *n_out = static_cast<int>(d.size());
  if (d.size() < 3) return 1.0;
  double mean = 0.0;
  for (double v : d) mean += v;
  mean /= static_cast<double>(d.size());
  double var = 0.0;
  for (double v : d) var += (v - mean) * (v - mean);
  var /= static_cast<double>(d.size() - 1);
  if (!(var > 0.0)) return mean > 0.0 ? 0.0 : 1.0;
  const double t = mean / std::sqrt(var / static_cast<double>(d.size()));
  return TSurvival(t, static_cast<double>(d.size() - 1));
}

DiagnosisResult Diagnose(const fit::FitProblem& p, const fit::ModelFit& baseline, const DiagnosisOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("DiagnosisOptions: " + why);
  DiagnosisResult out;
  out.final_fit = baseline;
  json& dj = out.diagnosis_json;
  dj["method"] = {
      {"residual", "in-sample vertical residual per dwell group (measured - predicted height, mm; + = fork higher than the model)"},
      {"units", "dwell groups are the independent units of every test"},
      {"screen", "linear regression of the residual on each candidate after projecting out per-station offset and tilt and the current model; F-test"},
      {"selection", "forward: full warm-started refit with hold-out of the best screened candidates; added when the hold-out rms drops by >= min_relative_improvement and a one-sided paired t-test on held-out squared errors gives p < accept_p_max"}};
  dj["options"] = {{"max_effects", o.max_effects}, {"refits_per_round", o.refits_per_round},
                   {"screen_p_max", o.screen_p_max}, {"accept_p_max", o.accept_p_max},
                   {"min_relative_improvement", o.min_relative_improvement},
                   {"min_explained_rms_mm", o.min_explained_rms_mm},
                   {"motion_inputs", o.candidates.motion_inputs}, {"holdout_folds", fit::ToString(baseline.holdout.kind)}};
  if (!baseline.fit.summary.usable || !std::isfinite(baseline.holdout.rms_mm)) {
    dj["status"] = "skipped: the baseline fit has no usable hold-out";
    return out;
  }
  const std::vector<Candidate> cands = BuildCandidates(p, o.candidates);
  json cj = json::array();
  for (const auto& c : cands) cj.push_back({{"name", c.name}, {"kind", c.kind}, {"channels", c.channels}, {"compensable", c.compensable}});
  dj["candidates"] = cj;
  json prof = json::array();
  const std::vector<double> base_res = InSampleVertical(baseline);
  for (const auto& pr : ProfileAll(p, base_res, o.profile)) prof.push_back(ToJson(pr));
  dj["baseline_profiles"] = prof;

  fit::PipelineOptions trial = o.pipeline;
  trial.fit.compute_covariance = false;
  trial.fit.compute_observability = false;
  trial.fit.progress = false;
  trial.holdout.progress = false;
  std::unique_ptr<io::Progress> progress;
  if (o.progress && io::Progress::Enabled())
    progress = std::make_unique<io::Progress>("diagnose: rounds", static_cast<std::size_t>(o.max_effects));

  fit::ModelFit current = baseline;
  std::vector<char> used(cands.size(), 0);
  json rounds = json::array();
  std::string stop = "max_effects reached";
  for (int round = 0; round < o.max_effects; ++round) {
    json rj;
    rj["round"] = round + 1;
    rj["holdout_rms_mm"] = Num(current.holdout.rms_mm);
    std::vector<ScreenResult> sc = Screen(p, current, cands);
    std::vector<ScreenResult> pass;
    for (const auto& s : sc)
      if (!used[static_cast<std::size_t>(s.candidate)] && s.added_rank > 0 && s.p_value < o.screen_p_max) pass.push_back(s);
    std::sort(pass.begin(), pass.end(), [](const ScreenResult& a, const ScreenResult& b) { return a.bic_gain > b.bic_gain; });
    std::vector<ScreenResult> ranked = sc;
    std::sort(ranked.begin(), ranked.end(), [](const ScreenResult& a, const ScreenResult& b) { return a.bic_gain > b.bic_gain; });
    json sj = json::array();
    for (std::size_t k = 0; k < ranked.size() && k < 10; ++k) {
      const auto& s = ranked[k];
      sj.push_back({{"name", cands[static_cast<std::size_t>(s.candidate)].name}, {"added_rank", s.added_rank},
                    {"f_stat", Num(s.f_stat)}, {"p_value", Num(s.p_value)}, {"bic_gain", Num(s.bic_gain)},
                    {"variance_explained", s.rss_before_mm2 > 0 ? json(1.0 - s.rss_after_mm2 / s.rss_before_mm2) : json(nullptr)}});
    }
    rj["screen_top"] = sj;
    rj["screen_passed"] = pass.size();
    if (pass.empty()) {
      stop = "no candidate explains the residual significantly (screen)";
      rj["result"] = stop;
      rounds.push_back(rj);
      break;
    }
    json tj = json::array();
    int best = -1;
    fit::ModelFit best_fit;
    double best_p = 1.0;
    int best_n = 0;
    for (std::size_t k = 0; k < pass.size() && static_cast<int>(k) < o.refits_per_round; ++k) {
      const Candidate& c = cands[static_cast<std::size_t>(pass[k].candidate)];
      fit::ModelFit m;
      try {
        m = fit::FitModel(p, WithCandidate(current.spec, c), current.name + "+" + c.kind, trial, &current.fit);
      } catch (const std::invalid_argument& e) {
        tj.push_back({{"name", c.name}, {"error", e.what()}});
        continue;
      }
      json t = {{"name", c.name}, {"usable", m.fit.summary.usable}, {"holdout_rms_mm", Num(m.holdout.rms_mm)}};
      if (!HasBlock(m.spec, c.name)) {
        t["refused"] = m.notes;
        tj.push_back(t);
        used[static_cast<std::size_t>(pass[k].candidate)] = 1;
        continue;
      }
      int np = 0;
      const double pv = PairedImprovementP(current.holdout.vertical_mm, m.holdout.vertical_mm, &np);
      t["paired_p_value"] = Num(pv);
      t["relative_improvement"] = Num((current.holdout.rms_mm - m.holdout.rms_mm) / current.holdout.rms_mm);
      tj.push_back(t);
      if (m.fit.summary.usable && std::isfinite(m.holdout.rms_mm) &&
          (best < 0 || m.holdout.rms_mm < best_fit.holdout.rms_mm)) {
        best = pass[k].candidate;
        best_fit = std::move(m);
        best_p = pv;
        best_n = np;
      }
    }
    rj["refits"] = tj;
    const double rel = best >= 0 ? (current.holdout.rms_mm - best_fit.holdout.rms_mm) / current.holdout.rms_mm : 0.0;
    const double h0 = current.holdout.rms_mm, h1 = best >= 0 ? best_fit.holdout.rms_mm : h0;
    const double explained = h1 < h0 ? std::sqrt(h0 * h0 - h1 * h1) : 0.0;
    rj["best_explained_rms_mm"] = explained;
    if (best < 0 || !(rel >= o.min_relative_improvement) || !(best_p < o.accept_p_max) ||
        !(explained >= o.min_explained_rms_mm)) {
      std::ostringstream os;
      if (best < 0) os << "no refit usable";
      else
        os << "best candidate '" << cands[static_cast<std::size_t>(best)].name << "' lowers the hold-out rms by "
           << 100.0 * rel << " % (explains " << 1e3 * explained << " um rms, paired p = " << best_p
           << "): not significant";
      stop = os.str();
      rj["result"] = stop;
      rounds.push_back(rj);
      break;
    }
    EffectResult e;
    e.candidate = cands[static_cast<std::size_t>(best)];
    e.holdout_rms_before_mm = current.holdout.rms_mm;
    e.holdout_rms_after_mm = best_fit.holdout.rms_mm;
    e.paired_p_value = best_p;
    e.paired_groups = best_n;
    for (const auto& s : sc)
      if (s.candidate == best) e.screen = s;
    e.profile = Profile(p, InSampleVertical(current), p.FindChannel(e.candidate.channels.front()), o.profile);
    used[static_cast<std::size_t>(best)] = 1;
    rj["result"] = "added '" + e.candidate.name + "'";
    rounds.push_back(rj);
    out.effects.push_back(e);
    current = std::move(best_fit);
    if (progress) progress->Update(static_cast<std::size_t>(round + 1));
  }
  if (static_cast<int>(out.effects.size()) >= o.max_effects && o.max_effects > 0) stop = "max_effects reached";
  dj["rounds"] = rounds;
  dj["stop_reason"] = stop;

  // Final model with covariance (parameters with uncertainty).
  if (!out.effects.empty()) {
    std::string name = "paper";
    for (const auto& e : out.effects) name += "+" + e.candidate.kind;
    fit::ModelFit fin = fit::FitModel(p, current.spec, name, o.pipeline, &current.fit);
    out.final_fit = fin.fit.summary.usable ? fin : current;
    out.final_fit.name = name;
  }
  json advice = json::array();
  for (std::size_t k = 0; k < out.effects.size(); ++k) {
    const EffectResult& e = out.effects[k];
    json j = {{"name", e.candidate.name}, {"channels", e.candidate.channels}, {"compensable", e.candidate.compensable},
              {"holdout_rms_before_mm", e.holdout_rms_before_mm}, {"holdout_rms_after_mm", e.holdout_rms_after_mm},
              {"kind", e.candidate.kind},
              {"relative_improvement", (e.holdout_rms_before_mm - e.holdout_rms_after_mm) / e.holdout_rms_before_mm},
              {"paired_test", {{"p_value", Num(e.paired_p_value)}, {"groups", e.paired_groups}}},
              {"screen", {{"f_stat", Num(e.screen.f_stat)}, {"p_value", Num(e.screen.p_value)}, {"added_rank", e.screen.added_rank},
                          {"variance_explained", e.screen.rss_before_mm2 > 0 ? json(1.0 - e.screen.rss_after_mm2 / e.screen.rss_before_mm2) : json(nullptr)}}},
              {"profile", ToJson(e.profile)}};
    const json b = BlockJson(p, out.final_fit, e.candidate.name);
    for (const auto& [key, v] : b.items()) j[key] = v;
    if (!e.candidate.compensable) {
      j["advice"] = e.candidate.advice;
      j["exported"] = false;
      advice.push_back(e.candidate.name + ": " + e.candidate.advice);
    } else {
      j["exported"] = true;
    }
    out.effects_json.push_back(j);
  }
  dj["advice"] = advice;
  std::vector<double> unc;
  for (const auto& g : out.final_fit.fit.residuals)
    if (g.active) unc.push_back(g.measured_sag_mm);
  dj["errors"] = {{"uncompensated", fit::ResidualStats(unc)}, {"baseline", ErrorsJson(baseline)}, {"final", ErrorsJson(out.final_fit)}};
  json fp = json::array();
  for (const auto& pr : ProfileAll(p, InSampleVertical(out.final_fit), o.profile)) fp.push_back(ToJson(pr));
  dj["final_profiles"] = fp;
  dj["status"] = "ok";
  dj["effects_added"] = out.effects.size();
  return out;
}

std::string FormatDiagnosisText(const json& d, const json& effects) {
  std::ostringstream os;
  char b[256];
  auto f = [](const json& j, int prec = 4) -> std::string {
    if (!j.is_number()) return "n/a";
    char s[64];
    std::snprintf(s, sizeof s, "%.*f", prec, j.get<double>());
    return s;
  };
  os << "\n  residual diagnosis: " << d.value("status", std::string("?")) << "\n";
  if (d.contains("errors")) {
    const auto& e = d["errors"];
    os << "    vertical error (mm)       rms      max |.|   hold-out rms\n";
    std::snprintf(b, sizeof b, "    %-22s %8s   %8s   %8s\n", "uncompensated", f(e["uncompensated"]["rms_mm"]).c_str(),
                  f(e["uncompensated"]["max_abs_mm"]).c_str(), "");
    os << b;
    for (const char* k : {"baseline", "final"}) {
      std::snprintf(b, sizeof b, "    %-22s %8s   %8s   %8s\n", k, f(e[k]["rms_mm"]).c_str(), f(e[k]["max_abs_mm"]).c_str(),
                    f(e[k]["holdout_rms_mm"]).c_str());
      os << b;
    }
  }
  for (const auto& e : effects) {
    os << "    effect '" << e.value("name", std::string("?")) << "' on";
    for (const auto& c : e["channels"]) os << " " << c.get<std::string>();
    os << (e.value("compensable", false) ? " [compensable, exported]" : " [nuisance: fitted, not exported]") << "\n";
    os << "      hold-out rms " << f(e["holdout_rms_before_mm"]) << " -> " << f(e["holdout_rms_after_mm"]) << " mm";
    if (e.contains("paired_test")) {
      char t[64];
      std::snprintf(t, sizeof t, "%.2g", e["paired_test"].value("p_value", 1.0));
      os << " (paired p " << t << " over " << e["paired_test"]["groups"] << " held-out groups)";
    }
    os << "\n";
    if (e.contains("contribution"))
      os << "      contribution rms " << f(e["contribution"]["rms_mm"]) << " mm, max " << f(e["contribution"]["max_abs_mm"])
         << " mm, +- " << f(e["contribution"]["sigma_rms_mm"]) << " mm (1 sigma)\n";
    if (e.contains("parameters"))
      for (const auto& q : e["parameters"])
        os << "      " << q["name"].get<std::string>() << " = " << f(q["value"], 5) << " +- " << f(q["std_error"], 5) << "\n";
    if (e.contains("profile")) {
      const auto& pr = e["profile"];
      os << "      residual before vs " << pr["channel"].get<std::string>() << " (mean [95 % band] mm):";
      for (const auto& bn : pr["bins"])
        os << " " << f(bn["center"], 1) << ": " << f(bn["mean_mm"], 3) << " [" << f(bn["ci_lo_mm"], 3) << ", " << f(bn["ci_hi_mm"], 3) << "]";
      os << "; variance explained " << f(pr["variance_explained"], 3) << "\n";
    }
    if (e.contains("advice")) os << "      advice: " << e["advice"].get<std::string>() << "\n";
  }
  if (d.contains("rounds"))
    for (const auto& r : d["rounds"]) {
      os << "    round " << r["round"] << ": " << r.value("result", std::string()) << "\n";
      int k = 0;
      for (const auto& s : r["screen_top"]) {
        if (k++ >= 3) break;
        os << "      screen " << s["name"].get<std::string>() << ": F " << f(s["f_stat"], 1) << ", p " << (s["p_value"].is_number() ? [&] { char t[32]; std::snprintf(t, sizeof t, "%.2g", s["p_value"].get<double>()); return std::string(t); }() : std::string("n/a")) << "\n";
      }
    }
  if (d.contains("stop_reason")) os << "    stopped: " << d["stop_reason"].get<std::string>() << "\n";
  return os.str();
}

}  // namespace libfit::diag

#include "libfit/diag/diagnose.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <set>
#include <sstream>

#include "libfit/diag/stats.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/linearized.hpp"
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

// Free coefficients of a candidate (a scaling block's are its scales).
int CandidateSize(const Candidate& c) {
  std::set<std::pair<int, int>> linked;
  for (const auto& l : c.links) linked.insert({l.block, l.coefficient});
  int n = -static_cast<int>(linked.size());
  int k0 = 1;
  for (const auto& f : c.factors) k0 *= f.second.size();
  n += k0;
  for (const auto& l : c.lateral) {
    int k = 1;
    for (const auto& f : l.factors) k *= f.second.size();
    n += k;
  }
  return n;
}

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
    // name[k], not the lateral blocks' name[x][k] (LateralJson reports those).
    if (e.name.rfind(prefix, 0) == 0 && e.name.size() > prefix.size() && std::isdigit(static_cast<unsigned char>(e.name[prefix.size()])))
      est.push_back({{"name", e.name}, {"value", Num(e.value)}, {"std_error", Num(e.std_error)}});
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

// The lateral blocks of an added effect (Candidate::lateral): the horizontal
// displacement each fitted over the active groups, mm. Not a height, so not
// in the compensation; reported so the engineer sees the axis' tilt in full.
json LateralJson(const fit::FitProblem& p, const fit::ModelFit& m, const std::string& name) {
  const model::Model& mod = m.fit.model;
  const std::vector<int> chmap = fit::ModelChannelMap(p, mod);
  json out = json::array();
  std::vector<double> in(static_cast<std::size_t>(mod.num_variables())), row(static_cast<std::size_t>(std::max(mod.num_coefficients(), 1)));
  for (const auto& b : mod.blocks()) {
    if (b.axis == model::kAxisSag || b.name.rfind(name + "[", 0) != 0) continue;
    double ss = 0.0, mx = 0.0;
    int n = 0;
    for (int g = 0; g < p.num_groups(); ++g) {
      if (!m.fit.residuals[static_cast<std::size_t>(g)].active) continue;
      for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
      mod.DesignRow(in.data(), row.data(), nullptr, b.axis);
      double v = 0.0;
      for (int k = 0; k < b.size; ++k) v += row[static_cast<std::size_t>(b.offset + k)] * mod.coefficients()[static_cast<std::size_t>(b.offset + k)];
      if (!std::isfinite(v)) continue;
      ss += v * v;
      mx = std::max(mx, std::abs(v));
      ++n;
    }
    out.push_back({{"block", b.name}, {"axis", b.axis == model::kAxisX ? "x" : "y"}, {"groups", n},
                   {"rms_mm", n ? json(std::sqrt(ss / n)) : json(nullptr)}, {"max_abs_mm", n ? json(mx) : json(nullptr)}});
  }
  return out;
}

// Columns of a candidate on the linearisation (NaN rows: a channel missing).
Eigen::MatrixXd CandidateColumns(const fit::FitProblem& p, const fit::FitResult& fit, const fit::Linearization& lin,
                                 const Candidate& c) {
  return fit::SagColumns(p, fit, lin, WithCandidate(fit.model, c), static_cast<int>(fit.model.blocks().size()));
}

// Thin orthonormal basis of the columns of J (what the fit absorbs).
Eigen::MatrixXd AbsorbedBasis(const fit::Linearization& lin) { return OrthoBasis(lin.J); }

// Orthonormal basis of the directions of K (finite) outside span(Q) (Q
// orthonormal): columns of K - Q Q^T K not negligible against K's own.
Eigen::MatrixXd NewDirections(const Eigen::MatrixXd& K, const Eigen::MatrixXd& Q) {
  const Eigen::Index n = K.rows();
  Eigen::MatrixXd Ks = K - Q * (Q.transpose() * K);
  for (Eigen::Index k = 0; k < Ks.cols(); ++k) {
    const double nk = K.col(k).norm();
    Ks.col(k) = nk > 0 ? Eigen::VectorXd(Ks.col(k) / nk) : Eigen::VectorXd::Zero(n);
  }
  if (Ks.cols() == 0) return Eigen::MatrixXd(n, 0);
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Ks);
  qr.setThreshold(1e-7);
  return qr.householderQ() * Eigen::MatrixXd::Identity(n, qr.rank());
}

// Whether two candidates have one cause: their first channel, a lag of a
// sensor being the sensor's.
bool SameCause(const Candidate& a, const Candidate& b) {
  auto root = [](const std::string& ch) { return ch.substr(0, ch.find(":lag")); };
  return !a.channels.empty() && !b.channels.empty() && root(a.channels.front()) == root(b.channels.front());
}

// Whether every column of E lies in span(K) (both finite), to 1e-6 of its norm.
bool Contains(const Eigen::MatrixXd& K, const Eigen::MatrixXd& E) {
  if (E.cols() == 0 || K.cols() == 0 || !K.allFinite() || !E.allFinite()) return false;
  const Eigen::MatrixXd Qk = OrthoBasis(K);
  const Eigen::MatrixXd res = E - Qk * (Qk.transpose() * E);
  for (Eigen::Index k = 0; k < E.cols(); ++k)
    if (!(res.col(k).norm() <= 1e-6 * E.col(k).norm())) return false;
  return true;
}


}  // namespace

bool DiagnosisOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!pipeline.IsValid(error) || !candidates.IsValid(error) || !profile.IsValid(error)) return false;
  if (max_effects < 0) return fail("max_effects must be >= 0");
  if (holdouts_per_round < 1) return fail("holdouts_per_round must be >= 1");
  if (!(screen_p_max > 0.0 && screen_p_max <= 1.0)) return fail("screen_p_max must be in (0, 1]");
  if (!(min_explained_floor >= 0.0)) return fail("min_explained_floor must be >= 0");
  if (!(min_explained_rms_mm >= 0.0)) return fail("min_explained_rms_mm must be >= 0");
  if (!(min_relative_improvement >= 0.0 && min_relative_improvement < 1.0))
    return fail("min_relative_improvement must be in [0, 1)");
  if (!(min_z >= 0.0)) return fail("min_z must be >= 0");
  if (!(dominant_explained_floors >= 0.0)) return fail("dominant_explained_floors must be >= 0");
  if (!(dominant_relative_improvement > 0.0 && dominant_relative_improvement <= 1.0))
    return fail("dominant_relative_improvement must be in (0, 1]");
  if (!(majority_explained_floors >= 0.0)) return fail("majority_explained_floors must be >= 0");
  if (!(majority_relative_improvement > 0.0 && majority_relative_improvement <= 1.0))
    return fail("majority_relative_improvement must be in (0, 1]");
  if (!(max_downweighted_fraction >= 0.0 && max_downweighted_fraction <= 1.0))
    return fail("max_downweighted_fraction must be in [0, 1]");
  if (!(rival_max_z >= 0.0)) return fail("rival_max_z must be >= 0");
  if (!(rival_max_extra_floors >= 0.0)) return fail("rival_max_extra_floors must be >= 0");
  if (max_rivals_per_effect < 0) return fail("max_rivals_per_effect must be >= 0");
  return true;
}

std::vector<ScreenResult> Screen(const fit::FitProblem& p, const fit::FitResult& current, const fit::Linearization& lin,
                                 const std::vector<Candidate>& candidates, const std::vector<char>& used) {
  std::vector<ScreenResult> out;
  const Eigen::Index n = lin.J.rows();
  if (n < 3) return out;
  const Eigen::MatrixXd Q = AbsorbedBasis(lin);
  const Eigen::VectorXd rp = lin.r - Q * (Q.transpose() * lin.r);
  const double rss0 = rp.squaredNorm();
  for (std::size_t ci = 0; ci < candidates.size(); ++ci) {
    if (used[ci]) continue;
    ScreenResult s;
    s.candidate = static_cast<int>(ci);
    s.rows = static_cast<int>(n);
    s.rss_before = s.rss_after = rss0;
    Eigen::MatrixXd K;
    try {
      K = CandidateColumns(p, current, lin, candidates[ci]);
    } catch (const std::invalid_argument&) {
      out.push_back(s);
      continue;
    }
    if (!K.allFinite()) {  // a channel missing in some log: not screened
      out.push_back(s);
      continue;
    }
    const Eigen::MatrixXd QK = NewDirections(K, Q);
    const Eigen::Index m = QK.cols();
    s.added_rank = static_cast<int>(m);
    const Eigen::Index dof = n - Q.cols() - m;
    if (m == 0 || dof < 1) {
      out.push_back(s);
      continue;
    }
    const double gain = (QK.transpose() * rp).squaredNorm();
    s.rss_after = std::max(rss0 - gain, 1e-300);
    s.f_stat = (gain / static_cast<double>(m)) / (s.rss_after / static_cast<double>(dof));
    s.p_value = FSurvival(s.f_stat, static_cast<double>(m), static_cast<double>(dof));
    s.bic_gain = static_cast<double>(n) * std::log(rss0 / s.rss_after) - static_cast<double>(m) * std::log(static_cast<double>(n));
    out.push_back(s);
  }
  return out;
}

DiagnosisResult Diagnose(const fit::FitProblem& p, const fit::ModelFit& baseline, const DiagnosisOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("DiagnosisOptions: " + why);
  DiagnosisResult out;
  out.final_fit = baseline;
  json& dj = out.diagnosis_json;
  dj["method"] = {
      {"residual", "vertical residual per dwell group (measured - predicted height, mm; + = fork higher than the model)"},
      {"units", "dwell groups are the units of the fit; sweeps (runs of groups at one station, theta, z, T) of the standard errors"},
      {"screen", "the fit linearised at its solution; each candidate's 3-D design columns, with every fit parameter projected out, regressed on the whitened residual; F statistic"},
      {"selection", "linearised hold-out of the best screened candidates on the baseline's folds; accepted when it explains >= min_explained_floor noise floors and min_explained_rms_mm of hold-out rms, lowers it by min_relative_improvement, with a mean-square gain of min_z standard errors (or, dominant structure, explains >= dominant_explained_floors noise floors and lowers it by dominant_relative_improvement, or majority_explained_floors and majority_relative_improvement); among accepted candidates within one standard error of the best: compensable, then fewer channels the model does not use yet, then main effect, then fewer coefficients; the rival of an added effect: an accepted candidate of another cause (not t_s, station) worse by fewer than rival_max_z standard errors and by at most rival_max_extra_floors noise floors of hold-out rms, refitted in its place (verdict.coverage.rival); an upgrade (a candidate whose columns contain an added effect's) is held out on its directions outside the fit and takes that effect's place"}};
  dj["options"] = {{"max_effects", o.max_effects}, {"holdouts_per_round", o.holdouts_per_round},
                   {"screen_p_max", o.screen_p_max}, {"min_explained_floor", o.min_explained_floor},
                   {"min_explained_rms_mm", o.min_explained_rms_mm},
                   {"min_relative_improvement", o.min_relative_improvement}, {"min_z", o.min_z},
                   {"dominant_explained_floors", o.dominant_explained_floors},
                   {"dominant_relative_improvement", o.dominant_relative_improvement},
                   {"majority_explained_floors", o.majority_explained_floors},
                   {"majority_relative_improvement", o.majority_relative_improvement},
                   {"max_downweighted_fraction", o.max_downweighted_fraction},
                   {"rival_max_z", o.rival_max_z}, {"rival_max_extra_floors", o.rival_max_extra_floors}, {"max_rivals_per_effect", o.max_rivals_per_effect}, {"upgrades", o.upgrades},
                   {"motion_inputs", o.candidates.motion_inputs}, {"holdout_folds", fit::ToString(baseline.holdout.kind)}};
  if (!baseline.fit.summary.usable || !std::isfinite(baseline.holdout.rms_mm)) {
    dj["status"] = "skipped: the baseline fit has no usable hold-out";
    return out;
  }
  out.noise = fit::EstimateNoiseFloor(p, baseline.fit);
  const double floor = std::isfinite(out.noise.floor_mm) ? out.noise.floor_mm : 0.0;
  const double min_explained = std::max(o.min_explained_floor * floor, o.min_explained_rms_mm);
  dj["min_explained_rms_mm"] = min_explained;
  fit::HoldoutOptions hopt = o.pipeline.holdout;
  hopt.kind = baseline.holdout.kind;  // the folds the baseline's hold-out resolved to
  fit::FoldKind kind = hopt.kind;
  const std::vector<int> fold = fit::MakeFolds(p, hopt, &kind);

  CandidateOptions copt = o.candidates;
  copt.r0_mm = baseline.fit.r0_mm;  // the rigid tilt's lever arms
  copt.e_mm = baseline.fit.e_mm;
  std::vector<Candidate> cands = BuildCandidates(p, copt);
  for (auto& c : CompletionCandidates(p, baseline.fit.model, o.candidates)) cands.push_back(std::move(c));
  json cj = json::array();
  for (const auto& c : cands)
    cj.push_back({{"name", c.name}, {"kind", c.kind}, {"channels", c.channels}, {"compensable", c.compensable}, {"order", c.order}});
  dj["candidates"] = cj;
  json prof = json::array();
  for (const auto& pr : ProfileAll(p, InSampleVertical(baseline), o.profile)) prof.push_back(ToJson(pr));
  dj["baseline_profiles"] = prof;

  fit::PipelineOptions trial = o.pipeline;
  trial.fit.compute_covariance = false;
  trial.fit.compute_observability = false;
  trial.fit.progress = false;
  trial.holdout.progress = false;
  trial.holdout.kind = kind;
  std::unique_ptr<io::Progress> progress;
  if (o.progress && io::Progress::Enabled())
    progress = std::make_unique<io::Progress>("diagnose: rounds", static_cast<std::size_t>(o.max_effects));

  fit::ModelFit current = baseline;
  std::vector<char> used(cands.size(), 0);
  json rounds = json::array();
  std::string stop = "max_effects reached";
  int upgraded = 0;  // rounds that replaced an effect: they do not count against max_effects
  for (int round = 0; round < o.max_effects + upgraded; ++round) {
    json rj;
    rj["round"] = round + 1;
    const int G = std::max(current.fit.summary.groups, 1);
    const double down = static_cast<double>(current.fit.summary.downweighted_groups) / G;
    const fit::WeightMode wm = down > o.max_downweighted_fraction ? fit::WeightMode::kUnit : fit::WeightMode::kRobust;
    rj["weights"] = wm == fit::WeightMode::kUnit ? "unit (the robust loss down-weights " + std::to_string(current.fit.summary.downweighted_groups) +
                                                       " groups: misfit, not outliers)"
                                                 : "robust";
    const fit::Linearization lin = fit::Linearize(p, current.fit, o.pipeline.fit, wm);
    const fit::HoldoutResult h0 = fit::LinearCrossValidate(p, lin, fold, kind);
    rj["holdout_rms_mm"] = Num(h0.rms_mm);
    std::vector<ScreenResult> sc = Screen(p, current.fit, lin, cands, used);
    std::sort(sc.begin(), sc.end(), [](const ScreenResult& a, const ScreenResult& b) { return a.bic_gain > b.bic_gain; });
    json sj = json::array();
    for (std::size_t k = 0; k < sc.size() && k < 10; ++k) {
      const auto& s = sc[k];
      sj.push_back({{"name", cands[static_cast<std::size_t>(s.candidate)].name}, {"added_rank", s.added_rank},
                    {"f_stat", Num(s.f_stat)}, {"p_value", Num(s.p_value)}, {"bic_gain", Num(s.bic_gain)},
                    {"variance_explained", s.rss_before > 0 ? json(1.0 - s.rss_after / s.rss_before) : json(nullptr)}});
    }
    rj["screen_top"] = sj;
    std::vector<ScreenResult> pass;
    for (const auto& s : sc)
      if (s.added_rank > 0 && s.p_value < o.screen_p_max && static_cast<int>(pass.size()) < o.holdouts_per_round) pass.push_back(s);
    rj["screen_passed"] = pass.size();
    if (pass.empty() || !std::isfinite(h0.rms_mm)) {
      stop = "no candidate explains the residual significantly (screen)";
      rj["result"] = stop;
      rounds.push_back(rj);
      break;
    }
    // Linearised hold-out of each screened candidate. An upgrade (its columns
    // contain an added effect's: the same function of the same channel to a
    // higher order) would make the model rank-deficient beside that effect:
    // it is held out on its directions outside the fit's, which spans the
    // model with the effect replaced by it, and refitted in the effect's place.
    std::vector<Eigen::MatrixXd> effect_columns(out.effects.size());  // empty: not an upgrade's
    for (std::size_t j = 0; j < out.effects.size() && o.upgrades; ++j) {
      try {
        effect_columns[j] = fit::SagColumns(p, current.fit, lin, WithCandidate(baseline.fit.model, out.effects[j].candidate),
                                            static_cast<int>(baseline.fit.model.blocks().size()));
      } catch (const std::invalid_argument&) {
      }
    }
    Eigen::MatrixXd absorbed;  // AbsorbedBasis(lin), when an upgrade needs it
    std::vector<CandidateHoldout> hs;
    std::vector<int> upgrade_of;  // per hs: the effect it replaces, -1 none
    json tj = json::array();
    for (const auto& s : pass) {
      const Candidate& c = cands[static_cast<std::size_t>(s.candidate)];
      Eigen::MatrixXd K = CandidateColumns(p, current.fit, lin, c);
      int replaces = -1;
      for (std::size_t j = 0; j < out.effects.size() && replaces < 0; ++j) {
        const Candidate& ce = out.effects[j].candidate;
        // The same cause, compensable alike: a categorical channel or the
        // station may span an effect of another cause by the log's layout.
        if (ce.name != c.name && SameCause(ce, c) && ce.compensable == c.compensable && Contains(K, effect_columns[j]))
          replaces = static_cast<int>(j);
      }
      if (replaces >= 0) {
        if (absorbed.size() == 0) absorbed = AbsorbedBasis(lin);
        K = NewDirections(K, absorbed);
      }
      upgrade_of.push_back(replaces);
      const fit::HoldoutResult h = fit::LinearCrossValidate(p, lin, fold, kind, &K);
      CandidateHoldout ch;
      ch.candidate = s.candidate;
      ch.holdout_rms_mm = h.rms_mm;
      ch.holdout_rms_se_mm = h.rms_se_mm;
      ch.vertical_mm = h.vertical_mm;
      const fit::HoldoutDifference d = fit::CompareHoldouts(p, h0.vertical_mm, h.vertical_mm);
      ch.explained_rms_mm = d.diff_mm2 > 0 ? std::sqrt(d.diff_mm2) : 0.0;
      ch.relative_improvement = d.ms_a_mm2 > 0 ? 1.0 - std::sqrt(d.ms_b_mm2 / d.ms_a_mm2) : 0.0;
      ch.z = d.se_mm2 > 0 ? d.diff_mm2 / d.se_mm2 : (d.diff_mm2 > 0 ? INFINITY : 0.0);
      const bool complete = h.groups == h0.groups && h.unidentifiable_folds == h0.unidentifiable_folds;
      auto large = [&](double floors, double relative) {
        return floors > 0.0 && floor > 0.0 && ch.explained_rms_mm >= floors * floor &&
               ch.relative_improvement >= relative;
      };
      const bool dominant = large(o.dominant_explained_floors, o.dominant_relative_improvement) ||
                            large(o.majority_explained_floors, o.majority_relative_improvement);
      ch.accepted = complete && std::isfinite(h.rms_mm) && ch.explained_rms_mm >= min_explained &&
                    ch.relative_improvement >= o.min_relative_improvement && (ch.z >= o.min_z || dominant);
      tj.push_back({{"name", c.name}, {"holdout_rms_mm", Num(h.rms_mm)}, {"explained_rms_mm", ch.explained_rms_mm},
                    {"relative_improvement", Num(ch.relative_improvement)}, {"z", Num(ch.z)},
                    {"unidentifiable_folds", h.unidentifiable_folds}, {"accepted", ch.accepted}});
      if (replaces >= 0) tj.back()["replaces"] = out.effects[static_cast<std::size_t>(replaces)].candidate.name;
      hs.push_back(std::move(ch));
    }
    rj["holdouts"] = tj;
    // Best accepted, then the one-standard-error preference among those close to it.
    int best = -1;
    for (std::size_t k = 0; k < hs.size(); ++k)
      if (hs[k].accepted && (best < 0 || hs[k].holdout_rms_mm < hs[static_cast<std::size_t>(best)].holdout_rms_mm)) best = static_cast<int>(k);
    if (best < 0) {
      std::ostringstream os;
      int top = 0;
      for (std::size_t k = 1; k < hs.size(); ++k)
        if (hs[k].holdout_rms_mm < hs[static_cast<std::size_t>(top)].holdout_rms_mm) top = static_cast<int>(k);
      const auto& t = hs[static_cast<std::size_t>(top)];
      os << "best candidate '" << cands[static_cast<std::size_t>(t.candidate)].name << "' explains "
         << 1e3 * t.explained_rms_mm << " um of hold-out rms (" << 100.0 * t.relative_improvement << " %, z "
         << t.z << "); needs " << 1e3 * min_explained << " um, " << 100.0 * o.min_relative_improvement << " % and z "
         << o.min_z;
      for (const auto& [floors, relative] : {std::pair{o.dominant_explained_floors, o.dominant_relative_improvement},
                                             std::pair{o.majority_explained_floors, o.majority_relative_improvement}})
        if (floors > 0.0 && floor > 0.0)
          os << ", or " << 1e3 * std::max(floors * floor, min_explained) << " um and " << 100.0 * relative << " %";
      os << ": not added";
      stop = os.str();
      rj["result"] = stop;
      rounds.push_back(rj);
      break;
    }
    const auto& hb = hs[static_cast<std::size_t>(best)];
    // Channels the model already uses: the paper's axes and the accepted effects'.
    std::set<std::string> in_model = {"z_mm", "x_mm", "theta_deg"};
    for (const auto& e : out.effects) in_model.insert(e.candidate.channels.begin(), e.candidate.channels.end());
    auto new_channels = [&](const Candidate& c) {
      return std::count_if(c.channels.begin(), c.channels.end(), [&](const std::string& ch) { return !in_model.count(ch); });
    };
    auto better = [&](const CandidateHoldout& a, const CandidateHoldout& b) {  // preference, not error
      const Candidate& ca = cands[static_cast<std::size_t>(a.candidate)];
      const Candidate& cb = cands[static_cast<std::size_t>(b.candidate)];
      if (ca.compensable != cb.compensable) return ca.compensable;
      // A new shape of a cause already found before a new cause.
      if (const auto na = new_channels(ca), nb = new_channels(cb); na != nb) return na < nb;
      if (ca.order != cb.order) return ca.order < cb.order;
      const int na = CandidateSize(ca), nb = CandidateSize(cb);
      if (na != nb) return na < nb;
      return a.holdout_rms_mm < b.holdout_rms_mm;
    };
    // One-standard-error rule: within the best's hold-out rms plus its standard error.
    const double tie = hb.holdout_rms_mm + (std::isfinite(hb.holdout_rms_se_mm) ? hb.holdout_rms_se_mm : 0.0);
    int chosen = best;
    for (std::size_t k = 0; k < hs.size(); ++k) {
      if (!hs[k].accepted || static_cast<int>(k) == best) continue;
      if (hs[k].holdout_rms_mm <= tie && better(hs[k], hs[static_cast<std::size_t>(chosen)])) chosen = static_cast<int>(k);
    }
    const CandidateHoldout& hc = hs[static_cast<std::size_t>(chosen)];
    const Candidate& c = cands[static_cast<std::size_t>(hc.candidate)];
    // Its strongest rivals: a cause in another channel (a lag of the same
    // sensor is the same one) not rejected against it by the hold-out. Not
    // the session's time or the station: the selection already ranks those
    // below a compensable cause, and they do not recur in operation.
    // None in a round that upgrades an effect (their hold-outs were beside
    // the effect it replaces), and an upgrade is no rival.
    std::vector<std::pair<double, int>> rivals;  // (z, index in hs), strongest first below
    const bool upgrade_round = upgrade_of[static_cast<std::size_t>(chosen)] >= 0;
    for (std::size_t k = 0; k < hs.size() && o.rival_max_z > 0.0 && !upgrade_round; ++k) {
      const Candidate& cr = cands[static_cast<std::size_t>(hs[k].candidate)];
      if (!hs[k].accepted || static_cast<int>(k) == chosen || cr.channels.empty() || c.channels.empty()) continue;
      if (upgrade_of[k] >= 0 || SameCause(cr, c) || SessionOnly(cr.channels.front())) continue;
      const double extra = hs[k].holdout_rms_mm * hs[k].holdout_rms_mm - hc.holdout_rms_mm * hc.holdout_rms_mm;
      if (!(extra <= std::pow(o.rival_max_extra_floors * floor, 2))) continue;
      const fit::HoldoutDifference d = fit::CompareHoldouts(p, hs[k].vertical_mm, hc.vertical_mm);
      const double z = d.se_mm2 > 0 ? d.diff_mm2 / d.se_mm2 : (d.diff_mm2 > 0 ? INFINITY : -INFINITY);
      if (z < o.rival_max_z) rivals.emplace_back(z, static_cast<int>(k));
    }
    std::sort(rivals.begin(), rivals.end());
    if (static_cast<int>(rivals.size()) > o.max_rivals_per_effect) rivals.resize(static_cast<std::size_t>(o.max_rivals_per_effect));
    used[static_cast<std::size_t>(hc.candidate)] = 1;
    const int replaces = upgrade_of[static_cast<std::size_t>(chosen)];
    fit::ModelFit m;
    try {
      model::Model spec = current.fit.model;
      std::string name = current.name + "+" + c.kind;
      if (replaces >= 0) {  // the baseline and the other effects, in order, then the upgrade
        spec = baseline.fit.model;
        name = baseline.name;
        for (std::size_t j = 0; j < out.effects.size(); ++j)
          if (static_cast<int>(j) != replaces) {
            spec = WithCandidate(spec, out.effects[j].candidate);
            name += "+" + out.effects[j].candidate.kind;
          }
        name += "+" + c.kind;
      }
      m = fit::FitModel(p, WithCandidate(spec, c), name, trial, &current.fit);
    } catch (const std::invalid_argument& e) {
      rj["result"] = "refit of '" + c.name + "' failed: " + std::string(e.what());
      rounds.push_back(rj);
      continue;
    }
    // Every block of the candidate, its lateral ones too: screened and held
    // out with all of them, it is not the same effect without one.
    // An upgrade's refit rebuilds the model: the other effects' blocks too.
    bool complete = HasBlock(m.spec, c.name);
    for (const auto& l : c.lateral) complete = complete && HasBlock(m.spec, LateralBlockName(c, l));
    for (std::size_t j = 0; j < out.effects.size() && replaces >= 0; ++j) {
      const Candidate& ce = out.effects[j].candidate;
      if (static_cast<int>(j) == replaces) continue;
      complete = complete && HasBlock(m.spec, ce.name);
      for (const auto& l : ce.lateral) complete = complete && HasBlock(m.spec, LateralBlockName(ce, l));
    }
    if (!m.fit.summary.usable || !complete) {
      rj["result"] = "refit of '" + c.name + "' not usable" + (m.notes.empty() ? std::string() : ": " + m.notes.front());
      rounds.push_back(rj);
      continue;
    }
    EffectResult e;
    e.candidate = c;
    e.holdout_rms_before_mm = h0.rms_mm;
    e.holdout_rms_after_mm = hc.holdout_rms_mm;
    e.selection = hc;
    e.selection.vertical_mm.clear();
    for (const auto& s : sc)
      if (s.candidate == hc.candidate) e.screen = s;
    e.profile = Profile(p, InSampleVertical(current), p.FindChannel(c.channels.front()), o.profile);
    for (const auto& [z, k] : rivals) {
      const CandidateHoldout& hr = hs[static_cast<std::size_t>(k)];
      RivalFit rf;
      rf.effect = c.name;
      rf.candidate = cands[static_cast<std::size_t>(hr.candidate)];
      rf.holdout_rms_mm = hr.holdout_rms_mm;
      rf.chosen_holdout_rms_mm = hc.holdout_rms_mm;
      rf.z = z;
      rf.extra_rms_mm = std::sqrt(std::max(0.0, hr.holdout_rms_mm * hr.holdout_rms_mm - hc.holdout_rms_mm * hc.holdout_rms_mm));
      out.rivals.push_back(std::move(rf));
    }
    rj["result"] = "added '" + c.name + "'" +
                   (replaces >= 0 ? " in place of '" + out.effects[static_cast<std::size_t>(replaces)].candidate.name + "'" : std::string()) +
                   (chosen != best ? " (within one standard error of '" + cands[static_cast<std::size_t>(hb.candidate)].name + "', preferred)" : std::string());
    rounds.push_back(rj);
    if (replaces >= 0) {
      e.replaces = out.effects[static_cast<std::size_t>(replaces)].candidate.name;
      for (RivalFit& rf : out.rivals)  // the same cause: a rival of the effect is one of its upgrade
        if (rf.effect == e.replaces) rf.effect = c.name;
      out.effects.erase(out.effects.begin() + replaces);
      ++upgraded;
    }
    out.effects.push_back(e);
    current = std::move(m);
    if (progress) progress->Update(static_cast<std::size_t>(std::min(round + 1 - upgraded, o.max_effects)));
  }
  if (static_cast<int>(out.effects.size()) >= o.max_effects && o.max_effects > 0) stop = "max_effects reached";
  dj["rounds"] = rounds;
  dj["stop_reason"] = stop;

  // Final model with covariance (parameters with uncertainty).
  if (!out.effects.empty()) {
    std::string name = baseline.name;  // the model the diagnosis started from
    for (const auto& e : out.effects) name += "+" + e.candidate.kind;
    fit::PipelineOptions fo = o.pipeline;
    fo.holdout.kind = kind;
    fit::ModelFit fin = fit::FitModel(p, current.spec, name, fo, &current.fit);
    out.final_fit = fin.fit.summary.usable ? fin : current;
    out.final_fit.name = name;
  }
  // A rival added as an effect of its own later is in the model: not a rival.
  out.rivals.erase(std::remove_if(out.rivals.begin(), out.rivals.end(),
                                  [&](const RivalFit& rf) {
                                    return std::any_of(out.effects.begin(), out.effects.end(), [&](const EffectResult& e) {
                                      return e.candidate.name == rf.candidate.name;
                                    });
                                  }),
                   out.rivals.end());
  // Each rival refitted in place of its effect, the effects after it kept:
  // what the log says the robot does had the diagnosis chosen the rival. No
  // hold-out: the verdict compares the two fits' predictions. Not usable
  // (and not compared) when the swapped model does not fit or loses a block.
  for (RivalFit& rf : out.rivals) {
    rf.fit.fit.summary.usable = false;
    rf.fit.name = baseline.name;
    std::vector<const Candidate*> kept;
    try {
      model::Model spec = baseline.fit.model;
      for (const auto& e : out.effects) {
        const Candidate& c = e.candidate.name == rf.effect ? rf.candidate : e.candidate;
        spec = WithCandidate(spec, c);
        rf.fit.name += "+" + c.kind;
        kept.push_back(&c);
      }
      const fit::ModelCheck check = fit::CheckIdentifiable(p, spec);
      rf.fit.spec = check.model;
      rf.fit.notes = check.notes;
      rf.fit.fit = fit::Fit(p, rf.fit.spec, trial.fit, &out.final_fit.fit);
    } catch (const std::invalid_argument&) {
      rf.fit.fit.summary.usable = false;
      continue;
    }
    bool complete = true;
    for (const Candidate* c : kept) {
      complete = complete && HasBlock(rf.fit.spec, c->name);
      for (const auto& l : c->lateral) complete = complete && HasBlock(rf.fit.spec, LateralBlockName(*c, l));
    }
    if (!complete) rf.fit.fit.summary.usable = false;
  }
  json rv = json::array();
  for (const RivalFit& rf : out.rivals)
    rv.push_back({{"effect", rf.effect}, {"rival", rf.candidate.name}, {"channels", rf.candidate.channels},
                  {"holdout_rms_mm", Num(rf.holdout_rms_mm)}, {"chosen_holdout_rms_mm", Num(rf.chosen_holdout_rms_mm)},
                  {"z", Num(rf.z)}, {"extra_rms_mm", Num(rf.extra_rms_mm)}, {"refit_usable", rf.fit.fit.summary.usable}});
  dj["rivals"] = rv;
  json advice = json::array();
  for (const EffectResult& e : out.effects) {
    json j = {{"name", e.candidate.name}, {"channels", e.candidate.channels}, {"compensable", e.candidate.compensable},
              {"holdout_rms_before_mm", e.holdout_rms_before_mm}, {"holdout_rms_after_mm", e.holdout_rms_after_mm},
              {"kind", e.candidate.kind}, {"order", e.candidate.order}, {"replaces", e.replaces.empty() ? json(nullptr) : json(e.replaces)},
              {"explained_rms_mm", e.selection.explained_rms_mm},
              {"relative_improvement", e.selection.relative_improvement}, {"z", Num(e.selection.z)},
              {"screen", {{"f_stat", Num(e.screen.f_stat)}, {"p_value", Num(e.screen.p_value)}, {"added_rank", e.screen.added_rank},
                          {"variance_explained", e.screen.rss_before > 0 ? json(1.0 - e.screen.rss_after / e.screen.rss_before) : json(nullptr)}}},
              {"profile", ToJson(e.profile)}};
    const json b = BlockJson(p, out.final_fit, e.candidate.name);
    for (const auto& [key, v] : b.items()) j[key] = v;
    j["exported"] = e.candidate.compensable;
    if (!e.candidate.lateral.empty()) j["lateral"] = LateralJson(p, out.final_fit, e.candidate.name);
    if (!e.candidate.compensable) {
      j["advice"] = e.candidate.advice;
      advice.push_back(e.candidate.name + ": " + e.candidate.advice);
    }
    out.effects_json.push_back(j);
  }
  dj["advice"] = advice;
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
  // "ok" is that the diagnosis ran, not that the residual is explained: the
  // verdict at the top of the report says that.
  const std::string status = d.value("status", std::string("?"));
  const int added = d.value("effects_added", 0);
  if (status == "ok")
    os << "\n  residual diagnosis: " << added << (added == 1 ? " effect" : " effects")
       << " added (what remains: the verdict at the top)\n";
  else
    os << "\n  residual diagnosis: " << status << "\n";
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
    if (e.contains("replaces") && e["replaces"].is_string())
      os << "      in place of '" << e["replaces"].get<std::string>() << "' (a higher order of it)\n";
    os << "      hold-out rms " << f(e["holdout_rms_before_mm"]) << " -> " << f(e["holdout_rms_after_mm"]) << " mm";
    if (e.contains("explained_rms_mm"))
      os << " (explains " << f(e["explained_rms_mm"]) << " mm, z " << f(e["z"], 1) << ")";
    os << "\n";
    if (e.contains("contribution"))
      os << "      contribution rms " << f(e["contribution"]["rms_mm"]) << " mm, max " << f(e["contribution"]["max_abs_mm"])
         << " mm, +- " << f(e["contribution"]["sigma_rms_mm"]) << " mm (1 sigma)\n";
    if (e.contains("lateral"))
      for (const auto& l : e["lateral"])
        os << "      lateral part in " << l.value("axis", std::string("?")) << " (fitted with it, not a height: not exported): rms "
           << f(l["rms_mm"]) << " mm, max " << f(l["max_abs_mm"]) << " mm\n";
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

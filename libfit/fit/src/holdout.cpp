#include "libfit/fit/holdout.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include <Eigen/Cholesky>

#include "libfit/fit/identify.hpp"
#include "libfit/model/basis.hpp"

namespace libfit::fit {

const char* ToString(FoldKind k) noexcept {
  switch (k) {
    case FoldKind::kAuto: return "auto";
    case FoldKind::kPass: return "pass";
    case FoldKind::kStation: return "station";
    case FoldKind::kTheta: return "theta";
    case FoldKind::kSession: return "session";
    case FoldKind::kTimeBlock: return "time_block";
    case FoldKind::kSweep: return "sweep";
    case FoldKind::kGroup: return "group";
  }
  return "?";
}

bool FoldKindFromString(const std::string& s, FoldKind* k) noexcept {
  for (FoldKind c : {FoldKind::kAuto, FoldKind::kPass, FoldKind::kStation, FoldKind::kTheta, FoldKind::kSession,
                     FoldKind::kTimeBlock, FoldKind::kSweep, FoldKind::kGroup})
    if (s == ToString(c)) {
      *k = c;
      return true;
    }
  return false;
}

bool HoldoutOptions::IsValid(std::string* error) const {
  if (time_blocks < 2) {
    if (error) *error = "time_blocks must be >= 2";
    return false;
  }
  if (folds < 2) {
    if (error) *error = "folds must be >= 2";
    return false;
  }
  return true;
}

std::vector<int> MakeFolds(const FitProblem& problem, const HoldoutOptions& options, FoldKind* resolved) {
  const int G = problem.num_groups();
  FoldKind kind = options.kind;
  int max_pass = 0;
  for (const auto& g : problem.groups) max_pass = std::max(max_pass, g.pass);
  (void)max_pass;
  if (kind == FoldKind::kAuto) kind = FoldKind::kSweep;
  std::vector<int> fold(static_cast<std::size_t>(G), -1);
  switch (kind) {
    case FoldKind::kSweep: {
      // Sweeps dealt round-robin: every fold spans the whole program. With a
      // single sweep, its groups are dealt instead.
      int sweeps = 0;
      for (const auto& g : problem.groups) sweeps = std::max(sweeps, g.sweep + 1);
      if (sweeps >= 2) {
        const int k = std::min(options.folds, sweeps);
        for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = problem.groups[static_cast<std::size_t>(g)].sweep % k;
        break;
      }
      kind = FoldKind::kGroup;
      [[fallthrough]];
    }
    case FoldKind::kGroup: {
      const int k = std::min(options.folds, std::max(G, 2));
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = g % k;
      break;
    }
    case FoldKind::kPass:
      // Passes beyond the number of full passes merge into the last fold.
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = problem.groups[static_cast<std::size_t>(g)].pass;
      break;
    case FoldKind::kStation:
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = problem.groups[static_cast<std::size_t>(g)].station;
      break;
    case FoldKind::kSession:
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = problem.groups[static_cast<std::size_t>(g)].session;
      break;
    case FoldKind::kTheta: {
      std::map<long, int> ids;
      for (int g = 0; g < G; ++g) {
        long key = std::lround(model::WrapDeg(problem.groups[static_cast<std::size_t>(g)].theta_deg) / kDirectionTolDeg);
        if (key == std::lround(180.0 / kDirectionTolDeg)) key = std::lround(-180.0 / kDirectionTolDeg);
        auto it = ids.emplace(key, static_cast<int>(ids.size())).first;
        fold[static_cast<std::size_t>(g)] = it->second;
      }
      break;
    }
    case FoldKind::kTimeBlock:
    case FoldKind::kAuto: {
      // Groups are in log order per session: contiguous blocks of equal count.
      kind = FoldKind::kTimeBlock;
      const int k = options.time_blocks;
      for (int g = 0; g < G; ++g) fold[static_cast<std::size_t>(g)] = std::min(k - 1, g * k / std::max(G, 1));
      break;
    }
  }
  *resolved = kind;
  return fold;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Relative pivot below which a fold's normal matrix is rank-deficient (on
// unit-diagonal scaling): the training groups cannot identify the model.
constexpr double kFoldRankTol = 1e-10;

// Solves the symmetric positive semi-definite system A x = b on unit-diagonal
// scaling. Returns false when A is rank-deficient beyond kFoldRankTol.
bool SolveSpd(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, Eigen::VectorXd* x) {
  const Eigen::Index n = A.rows();
  if (n == 0) {
    x->resize(0);
    return true;
  }
  Eigen::VectorXd d(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    if (!(A(k, k) > 0.0)) return false;
    d[k] = 1.0 / std::sqrt(A(k, k));
  }
  const Eigen::MatrixXd As = d.asDiagonal() * A * d.asDiagonal();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(As);
  if (ldlt.info() != Eigen::Success) return false;
  const Eigen::VectorXd D = ldlt.vectorD();
  const double dmax = D.cwiseAbs().maxCoeff();
  if (!(D.minCoeff() > kFoldRankTol * dmax)) return false;
  *x = d.asDiagonal() * ldlt.solve(d.asDiagonal() * b);
  return x->allFinite();
}

// Standard error of sum(ss) / sum(n) with the sweeps as the units (ratio estimator).
double RatioSe(const std::vector<double>& ss, const std::vector<double>& n) {
  double S = 0.0, N = 0.0;
  int B = 0;
  for (std::size_t b = 0; b < ss.size(); ++b)
    if (n[b] > 0) {
      S += ss[b];
      N += n[b];
      ++B;
    }
  if (B < 3 || !(N > 0)) return kNaN;
  const double R = S / N, nbar = N / B;
  double v = 0.0;
  for (std::size_t b = 0; b < ss.size(); ++b)
    if (n[b] > 0) v += (ss[b] - R * n[b]) * (ss[b] - R * n[b]);
  v /= static_cast<double>(B - 1) * B * nbar * nbar;
  return std::sqrt(v);
}

}  // namespace

HoldoutResult LinearCrossValidate(const FitProblem& problem, const Linearization& lin, const std::vector<int>& fold,
                                  FoldKind kind, const Eigen::MatrixXd* extra, const std::vector<int>* not_exported) {
  const int G = problem.num_groups();
  if (static_cast<int>(fold.size()) != G) throw std::invalid_argument("LinearCrossValidate: one fold per group");
  const int n = lin.num_groups(), P = lin.num_params();
  const int m = extra ? static_cast<int>(extra->cols()) : 0;
  if (extra && extra->rows() != lin.J.rows()) throw std::invalid_argument("LinearCrossValidate: extra rows differ");
  HoldoutResult out;
  out.kind = kind;
  out.vertical_mm.assign(static_cast<std::size_t>(G), kNaN);
  // Rows in play: a NaN extra row leaves its group out.
  std::vector<char> usable(static_cast<std::size_t>(n), 1);
  if (extra)
    for (int i = 0; i < n; ++i) usable[static_cast<std::size_t>(i)] = extra->middleRows(3 * i, 3).allFinite();
  Eigen::MatrixXd Jt(lin.J.rows(), P + m);
  Jt.leftCols(P) = lin.J;
  if (m > 0) Jt.rightCols(m) = *extra;
  Eigen::VectorXd r = lin.r;
  for (int i = 0; i < n; ++i)
    if (!usable[static_cast<std::size_t>(i)]) {
      Jt.middleRows(3 * i, 3).setZero();
      r.segment<3>(3 * i).setZero();
    }
  const Eigen::MatrixXd A = Jt.transpose() * Jt;
  const Eigen::VectorXd g = Jt.transpose() * r;
  int nf = 0;
  for (int f : fold) nf = std::max(nf, f + 1);
  std::vector<std::vector<int>> members(static_cast<std::size_t>(nf));  // linearisation rows per fold
  for (int i = 0; i < n; ++i) {
    const int f = fold[static_cast<std::size_t>(lin.groups[static_cast<std::size_t>(i)])];
    if (f >= 0 && usable[static_cast<std::size_t>(i)]) members[static_cast<std::size_t>(f)].push_back(i);
  }
  int sweeps = 0;
  for (const auto& gr : problem.groups) sweeps = std::max(sweeps, gr.sweep + 1);
  std::vector<double> sweep_ss(static_cast<std::size_t>(sweeps), 0.0), sweep_n(static_cast<std::size_t>(sweeps), 0.0);
  double ss = 0.0, mx = 0.0;
  int count = 0;
  for (int f = 0; f < nf; ++f) {
    const auto& rows = members[static_cast<std::size_t>(f)];
    if (rows.empty() || static_cast<int>(rows.size()) == n) continue;
    ++out.folds;
    std::vector<Eigen::Index> idx;
    for (int i : rows)
      for (int a = 0; a < 3; ++a) idx.push_back(3 * i + a);
    const Eigen::MatrixXd Jf = Jt(idx, Eigen::all);
    const Eigen::VectorXd rf = r(idx);
    const Eigen::MatrixXd Af = A - Jf.transpose() * Jf;
    const Eigen::VectorXd gf = g - Jf.transpose() * rf;
    // Parameters no training group touches: the stations held out whole.
    std::vector<int> keep, lost;
    for (int k = 0; k < P + m; ++k) {
      const bool none = !(Af(k, k) > 1e-14 * A(k, k));
      (none && k < P && lin.param_station[static_cast<std::size_t>(k)] >= 0 ? lost : keep).push_back(k);
    }
    Eigen::VectorXd delta = Eigen::VectorXd::Zero(P + m), dk;
    const Eigen::VectorXi ki = Eigen::Map<const Eigen::VectorXi>(keep.data(), static_cast<Eigen::Index>(keep.size()));
    if (!SolveSpd(Af(ki, ki), -gf(ki), &dk)) {
      ++out.unidentifiable_folds;
      if (out.notes.size() < 8)
        out.notes.push_back("fold " + std::to_string(f) + ": the training groups cannot identify the model (rank-deficient)");
      continue;
    }
    for (std::size_t j = 0; j < keep.size(); ++j) delta[keep[j]] = dk[static_cast<Eigen::Index>(j)];
    Eigen::VectorXd ef = rf + Jf * delta;
    if (not_exported)
      for (int k : *not_exported) {
        const int t = lin.tangent_of_coefficient[static_cast<std::size_t>(k)];
        // Tied (a scaling block) or linked (Block::links): carried by its
        // source's column, which stays when the source is exported (a rigid
        // tilt's lateral z terms follow its compensable tilt functions).
        if (t < 0) continue;
        const int col = lin.coef_offset + t;  // r(c = 0) = r(c) - dr/dc c (linear in c)
        ef -= Jf.col(col) * (lin.coefficients[k] + delta[col]);
      }
    if (!lost.empty()) {
      // Registration of the held-out stations on their own groups, model fixed.
      const Eigen::VectorXi li = Eigen::Map<const Eigen::VectorXi>(lost.data(), static_cast<Eigen::Index>(lost.size()));
      const Eigen::MatrixXd Jl = Jf(Eigen::all, li);
      Eigen::VectorXd dl;
      if (!SolveSpd(Jl.transpose() * Jl, -(Jl.transpose() * ef), &dl)) {
        ++out.unidentifiable_folds;
        if (out.notes.size() < 8)
          out.notes.push_back("fold " + std::to_string(f) + ": a held-out station's registration is not determined by its groups");
        continue;
      }
      ef += Jl * dl;
    }
    double fss = 0.0;
    int fn = 0;
    for (std::size_t j = 0; j < rows.size(); ++j) {
      const int i = rows[j];
      const int gi = lin.groups[static_cast<std::size_t>(i)];
      const double v = lin.to_vertical[static_cast<std::size_t>(i)].dot(ef.segment<3>(3 * static_cast<Eigen::Index>(j))) /
                       lin.sqrt_weight[i];
      if (!std::isfinite(v)) continue;
      out.vertical_mm[static_cast<std::size_t>(gi)] = v;
      fss += v * v;
      ++fn;
      mx = std::max(mx, std::abs(v));
      const int sw = problem.groups[static_cast<std::size_t>(gi)].sweep;
      sweep_ss[static_cast<std::size_t>(sw)] += v * v;
      sweep_n[static_cast<std::size_t>(sw)] += 1.0;
    }
    ss += fss;
    count += fn;
    out.fold_rms_mm.push_back(fn ? std::sqrt(fss / fn) : kNaN);
  }
  out.groups = count;
  out.rms_mm = count ? std::sqrt(ss / count) : kNaN;
  out.max_abs_mm = count ? mx : kNaN;
  const double se_ms = RatioSe(sweep_ss, sweep_n);
  out.rms_se_mm = count && out.rms_mm > 0 ? se_ms / (2.0 * out.rms_mm) : kNaN;
  return out;
}

HoldoutResult CrossValidate(const FitProblem& problem, const model::Model& spec, const FitOptions& options,
                            const FitResult& full, const HoldoutOptions& holdout) {
  std::string why;
  if (!holdout.IsValid(&why)) throw std::invalid_argument("HoldoutOptions: " + why);
  (void)spec;
  FoldKind kind = FoldKind::kAuto;
  const std::vector<int> fold = MakeFolds(problem, holdout, &kind);
  const Linearization lin = Linearize(problem, full, options, WeightMode::kRobust);
  HoldoutResult h = LinearCrossValidate(problem, lin, fold, kind);
  if (holdout.kind == FoldKind::kAuto && h.unidentifiable_folds > 0 && kind == FoldKind::kSweep) {
    HoldoutOptions g = holdout;
    g.kind = FoldKind::kGroup;
    const std::vector<int> gf = MakeFolds(problem, g, &kind);
    HoldoutResult hg = LinearCrossValidate(problem, lin, gf, kind);
    hg.notes.insert(hg.notes.begin(), "sweep folds could not identify the model (" + std::to_string(h.unidentifiable_folds) +
                                          " of " + std::to_string(h.folds) + "): groups dealt into folds instead");
    return hg;
  }
  return h;
}

HoldoutDifference CompareHoldouts(const FitProblem& problem, const std::vector<double>& a, const std::vector<double>& b) {
  HoldoutDifference d;
  int sweeps = 0;
  for (const auto& gr : problem.groups) sweeps = std::max(sweeps, gr.sweep + 1);
  std::vector<double> sd(static_cast<std::size_t>(sweeps), 0.0), sn(static_cast<std::size_t>(sweeps), 0.0);
  double sa = 0.0, sb = 0.0;
  for (int g = 0; g < problem.num_groups() && g < static_cast<int>(a.size()) && g < static_cast<int>(b.size()); ++g) {
    const double va = a[static_cast<std::size_t>(g)], vb = b[static_cast<std::size_t>(g)];
    if (!std::isfinite(va) || !std::isfinite(vb)) continue;
    const int s = problem.groups[static_cast<std::size_t>(g)].sweep;
    sd[static_cast<std::size_t>(s)] += va * va - vb * vb;
    sn[static_cast<std::size_t>(s)] += 1.0;
    sa += va * va;
    sb += vb * vb;
    ++d.groups;
  }
  if (d.groups == 0) return d;
  d.ms_a_mm2 = sa / d.groups;
  d.ms_b_mm2 = sb / d.groups;
  d.diff_mm2 = d.ms_a_mm2 - d.ms_b_mm2;
  d.se_mm2 = RatioSe(sd, sn);
  return d;
}

SweepRms SweepRmsOf(const FitProblem& problem, const std::vector<double>& v) {
  SweepRms out;
  int sweeps = 0;
  for (const auto& gr : problem.groups) sweeps = std::max(sweeps, gr.sweep + 1);
  std::vector<double> ss(static_cast<std::size_t>(sweeps), 0.0), n(static_cast<std::size_t>(sweeps), 0.0);
  double s = 0.0;
  for (int g = 0; g < problem.num_groups() && g < static_cast<int>(v.size()); ++g) {
    const double x = v[static_cast<std::size_t>(g)];
    if (!std::isfinite(x)) continue;
    const auto sw = static_cast<std::size_t>(problem.groups[static_cast<std::size_t>(g)].sweep);
    ss[sw] += x * x;
    n[sw] += 1.0;
    s += x * x;
    ++out.groups;
  }
  if (out.groups == 0) return {0, kNaN, kNaN};
  out.rms_mm = std::sqrt(s / out.groups);
  out.se_mm = out.rms_mm > 0 ? RatioSe(ss, n) / (2.0 * out.rms_mm) : kNaN;
  return out;
}

}  // namespace libfit::fit

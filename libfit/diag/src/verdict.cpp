#include "libfit/diag/verdict.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <stdexcept>

#include <Eigen/QR>

#include "libfit/diag/candidates.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/fit/linearized.hpp"
#include "libfit/model/kinematics.hpp"
#include "libfit/runtime/compensator.hpp"

namespace libfit::diag {
namespace {

using nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

json Num(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string Num6(double v) {  // a channel level, as %g prints it
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string Mm(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4f mm", v);
  return b;
}

// The envelope grid of the coverage and of the rivals' comparison: z and x
// over their measured ranges (levels x levels) at every measured direction
// (wrapped, fit::kDirectionTolDeg apart), every channel at its mean over the
// fit's active groups, then each one of `moved` (problem channel indices) at
// the two ends of its measured range (a term in a sensor the grid holds
// still cannot show); and the gauge over its points: a constant and a
// plane in base-frame X, Y, which a tracker registered per station cannot
// see and the controller's taught poses absorb (truth_eval removes the same).
struct Grid {
  struct Pt {
    double z_mm, x_mm, theta_deg;
    int channel;   // problem channel moved to `value`, -1: all at their mean
    double value;
  };
  bool ok = false;
  std::vector<double> thetas;      // measured directions (deg)
  std::vector<double> reach_x_mm;  // per direction: its largest measured x (-inf: none)
  std::vector<int> direction;      // per group: its index in thetas (-1: not active)
  std::vector<double> mean;        // per problem channel: its mean over the active groups where finite
  std::vector<Pt> pts;
  Eigen::MatrixXd gauge;           // pts x 3, orthonormal columns
};

bool ActiveGroup(const fit::FitResult& fit, int g) {
  return g < static_cast<int>(fit.residuals.size()) && fit.residuals[static_cast<std::size_t>(g)].active;
}

bool FiniteRange(const fit::FitProblem& p, const std::string& name, std::pair<double, double>* r) {
  const auto it = p.ranges.find(name);
  if (it == p.ranges.end()) return false;
  *r = it->second;
  return std::isfinite(r->first) && std::isfinite(r->second);
}

Grid MakeGrid(const fit::FitProblem& p, const fit::FitResult& fit, const std::vector<int>& moved, int levels) {
  Grid grid;
  std::pair<double, double> zr, xr;
  if (!FiniteRange(p, "z_mm", &zr) || !FiniteRange(p, "x_mm", &xr)) return grid;
  const std::size_t nc = p.channel_names.size();
  grid.mean.assign(nc, 0.0);
  std::vector<int> count(nc, 0);
  const int ix = p.FindChannel("x_mm");
  int used = 0;
  grid.direction.assign(static_cast<std::size_t>(p.num_groups()), -1);
  for (int g = 0; g < p.num_groups(); ++g) {
    if (!ActiveGroup(fit, g)) continue;
    const double th = model::WrapDeg(p.groups[static_cast<std::size_t>(g)].theta_deg);
    auto it = std::find_if(grid.thetas.begin(), grid.thetas.end(),
                           [&](double t) { return std::abs(model::WrapDeg(t - th)) <= fit::kDirectionTolDeg; });
    if (it == grid.thetas.end()) {
      grid.thetas.push_back(th);
      grid.reach_x_mm.push_back(-std::numeric_limits<double>::infinity());
      it = grid.thetas.end() - 1;
    }
    grid.direction[static_cast<std::size_t>(g)] = static_cast<int>(it - grid.thetas.begin());
    if (ix >= 0) {
      double& r = grid.reach_x_mm[static_cast<std::size_t>(it - grid.thetas.begin())];
      r = std::max(r, p.channel(g, ix));
    }
    for (std::size_t k = 0; k < nc; ++k)
      if (const double v = p.channel(g, static_cast<int>(k)); std::isfinite(v)) grid.mean[k] += v, ++count[k];
    ++used;
  }
  if (used == 0) return grid;
  // A channel missing from some groups (a sensor of one log only) averages
  // over the others; one missing everywhere is NaN.
  for (std::size_t k = 0; k < nc; ++k) grid.mean[k] = count[k] > 0 ? grid.mean[k] / count[k] : kNaN;
  std::vector<std::pair<int, double>> moves = {{-1, 0.0}};
  for (int k : moved) {
    std::pair<double, double> r;
    if (FiniteRange(p, p.channel_names[static_cast<std::size_t>(k)], &r) && r.second > r.first) {
      moves.emplace_back(k, r.first);
      moves.emplace_back(k, r.second);
    }
  }
  for (const auto& [channel, value] : moves)
    for (double th : grid.thetas)
      for (int i = 0; i < levels; ++i)
        for (int j = 0; j < levels; ++j)
          grid.pts.push_back({zr.first + (zr.second - zr.first) * i / (levels - 1),
                              xr.first + (xr.second - xr.first) * j / (levels - 1), th, channel, value});
  // T (mm) for the base-frame X of the gauge: the T_mm channel's mean when
  // the log has one.
  double T_mean_mm = 0.0;
  if (const int ti = p.FindChannel("T_mm"); ti >= 0) {
    int nt = 0;
    for (int g = 0; g < p.num_groups(); ++g) {
      const double v = p.channel(g, ti);
      if (std::isfinite(v)) T_mean_mm += v, ++nt;
    }
    T_mean_mm = nt > 0 ? T_mean_mm / nt : 0.0;
  }
  const Eigen::Index np = static_cast<Eigen::Index>(grid.pts.size());
  Eigen::MatrixXd B(np, 3);
  for (Eigen::Index r = 0; r < np; ++r) {
    const Grid::Pt& q = grid.pts[static_cast<std::size_t>(r)];
    const double a = q.theta_deg * (3.14159265358979323846 / 180.0);
    double P[3];
    model::ReflectorPosition(T_mean_mm, q.x_mm, std::cos(a), std::sin(a), q.z_mm, fit.r0_mm, fit.e_mm, 0.0, P);
    B(r, 0) = 1.0;
    B(r, 1) = P[0] * 1e-3;  // m: keeps the columns' scales comparable
    B(r, 2) = P[1] * 1e-3;
  }
  const Eigen::HouseholderQR<Eigen::MatrixXd> qr(B);
  grid.gauge = qr.householderQ() * Eigen::MatrixXd::Identity(np, 3);
  grid.ok = np > 0;
  return grid;
}

// A model's inputs at a grid point (its variables in slot order; `chan`:
// each slot's problem channel, -1 for none).
void GridInputs(const Grid& grid, const Grid::Pt& q, const std::vector<int>& chan, std::vector<double>* in) {
  in->assign(chan.size(), 0.0);
  for (std::size_t k = model::kSlotTheta + 1; k < chan.size(); ++k)
    if (chan[k] >= 0) (*in)[k] = chan[k] == q.channel ? q.value : grid.mean[static_cast<std::size_t>(chan[k])];
  (*in)[model::kSlotZ] = q.z_mm;
  (*in)[model::kSlotX] = q.x_mm;
  (*in)[model::kSlotTheta] = q.theta_deg;
}

std::vector<int> ChannelsOf(const fit::FitProblem& p, const model::Model& m) {
  std::vector<int> chan;
  for (const auto& v : m.variables()) chan.push_back(p.FindChannel(v));
  return chan;
}

Coverage MeasureCoverage(const fit::FitProblem& p, const fit::FitResult& fit, int levels) {
  Coverage c;
  const model::Model& m = fit.model;
  const int n = m.num_coefficients();
  if (fit.coefficient_covariance.rows() != n || n == 0) return c;
  const std::vector<int> chan = ChannelsOf(p, m);
  std::vector<int> moved;
  for (std::size_t k = model::kSlotTheta + 1; k < chan.size(); ++k)
    if (chan[k] >= 0) moved.push_back(chan[k]);
  const Grid grid = MakeGrid(p, fit, moved, levels);
  if (!grid.ok) return c;
  const std::vector<double>& thetas = grid.thetas;
  // The direction measured least far in x, against the envelope's x max.
  const double x_max_mm = p.ranges.at("x_mm").second;
  c.x_envelope_max_mm = x_max_mm;
  for (std::size_t k = 0; k < thetas.size(); ++k) {
    // A direction measured only at x <= 0 (or at no finite x) reaches nothing.
    const double reach = grid.reach_x_mm[k];
    const double e = !(x_max_mm > 0.0) ? 1.0 : reach > 0.0 ? x_max_mm / reach : std::numeric_limits<double>::infinity();
    if (k == 0 || e > c.x_extrapolation) {
      c.x_extrapolation = e;
      c.x_extrapolation_theta_deg = thetas[k];
      c.x_measured_max_mm = std::isfinite(reach) ? reach : 0.0;
    }
  }
  const std::size_t nb = m.blocks().size();
  const std::unique_ptr<bool[]> mask(new bool[nb]);
  for (std::size_t b = 0; b < nb; ++b) mask[b] = m.blocks()[b].compensable;
  // Every level of a categorical channel of the compensation at every
  // measured direction (Coverage::level_channel): the first level short of one.
  // A scaling block (the sag times a level's scale, Block::scales) is left
  // out: its shape at every direction is the base sag's, which every level's
  // dwells measure; a level's own shape (levels(c)*(x/xm)^k) is not.
  std::set<int> categorical;
  for (const auto& b : m.blocks())
    if (b.compensable && b.scales < 0)
      for (const auto& f : b.factors)
        if (f.basis.kind() == model::BasisKind::kIndicator && chan[static_cast<std::size_t>(f.variable)] >= 0)
          categorical.insert(f.variable);
  for (int k : categorical) {
    std::map<double, std::set<std::size_t>> seen;  // level -> directions (thetas index)
    for (int g = 0; g < p.num_groups(); ++g) {
      const int t = grid.direction[static_cast<std::size_t>(g)];
      if (t < 0) continue;  // not active
      const double v = p.channel(g, chan[static_cast<std::size_t>(k)]);
      if (!std::isfinite(v)) continue;
      const double level = std::round(v);  // the indicator's level (Basis::Indicator: round(v) == level)
      seen[level].insert(static_cast<std::size_t>(t));
    }
    for (const auto& [level, dirs] : seen) {
      if (dirs.size() == thetas.size()) continue;
      c.level_channel = m.variables()[static_cast<std::size_t>(k)];
      c.level_value = level;
      for (std::size_t t = 0; t < thetas.size(); ++t)
        (dirs.count(t) ? c.level_measured_theta_deg : c.level_missing_theta_deg).push_back(thetas[t]);
      std::sort(c.level_measured_theta_deg.begin(), c.level_measured_theta_deg.end());
      std::sort(c.level_missing_theta_deg.begin(), c.level_missing_theta_deg.end());
      break;
    }
    if (!c.level_channel.empty()) break;
  }
  const Eigen::Index np = static_cast<Eigen::Index>(grid.pts.size());
  Eigen::MatrixXd G(np, n);
  Eigen::VectorXd row(n);
  std::vector<double> in;
  for (Eigen::Index r = 0; r < np; ++r) {
    const Grid::Pt& q = grid.pts[static_cast<std::size_t>(r)];
    GridInputs(grid, q, chan, &in);
    m.DesignRow(in.data(), row.data(), mask.get());
    G.row(r) = row.transpose();
    const double dz = std::abs(m.EvaluateCompensable(in.data()));
    if (!(dz <= c.max_abs_dz_mm) && std::isfinite(c.max_abs_dz_mm)) {  // the first non-finite one stays
      c.max_abs_dz_mm = std::isfinite(dz) ? dz : std::numeric_limits<double>::infinity();
      c.max_abs_dz_z_mm = q.z_mm;
      c.max_abs_dz_x_mm = q.x_mm;
      c.max_abs_dz_theta_deg = q.theta_deg;
      c.max_abs_dz_channel = q.channel >= 0 ? p.channel_names[static_cast<std::size_t>(q.channel)] : std::string();
      c.max_abs_dz_channel_value = q.channel >= 0 ? q.value : 0.0;
    }
  }
  // The gauge projected out of each row.
  G -= grid.gauge * (grid.gauge.transpose() * G);
  // The directions a rank-deficient fit's pseudo-inverse leaves out
  // (FitResult::coefficient_null_directions): dz along them is not
  // determined by the data, however small the covariance says it is.
  const Eigen::MatrixXd& N = fit.coefficient_null_directions;
  const bool has_null = N.rows() == n && N.cols() > 0;
  std::vector<double> sig;
  for (Eigen::Index r = 0; r < np; ++r) {
    const double v = G.row(r).dot(fit.coefficient_covariance * G.row(r).transpose());
    double vn = 0.0;
    if (has_null)
      for (Eigen::Index k = 0; k < N.cols(); ++k) {
        double d = 0.0;  // row . column, skipping 0 * inf
        for (Eigen::Index i = 0; i < n; ++i)
          if (G(r, i) != 0.0 && N(i, k) != 0.0) d += G(r, i) * N(i, k);
        vn += d * d;
      }
    c.max_null_dz_mm = std::max(c.max_null_dz_mm, std::sqrt(vn));
    const double s = std::isnan(v) ? kNaN : std::sqrt(std::max(v, 0.0) + vn);  // rounding can dip below 0; inf stays
    if (std::isnan(s)) continue;
    sig.push_back(s);
    if (s > c.max_dz_sigma_mm) {
      const Grid::Pt& q = grid.pts[static_cast<std::size_t>(r)];
      c.max_dz_sigma_mm = s;
      c.z_mm = q.z_mm;
      c.x_mm = q.x_mm;
      c.theta_deg = q.theta_deg;
      c.channel = q.channel >= 0 ? p.channel_names[static_cast<std::size_t>(q.channel)] : std::string();
      c.channel_value = q.channel >= 0 ? q.value : 0.0;
    }
  }
  if (sig.empty()) return c;
  std::nth_element(sig.begin(), sig.begin() + static_cast<std::ptrdiff_t>(sig.size() / 2), sig.end());
  c.median_dz_sigma_mm = sig[sig.size() / 2];
  c.computed = true;
  return c;
}

// The largest difference of two models' dz (every term: what each says the
// robot does) on the grid over both models' channels, the gauge projected
// out. The session's time and the station stay at their means: they do not
// recur in operation. max_diff_mm inf when a point does not evaluate.
Coverage::Rival ComparePredictions(const fit::FitProblem& p, const fit::FitResult& a, const fit::FitResult& b,
                                   int levels) {
  Coverage::Rival out;
  out.max_diff_mm = std::numeric_limits<double>::infinity();
  const std::vector<int> chan_a = ChannelsOf(p, a.model), chan_b = ChannelsOf(p, b.model);
  std::set<int> moved;
  for (const auto* chan : {&chan_a, &chan_b})
    for (std::size_t k = model::kSlotTheta + 1; k < chan->size(); ++k)
      if (const int ch = (*chan)[k]; ch >= 0 && !SessionOnly(p.channel_names[static_cast<std::size_t>(ch)]))
        moved.insert(ch);
  const Grid grid = MakeGrid(p, a, {moved.begin(), moved.end()}, levels);
  if (!grid.ok) return out;
  const Eigen::Index np = static_cast<Eigen::Index>(grid.pts.size());
  Eigen::VectorXd d(np);
  std::vector<double> in_a, in_b;
  for (Eigen::Index r = 0; r < np; ++r) {
    const Grid::Pt& q = grid.pts[static_cast<std::size_t>(r)];
    GridInputs(grid, q, chan_a, &in_a);
    GridInputs(grid, q, chan_b, &in_b);
    d(r) = a.model.Evaluate(in_a.data()) - b.model.Evaluate(in_b.data());
    if (!std::isfinite(d(r))) return out;
  }
  d -= grid.gauge * (grid.gauge.transpose() * d);
  Eigen::Index at = 0;
  out.max_diff_mm = d.cwiseAbs().maxCoeff(&at);
  const Grid::Pt& q = grid.pts[static_cast<std::size_t>(at)];
  out.z_mm = q.z_mm;
  out.x_mm = q.x_mm;
  out.theta_deg = q.theta_deg;
  out.channel = q.channel >= 0 ? p.channel_names[static_cast<std::size_t>(q.channel)] : std::string();
  out.channel_value = q.channel >= 0 ? q.value : 0.0;
  return out;
}

}  // namespace

bool VerdictOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(explained_factor >= 1.0)) return fail("explained_factor must be >= 1");
  if (!(max_downweighted_fraction >= 0.0 && max_downweighted_fraction <= 1.0))
    return fail("max_downweighted_fraction must be in [0, 1]");
  if (max_correlates < 0) return fail("max_correlates must be >= 0");
  if (!(correlate_p_max > 0.0 && correlate_p_max <= 1.0)) return fail("correlate_p_max must be in (0, 1]");
  if (coverage_levels < 2) return fail("coverage_levels must be >= 2");
  if (!(coverage_limit_mm > 0.0)) return fail("coverage_limit_mm must be > 0");
  if (!(max_x_extrapolation >= 1.0)) return fail("max_x_extrapolation must be >= 1");
  return profile.IsValid(error);
}

Verdict MakeVerdict(const fit::FitProblem& p, const fit::ModelFit& m, const fit::NoiseFloor& noise,
                    const fit::FitOptions& fit_options, const std::vector<std::string>& advice,
                    const VerdictOptions& o, const std::vector<RivalFit>& rivals) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("VerdictOptions: " + why);
  Verdict v;
  v.factor = o.explained_factor;
  v.noise_floor_mm = noise.floor_mm;
  v.noise_floor_se_mm = noise.floor_se_mm;
  v.holdout_rms_mm = m.holdout.rms_mm;
  v.holdout_rms_se_mm = m.holdout.rms_se_mm;
  v.groups = m.fit.summary.groups;
  v.downweighted_groups = m.fit.summary.downweighted_groups;
  v.downweighted_fraction = v.groups > 0 ? static_cast<double>(v.downweighted_groups) / v.groups : 0.0;
  // A few groups the robust loss down-weights are outliers (a beam-break
  // glitch, a state seen once): left out of the verdict's rms and counted.
  // Many are misfit: then every group counts.
  if (v.downweighted_fraction <= o.max_downweighted_fraction && v.downweighted_groups > 0 &&
      m.holdout.vertical_mm.size() == m.fit.residuals.size()) {
    double ss = 0.0;
    int n = 0;
    for (std::size_t g = 0; g < m.fit.residuals.size(); ++g) {
      const double e = m.holdout.vertical_mm[g];
      if (!std::isfinite(e)) continue;
      if (m.fit.residuals[g].weight < 1.0) {
        ++v.outliers_excluded;
        continue;
      }
      ss += e * e;
      ++n;
    }
    if (n > 0) v.holdout_rms_mm = std::sqrt(ss / n);
  }
  v.ratio = noise.floor_mm > 0 ? v.holdout_rms_mm / noise.floor_mm : kNaN;
  v.explained = std::isfinite(v.ratio) && v.ratio <= o.explained_factor;

  // The exported compensation's hold-out: nuisance blocks fitted, not applied.
  // A horizontal block (the lateral part of a tilt) moves no height: not one.
  std::vector<int> nuisance;
  for (const auto& b : m.fit.model.blocks())
    if (!b.compensable && b.axis == model::kAxisSag)
      for (int k = 0; k < b.size; ++k) nuisance.push_back(b.offset + k);
  if (nuisance.empty()) {
    v.exported_holdout = m.holdout;
  } else {
    fit::HoldoutOptions ho;
    ho.kind = m.holdout.kind;
    fit::FoldKind kind = ho.kind;
    const std::vector<int> fold = fit::MakeFolds(p, ho, &kind);
    const fit::Linearization lin = fit::Linearize(p, m.fit, fit_options, fit::WeightMode::kRobust);
    v.exported_holdout = fit::LinearCrossValidate(p, lin, fold, kind, nullptr, &nuisance);
  }
  v.exported_holdout_rms_mm = v.exported_holdout.rms_mm;
  v.exported_holdout_rms_se_mm = v.exported_holdout.rms_se_mm;

  // A nuisance effect that recurs in operation (it depends on something
  // other than the session's time or the tracker station: the direction of
  // the last move, a rate, a sensor the controller lacks) stays in the robot
  // after compensation: the data are explained, the exported compensation is
  // not, so the status follows what the compensation leaves.
  const auto& vars = m.fit.model.variables();
  for (const auto& blk : m.fit.model.blocks()) {
    if (blk.compensable || blk.axis != model::kAxisSag) continue;
    bool recurs = false, beyond_axes = false;
    for (const auto& f : blk.factors) {
      if (f.variable <= model::kSlotTheta) continue;
      beyond_axes = true;
      const std::string& name = vars[static_cast<std::size_t>(f.variable)];
      if (!SessionOnly(name)) recurs = true;
    }
    if (!beyond_axes) recurs = true;  // a shape in z, x, theta alone is the robot's
    if (recurs) v.uncompensated_effects.push_back(blk.name);
  }
  const double exported_ratio = noise.floor_mm > 0 ? v.exported_holdout_rms_mm / noise.floor_mm : kNaN;
  const bool only_with_nuisance =
      v.explained && !v.uncompensated_effects.empty() && !(exported_ratio <= o.explained_factor);
  if (only_with_nuisance) v.explained = false;

  v.coverage = MeasureCoverage(p, m.fit, o.coverage_levels);
  v.coverage.limit_mm = o.coverage_limit_mm;
  v.coverage.x_extrapolation_limit = o.max_x_extrapolation;
  // Without a covariance nothing says the compensation is determined.
  const bool extrapolated = v.coverage.x_extrapolation > o.max_x_extrapolation;
  const bool level_short = !v.coverage.level_channel.empty();
  // The rival that says the robot sags most differently, when by more than
  // the limit (or on a point where either does not evaluate: inf).
  for (const RivalFit& rf : rivals) {
    if (!rf.fit.fit.summary.usable) continue;  // a refit that fails is no explanation of the log
    Coverage::Rival r = ComparePredictions(p, m.fit, rf.fit.fit, o.coverage_levels);
    if (!(r.max_diff_mm > v.coverage.limit_mm) || (!v.coverage.rival.effect.empty() && !(r.max_diff_mm > v.coverage.rival.max_diff_mm)))
      continue;
    r.effect = rf.effect;
    r.rival = rf.candidate.name;
    r.channels = rf.candidate.channels;
    r.holdout_rms_mm = rf.holdout_rms_mm;
    r.chosen_holdout_rms_mm = rf.chosen_holdout_rms_mm;
    r.z = rf.z;
    v.coverage.rival = std::move(r);
  }
  const bool rival = !v.coverage.rival.effect.empty();
  v.coverage.dz_cap_mm = runtime::CompensatorOptions{}.max_abs_dz_mm;
  const bool capped = v.coverage.computed && !(v.coverage.max_abs_dz_mm <= v.coverage.dz_cap_mm);
  v.coverage.determined = v.coverage.computed && v.coverage.max_dz_sigma_mm <= v.coverage.limit_mm && !extrapolated &&
                          !level_short && !rival && !capped;
  // Not determined by the reach alone (the covariance is small everywhere).
  const bool reach_only = extrapolated && v.coverage.computed && v.coverage.max_dz_sigma_mm <= v.coverage.limit_mm;
  // ... or by a categorical level's directions alone.
  const bool level_only =
      level_short && !extrapolated && v.coverage.computed && v.coverage.max_dz_sigma_mm <= v.coverage.limit_mm;
  auto deg_list = [](const std::vector<double>& d) {
    std::string s;
    char t[32];
    for (double x : d) {
      std::snprintf(t, sizeof t, "%s%.1f", s.empty() ? "" : ", ", x);
      s += t;
    }
    return s;
  };

  // What the remaining residual depends on.
  if (static_cast<int>(m.holdout.vertical_mm.size()) == p.num_groups()) {
    std::vector<ResidualProfile> prof = ProfileAll(p, m.holdout.vertical_mm, o.profile);
    std::sort(prof.begin(), prof.end(),
              [](const ResidualProfile& a, const ResidualProfile& b) { return a.variance_explained > b.variance_explained; });
    for (const auto& pr : prof) {
      if (static_cast<int>(v.correlates.size()) >= o.max_correlates) break;
      if (pr.channel == "station" || pr.levels < 2 || !(pr.p_value < o.correlate_p_max)) continue;
      v.correlates.push_back({pr.channel, pr.variance_explained, pr.p_value});
    }
  }

  char b[512];
  if (!std::isfinite(v.ratio)) {
    v.message = "no verdict: the noise floor could not be estimated (no dwell group has two samples)";
  } else if (only_with_nuisance) {
    std::snprintf(b, sizeof b,
                  "explained only with terms the compensation does not apply: the exported compensation leaves %s "
                  "held out, %.1f times the noise floor (%s), from ",
                  Mm(v.exported_holdout_rms_mm).c_str(), exported_ratio, Mm(v.noise_floor_mm).c_str());
    v.message = b;
    for (std::size_t k = 0; k < v.uncompensated_effects.size(); ++k)
      v.message += (k ? ", " : "") + std::string("'") + v.uncompensated_effects[k] + "'";
  } else if (v.explained) {
    std::snprintf(b, sizeof b, "explained: %s held out, %.2f times the noise floor (%s)", Mm(v.holdout_rms_mm).c_str(),
                  v.ratio, Mm(v.noise_floor_mm).c_str());
    v.message = b;
  } else {
    std::snprintf(b, sizeof b, "unexplained structure remains: %s held out, %.1f times the noise floor (%s)",
                  Mm(v.holdout_rms_mm).c_str(), v.ratio, Mm(v.noise_floor_mm).c_str());
    v.message = b;
    if (!v.correlates.empty()) {
      v.message += "; it depends most on";
      for (std::size_t k = 0; k < v.correlates.size(); ++k) {
        std::snprintf(b, sizeof b, "%s %s (%.0f %% of its variance)", k ? "," : "", v.correlates[k].channel.c_str(),
                      100.0 * v.correlates[k].variance_explained);
        v.message += b;
      }
    }
  }
  if (v.outliers_excluded > 0 && !only_with_nuisance) {
    std::snprintf(b, sizeof b, " (%d outlier group%s left out)", v.outliers_excluded, v.outliers_excluded > 1 ? "s" : "");
    v.message += b;
  }
  if (v.downweighted_fraction > o.max_downweighted_fraction) {
    std::snprintf(b, sizeof b, "; the robust loss down-weights %d of %d groups (%.0f %%): misfit, not outliers",
                  v.downweighted_groups, v.groups, 100.0 * v.downweighted_fraction);
    v.message += b;
  }
  // The channel the grid moved to an end of its measured range there, if any.
  std::string at_channel;
  if (!v.coverage.channel.empty()) {
    std::snprintf(b, sizeof b, " with %s at %.6g (an end of its measured range)", v.coverage.channel.c_str(),
                  v.coverage.channel_value);
    at_channel = b;
  }
  if (!v.coverage.computed) {
    v.message += "; the uncertainty of the compensation over its envelope could not be computed (no covariance)";
  } else if (!v.coverage.determined && v.coverage.max_null_dz_mm > v.coverage.limit_mm) {
    std::snprintf(b, sizeof b,
                  "; the compensation is not identifiable from this log: a combination of its terms that the "
                  "data do not constrain (see observability) moves dz by %s (1 sigma) at theta %.1f deg, x %.0f mm, "
                  "z %.0f mm",
                  std::isfinite(v.coverage.max_null_dz_mm) ? Mm(v.coverage.max_null_dz_mm).c_str() : "an unbounded amount",
                  v.coverage.theta_deg, v.coverage.x_mm, v.coverage.z_mm);
    v.message += b;
    v.message += at_channel;
  } else if (!v.coverage.determined && v.coverage.max_dz_sigma_mm > v.coverage.limit_mm) {
    std::snprintf(b, sizeof b,
                  "; the compensation is not determined everywhere in its envelope: dz +- %s (1 sigma) at theta "
                  "%.1f deg, x %.0f mm, z %.0f mm%s, above the %s limit",
                  Mm(v.coverage.max_dz_sigma_mm).c_str(), v.coverage.theta_deg, v.coverage.x_mm, v.coverage.z_mm,
                  at_channel.c_str(), Mm(v.coverage.limit_mm).c_str());
    v.message += b;
  } else if (reach_only && !std::isfinite(v.coverage.x_extrapolation)) {
    std::snprintf(b, sizeof b,
                  "; the compensation is extrapolated at theta %.1f deg: measured there only at x <= 0 mm, exported "
                  "up to %.0f mm",
                  v.coverage.x_extrapolation_theta_deg, v.coverage.x_envelope_max_mm);
    v.message += b;
  } else if (reach_only) {
    std::snprintf(b, sizeof b,
                  "; the compensation is extrapolated at theta %.1f deg: measured there only up to x %.0f mm of "
                  "the %.0f mm exported (%.1fx, limit %.3gx; a misfit at the last measured x grows %.0fx with "
                  "(x/xm)^2)",
                  v.coverage.x_extrapolation_theta_deg, v.coverage.x_measured_max_mm, v.coverage.x_envelope_max_mm,
                  v.coverage.x_extrapolation, o.max_x_extrapolation, v.coverage.x_extrapolation * v.coverage.x_extrapolation);
    v.message += b;
  } else if (level_only) {
    v.message += "; the compensation is extrapolated for " + v.coverage.level_channel + " = " + Num6(v.coverage.level_value) +
                 " at theta " + deg_list(v.coverage.level_missing_theta_deg) + " deg: that level was measured only at theta " +
                 deg_list(v.coverage.level_measured_theta_deg) + " deg, and the shape fitted there is assumed at every direction";
  }
  const Coverage::Rival& rv = v.coverage.rival;
  std::string rival_at;
  if (rival) {
    char zb[48];
    if (std::isfinite(rv.z))
      std::snprintf(zb, sizeof zb, "not rejected: z %.1f", rv.z);
    else
      std::snprintf(zb, sizeof zb, "no standard error: fewer than 3 sweeps");
    std::snprintf(b, sizeof b, "theta %.1f deg, x %.0f mm, z %.0f mm", rv.theta_deg, rv.x_mm, rv.z_mm);
    rival_at = b;
    if (!rv.channel.empty()) rival_at += " with " + rv.channel + " at " + Num6(rv.channel_value);
    v.message += "; the log fits a rival as well: '" + rv.rival + "' in place of '" + rv.effect + "' (hold-out " +
                 Mm(rv.holdout_rms_mm) + " against " + Mm(rv.chosen_holdout_rms_mm) + ", " + zb +
                 ") and says the robot sags differently by up to " +
                 (std::isfinite(rv.max_diff_mm) ? Mm(rv.max_diff_mm) + " at " + rival_at
                                                : std::string("an amount that does not evaluate on the envelope"));
  }
  if (capped) {
    std::snprintf(b, sizeof b,
                  "; the exported dz reaches %s at theta %.1f deg, x %.0f mm, z %.0f mm, beyond the runtime's cap of "
                  "%s: a controller applies the cap there, not the model",
                  std::isfinite(v.coverage.max_abs_dz_mm) ? Mm(v.coverage.max_abs_dz_mm).c_str() : "a non-finite value",
                  v.coverage.max_abs_dz_theta_deg, v.coverage.max_abs_dz_x_mm, v.coverage.max_abs_dz_z_mm,
                  Mm(v.coverage.dz_cap_mm).c_str());
    v.message += b;
    if (!v.coverage.max_abs_dz_channel.empty())
      v.message += " (with " + v.coverage.max_abs_dz_channel + " at " + Num6(v.coverage.max_abs_dz_channel_value) + ")";
  }
  if (v.explained && capped) {
    v.next_step = "do not export this file: a term of the compensation grows beyond the runtime's cap at an end of "
                  "the envelope (see the message); refit with --no-diagnose or measure that end of the range, and "
                  "compare";
  } else if (v.explained && level_only) {
    v.next_step = "measure dwells with " + v.coverage.level_channel + " = " + Num6(v.coverage.level_value) + " at theta " +
                  deg_list(v.coverage.level_missing_theta_deg) +
                  " deg as well (every level of a channel the compensation uses, at every direction) and refit; until "
                  "then the compensation there is an extrapolation";
  } else if (v.explained && reach_only) {
    std::snprintf(b, sizeof b,
                  "measure dwells at theta %.1f deg out to x %.0f mm (the reflector must be visible there: another "
                  "station, or `deflect plan` for the poses that determine the model) and refit; until then the "
                  "compensation there is an extrapolation",
                  v.coverage.x_extrapolation_theta_deg, v.coverage.x_envelope_max_mm);
    v.next_step = b;
  } else if (v.explained && rival && v.coverage.computed && v.coverage.max_dz_sigma_mm <= v.coverage.limit_mm) {
    v.next_step = "log dwells where '" + rv.rival + "' and '" + rv.effect + "' differ" +
                  (rival_at.empty() ? std::string() : " (most at " + rival_at + ")") +
                  ", with " + (rv.channels.empty() ? std::string("its channel") : rv.channels.front()) +
                  " varying on its own (a direction: each pose approached from both sides; a sensor: a temperature "
                  "that does not follow the time; an axis: the poses between those measured), and refit; until then "
                  "the compensation assumes '" + rv.effect + "'";
  } else if (v.explained && v.coverage.computed && !v.coverage.determined) {
    std::snprintf(b, sizeof b,
                  "measure dwells near theta %.1f deg, x %.0f mm, z %.0f mm (the reflector must be visible there: "
                  "another station, or `deflect plan` for the poses that determine the model) and refit; until then "
                  "the compensation there is poorly determined",
                  v.coverage.theta_deg, v.coverage.x_mm, v.coverage.z_mm);
    v.next_step = b;
  } else if (v.explained) {
    v.next_step = "export the compensation file and verify it on a fresh log with `deflect check`";
    if (!nuisance.empty()) {
      std::snprintf(b, sizeof b, "; the nuisance terms leave %s after compensation", Mm(v.exported_holdout_rms_mm).c_str());
      v.next_step += b;
      for (const auto& a : advice) v.next_step += "; " + a;
    }
  } else if (only_with_nuisance) {
    v.next_step = "give the controller what these effects depend on and refit with it (a direction or rate channel: "
                  "deflect fit --motion-inputs), or remove their cause";
    for (const auto& a : advice) v.next_step += "; " + a;
  } else if (std::isfinite(v.ratio)) {
    v.next_step = "the compensation holds only what the model holds: look at the residual against " +
                  (v.correlates.empty() ? std::string("each channel") : v.correlates.front().channel) +
                  " (the report's residual plots), measure more levels of it or log the quantity that drives it, and refit";
  } else {
    v.next_step = "log settled dwells of at least two tracker samples so the noise can be estimated";
  }
  return v;
}

nlohmann::json ToJson(const Verdict& v) {
  json c = json::array();
  for (const auto& k : v.correlates)
    c.push_back({{"channel", k.channel}, {"variance_explained", k.variance_explained}, {"p_value", Num(k.p_value)}});
  return {{"status", v.explained ? "explained" : "unexplained"},
          {"noise_floor_mm", Num(v.noise_floor_mm)},
          {"noise_floor_se_mm", Num(v.noise_floor_se_mm)},
          {"holdout_rms_mm", Num(v.holdout_rms_mm)},
          {"holdout_rms_se_mm", Num(v.holdout_rms_se_mm)},
          {"ratio", Num(v.ratio)},
          {"factor", v.factor},
          {"exported_holdout_rms_mm", Num(v.exported_holdout_rms_mm)},
          {"uncompensated_effects", v.uncompensated_effects},
          {"exported_holdout_rms_se_mm", Num(v.exported_holdout_rms_se_mm)},
          {"groups", v.groups},
          {"downweighted_groups", v.downweighted_groups},
          {"downweighted_fraction", v.downweighted_fraction},
          {"outliers_excluded", v.outliers_excluded},
          {"correlates", c},
          {"coverage", {{"computed", v.coverage.computed},
                        {"max_dz_sigma_mm", v.coverage.computed ? Num(v.coverage.max_dz_sigma_mm) : json(nullptr)},
                        {"median_dz_sigma_mm", v.coverage.computed ? Num(v.coverage.median_dz_sigma_mm) : json(nullptr)},
                        {"at", !v.coverage.computed ? json(nullptr)
                               : v.coverage.channel.empty()
                                   ? json{{"z_mm", v.coverage.z_mm}, {"x_mm", v.coverage.x_mm},
                                          {"theta_deg", v.coverage.theta_deg}}
                                   : json{{"z_mm", v.coverage.z_mm}, {"x_mm", v.coverage.x_mm},
                                          {"theta_deg", v.coverage.theta_deg}, {"channel", v.coverage.channel},
                                          {"value", v.coverage.channel_value}}},
                        {"null_dz_mm", v.coverage.computed ? Num(v.coverage.max_null_dz_mm) : json(nullptr)},
                        {"limit_mm", Num(v.coverage.limit_mm)},
                        {"x_reach", {{"theta_deg", Num(v.coverage.x_extrapolation_theta_deg)},
                                     {"measured_x_max_mm", Num(v.coverage.x_measured_max_mm)},
                                     {"envelope_x_max_mm", Num(v.coverage.x_envelope_max_mm)},
                                     {"extrapolation", Num(v.coverage.x_extrapolation)},
                                     {"limit", v.coverage.x_extrapolation_limit}}},
                        {"level_reach", v.coverage.level_channel.empty()
                                            ? json(nullptr)
                                            : json{{"channel", v.coverage.level_channel},
                                                   {"level", v.coverage.level_value},
                                                   {"measured_theta_deg", v.coverage.level_measured_theta_deg},
                                                   {"missing_theta_deg", v.coverage.level_missing_theta_deg}}},
                        {"rival", v.coverage.rival.effect.empty()
                                      ? json(nullptr)
                                      : json{{"effect", v.coverage.rival.effect},
                                             {"rival", v.coverage.rival.rival},
                                             {"channels", v.coverage.rival.channels},
                                             {"holdout_rms_mm", Num(v.coverage.rival.holdout_rms_mm)},
                                             {"chosen_holdout_rms_mm", Num(v.coverage.rival.chosen_holdout_rms_mm)},
                                             {"z", Num(v.coverage.rival.z)},
                                             {"max_diff_mm", Num(v.coverage.rival.max_diff_mm)},
                                             {"at", {{"z_mm", v.coverage.rival.z_mm}, {"x_mm", v.coverage.rival.x_mm},
                                                     {"theta_deg", v.coverage.rival.theta_deg},
                                                     {"channel", v.coverage.rival.channel.empty() ? json(nullptr) : json(v.coverage.rival.channel)},
                                                     {"value", v.coverage.rival.channel.empty() ? json(nullptr) : json(v.coverage.rival.channel_value)}}}}},
                        {"max_abs_dz", !v.coverage.computed ? json(nullptr) : json{{"mm", Num(v.coverage.max_abs_dz_mm)}, {"cap_mm", Num(v.coverage.dz_cap_mm)},
                                        {"at", {{"z_mm", v.coverage.max_abs_dz_z_mm}, {"x_mm", v.coverage.max_abs_dz_x_mm},
                                                {"theta_deg", v.coverage.max_abs_dz_theta_deg},
                                                {"channel", v.coverage.max_abs_dz_channel.empty() ? json(nullptr) : json(v.coverage.max_abs_dz_channel)},
                                                {"value", v.coverage.max_abs_dz_channel.empty() ? json(nullptr) : json(v.coverage.max_abs_dz_channel_value)}}}}},
                        {"determined", v.coverage.determined}}},
          {"message", v.message},
          {"next_step", v.next_step}};
}

}  // namespace libfit::diag

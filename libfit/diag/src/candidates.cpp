#include "libfit/diag/candidates.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "libfit/fit/identify.hpp"

namespace libfit::diag {
namespace {

bool IsDerived(const std::string& ch) { return ch.find(':') != std::string::npos; }

struct ChannelInfo {
  int index = -1;
  double lo = 0.0, hi = 0.0;
  std::vector<double> levels;  // distinct values (up to a cap)
  int num_levels = 0;
  bool integer = true;
};

ChannelInfo Info(const fit::FitProblem& p, int c) {
  ChannelInfo ci;
  ci.index = c;
  std::vector<double> v;
  for (int g = 0; g < p.num_groups(); ++g) {
    const double x = p.channel(g, c);
    if (std::isfinite(x)) v.push_back(x);
  }
  if (v.empty()) return ci;
  std::sort(v.begin(), v.end());
  ci.lo = v.front();
  ci.hi = v.back();
  const double tol = std::max(1e-6 * (ci.hi - ci.lo), 1e-9);
  for (double x : v)
    if (std::abs(x - std::round(x)) > 1e-6) ci.integer = false;
  for (double x : v) {
    if (ci.integer) x = std::round(x);  // levels of a categorical channel are exact integers
    if (ci.levels.empty() || x - ci.levels.back() > tol) ci.levels.push_back(x);
  }
  ci.num_levels = static_cast<int>(ci.levels.size());
  return ci;
}

// v * q(v), q = Chebyshev with n functions over [lo, hi] (n = 1: v alone).
std::vector<std::pair<std::string, model::Basis>> SmoothFactors(const std::string& ch, const ChannelInfo& ci, int n) {
  const double s = std::max({std::abs(ci.lo), std::abs(ci.hi), 1e-9});
  std::vector<std::pair<std::string, model::Basis>> f = {{ch, model::Basis::Power({1}, s)}};
  if (n >= 2) f.emplace_back(ch, model::Basis::Chebyshev(n, ci.lo, ci.hi));
  return f;
}

}  // namespace

bool CandidateOptions::IsValid(std::string* error) const {
  if (max_smooth_functions < 1 || max_smooth_functions > model::kMaxBasisSize) {
    if (error) *error = "max_smooth_functions must be in 1..32";
    return false;
  }
  if (max_categorical_levels < 2) {
    if (error) *error = "max_categorical_levels must be >= 2";
    return false;
  }
  return true;
}

bool ChannelKnownAtRunTime(const std::string& ch, const CandidateOptions& o) {
  if (ch == "t_s" || ch == "station" || ch == "comp_mm") return false;
  if (std::find(o.unknown_channels.begin(), o.unknown_channels.end(), ch) != o.unknown_channels.end()) return false;
  if (IsDerived(ch)) return o.motion_inputs;
  return true;
}

model::Model WithCandidate(const model::Model& spec, const Candidate& c) {
  model::Model m = spec;
  model::Block b;
  b.name = c.name;
  b.compensable = c.compensable;
  for (const auto& [var, basis] : c.factors) b.factors.push_back({m.AddVariable(var), basis});
  m.AddBlock(b);
  return m;
}

std::vector<Candidate> BuildCandidates(const fit::FitProblem& p, const CandidateOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("CandidateOptions: " + why);
  std::vector<Candidate> out;
  const double xm = p.x_max_mm > 0 ? p.x_max_mm : 1.0;
  auto finish = [&](Candidate c) {
    std::set<std::string> vars;
    for (const auto& f : c.factors) vars.insert(f.first);
    c.order = vars.size() > 1 ? 2 : 1;  // a main effect is a function of one variable
    c.compensable = true;
    for (const auto& ch : c.channels) c.compensable = c.compensable && ChannelKnownAtRunTime(ch, o);
    for (const auto& q : out)
      if (q.name == c.name) return;
    out.push_back(std::move(c));
  };
  // The paper block's factors (x^2 (x) Lagrange z (x) sextic theta), by variable name.
  const model::Model paper = fit::PaperSpec(p);
  std::vector<std::pair<std::string, model::Basis>> paper_factors;
  for (const auto& f : paper.blocks().front().factors)
    paper_factors.emplace_back(paper.variables()[static_cast<std::size_t>(f.variable)], f.basis);

  const int ix = p.FindChannel("x_mm");
  const ChannelInfo xi = Info(p, ix);
  // 1. Beam bending beyond the paper's x^2 (fork scale times (x/xm)^3, ^4).
  if (xi.num_levels >= 4) {
    finish({"x^3 bending", "bending", {"x_mm"}, true, "", {{"x_mm", model::Basis::Power({3}, xm)}}});
    if (xi.num_levels >= 5) {
      finish({"x^4 bending", "bending", {"x_mm"}, true, "", {{"x_mm", model::Basis::Power({4}, xm)}}});
      finish({"x^3+x^4 bending", "bending", {"x_mm"}, true, "", {{"x_mm", model::Basis::Power({3, 4}, xm)}}});
    }
  }
  for (int c = 0; c < static_cast<int>(p.channel_names.size()); ++c) {
    const std::string& ch = p.channel_names[static_cast<std::size_t>(c)];
    if (ch == "station" || ch == "comp_mm" || ch == "x_mm" || ch == "theta_deg") continue;
    const ChannelInfo ci = Info(p, c);
    if (ci.num_levels < 2) continue;
    const bool derived = IsDerived(ch);
    const bool direction = derived && ch.size() > 10 && ch.substr(ch.size() - 10) == ":direction";
    if (derived && !direction && ci.num_levels < 3) continue;
    const int n_smooth = std::min(o.max_smooth_functions, ci.num_levels - 1);
    std::string lower = ch;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char k) { return std::tolower(k); });
    const double s = std::max({std::abs(ci.lo), std::abs(ci.hi), 1e-9});
    // 2. Physical library.
    if (lower.find("payload") != std::string::npos) {
      Candidate k{"payload scaling (" + ch + ")", "payload", {ch, "x_mm", "z_mm", "theta_deg"}, true, "", paper_factors};
      k.factors.emplace_back(ch, model::Basis::Power({1}, s));
      finish(k);
    }
    // Rail and z-axis errors may be wavy: several orders, up to interpolating every level.
    for (int n : {3, 6, ci.num_levels - 1}) {
      n = std::min({n, ci.num_levels - 1, model::kMaxBasisSize});
      if (n < 1) continue;
      const std::string sfx = " [" + std::to_string(n) + "]";
      if (ch == "T_mm")
        finish({"rail error along T" + sfx, "rail", {"T_mm"}, true, "", SmoothFactors(ch, ci, n)});
      if (ch == "z_mm")
        finish({"z-axis error (independent of x)" + sfx, "z_error", {"z_mm"}, true, "", SmoothFactors(ch, ci, n)});
    }
    if (ch == "t_s")
      finish({"drift over time", "drift", {"t_s"}, false,
              "the structure drifts while it warms up: run the robot through its warm-up cycle longer before "
              "calibrating, or log a temperature sensor so the drift becomes compensable",
              SmoothFactors(ch, ci, n_smooth)});
    if (!derived && (lower.find("temp") != std::string::npos || (lower.size() > 2 && lower.substr(lower.size() - 2) == "_c")))
      finish({"thermal (" + ch + ")", "thermal", {ch}, true, "", SmoothFactors(ch, ci, std::min(2, n_smooth))});
    if (direction) {
      Candidate k{"direction-dependent offset (" + ch + ")", "direction", {ch}, true,
                  "the error depends on the direction the axis last moved (backlash): approach every calibration "
                  "and working pose from the same side, or give the controller a direction input",
                  {{ch, model::Basis::Power({1}, 1.0)}}};
      finish(k);
    }
    const bool categorical = !derived && ch != "t_s" && ci.integer && ci.num_levels >= 2 &&
                             ci.num_levels <= o.max_categorical_levels && ch != "z_mm" && ch != "T_mm";
    if (categorical) {
      std::vector<double> others(ci.levels.begin() + 1, ci.levels.end());
      finish({"per-level offset (" + ch + ")", "categorical", {ch}, true, "", {{ch, model::Basis::Indicator(others)}}});
      Candidate k{"per-level scale (" + ch + ")", "categorical", {ch, "x_mm", "z_mm", "theta_deg"}, true, "", paper_factors};
      k.factors.emplace_back(ch, model::Basis::Indicator(others));
      finish(k);
    }
    // 3. Generic smooth terms: alone and times (x/xm)^2.
    if (!o.generic) continue;
    const std::string adv = ch == "t_s" ? "the error changes over time: warm the robot up longer before calibrating"
                                        : (derived ? "the error depends on the motion state: approach every pose the same way" : "");
    // (alone: not where the library already has the same term)
    if (ch != "z_mm" && ch != "T_mm" && ch != "t_s" && !direction)
      finish({"smooth(" + ch + ")", "smooth", {ch}, true, adv, SmoothFactors(ch, ci, n_smooth)});
    if (ch != "z_mm") {
      Candidate k{"smooth(" + ch + ")*(x/xm)^2", "smooth_x2", {ch, "x_mm"}, true, adv, {{"x_mm", model::Basis::Power({2}, xm)}}};
      for (auto& f : SmoothFactors(ch, ci, std::min(n_smooth, 3))) k.factors.push_back(f);
      finish(k);
    }
  }
  return out;
}

}  // namespace libfit::diag

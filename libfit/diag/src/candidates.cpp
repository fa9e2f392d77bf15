#include "libfit/diag/candidates.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

#include "libfit/fit/identify.hpp"
#include "libfit/io/channel_levels.hpp"
#include "libfit/model/lag.hpp"

namespace libfit::diag {
namespace {

using Factors = std::vector<std::pair<std::string, model::Basis>>;
using fit::kDirectionTolDeg;  // directions this close are one; equal spacing is checked to it

bool IsDerived(const std::string& ch) { return ch.find(':') != std::string::npos; }
bool EndsWith(const std::string& s, const std::string& t) {
  return s.size() >= t.size() && s.compare(s.size() - t.size(), t.size(), t) == 0;
}

struct ChannelInfo {
  double lo = 0.0, hi = 0.0;
  double median = 0.0;         // over the groups
  std::vector<double> levels;  // distinct values
  int num_levels = 0;
  bool integer = true;
  std::vector<double> estimable;  // integer channels: levels seen in two sweeps or more
};

ChannelInfo Info(const fit::FitProblem& p, int c) {
  ChannelInfo ci;
  const bool theta = p.channel_names[static_cast<std::size_t>(c)] == "theta_deg";
  std::vector<double> v;
  for (int g = 0; g < p.num_groups(); ++g) {
    double x = p.channel(g, c);
    if (!std::isfinite(x)) continue;
    if (theta) x = model::WrapDeg(x);
    v.push_back(x);
  }
  if (v.empty()) return ci;
  std::sort(v.begin(), v.end());
  ci.lo = v.front();
  ci.hi = v.back();
  ci.median = v[v.size() / 2];
  for (double x : v)
    if (!io::IsIntegerValue(x)) ci.integer = false;
  const double tol = theta ? kDirectionTolDeg : std::max(1e-6 * (ci.hi - ci.lo), 1e-9);
  for (double x : v) {
    if (ci.integer) x = std::round(x);  // levels of a categorical channel are exact integers
    if (ci.levels.empty() || x - ci.levels.back() > tol) ci.levels.push_back(x);
  }
  ci.num_levels = static_cast<int>(ci.levels.size());
  if (ci.integer) {
    // Levels a hold-out fold can estimate: seen in two sweeps at least (a
    // state seen once, such as the direction before the first move, is left
    // to the reference level).
    std::vector<std::set<int>> sweeps(ci.levels.size());
    for (int g = 0; g < p.num_groups(); ++g) {
      const double x = p.channel(g, c);
      if (!std::isfinite(x)) continue;
      const auto it = std::lower_bound(ci.levels.begin(), ci.levels.end(), std::round(x) - 0.5);
      if (it != ci.levels.end()) sweeps[static_cast<std::size_t>(it - ci.levels.begin())].insert(p.groups[static_cast<std::size_t>(g)].sweep);
    }
    for (std::size_t k = 0; k < ci.levels.size(); ++k)
      if (sweeps[k].size() >= 2) ci.estimable.push_back(ci.levels[k]);
  }
  return ci;
}

// c q(c): polynomials of degree 1..n without a constant (q Chebyshev over the range).
Factors Poly(const std::string& ch, const ChannelInfo& ci, int n) {
  const double s = std::max({std::abs(ci.lo), std::abs(ci.hi), 1e-9});
  Factors f = {{ch, model::Basis::Power({1}, s)}};
  if (n >= 2) f.emplace_back(ch, model::Basis::Chebyshev(n, ci.lo, ci.hi));
  return f;
}

// One function of a channel (a candidate's channel part) with its label.
// Highest harmonic of theta a candidate has: a sag's dependence on the
// direction is smooth, and higher ones fit what the directions alias
// (8 directions' cos 4 took blind theta_wobble 7300 from 0.045 to 0.44 mm).
constexpr int kMaxThetaHarmonic = 3;
// A harmonic joins a completion candidate when at least this fraction of its
// norm over the directions lies outside the base's theta functions and the
// harmonics kept before it (below it the coefficient is ill-conditioned).
constexpr double kMinCompletionFraction = 0.1;

struct Fn {
  std::string label;  // e.g. "f3(T_mm)"
  Factors factors;
  int size = 1;
  // theta: a harmonic no base model holds (the Nyquist one), so offered
  // with the sag's x^2 shapes too. Any other harmonic times x^2 is partly
  // in the base block's span, which leaves every hold-out fold singular.
  bool beyond_base = false;
  // A sensor's function (Anchored): the first factor is Chebyshev T_0..T_n
  // and T_0's coefficient = sum_k anchor[k-1] c_k, so that f(c_ref) = 0.
  std::vector<double> anchor = {};
};

// A sensor's function of degree n, zero at c_ref (its median over the log):
// T_1..T_n of Chebyshev over [lo, hi] with T_0 linked (Candidate::links).
// Not c q(c), zero at c = 0: the constant is the stations' offset either way,
// but a function of a temperature forced through 0 at 0 C is extrapolated
// over 20 K and exports a large offset (independent thermal 8600: f3(temp_C)
// gave dz -44.5 mm at 21 C; the runtime's 50 mm cap then left 5.6 mm).
Fn Anchored(const std::string& ch, const ChannelInfo& ci, int n) {
  Fn f{"f" + std::to_string(n) + "(" + ch + ")", {{ch, model::Basis::Chebyshev(n + 1, ci.lo, ci.hi)}}, n};
  std::vector<double> t(static_cast<std::size_t>(n + 1));
  f.factors.front().second.Evaluate(ci.median, t.data(), nullptr);
  for (int k = 1; k <= n; ++k) f.anchor.push_back(-t[static_cast<std::size_t>(k)] / t[0]);
  return f;
}

// The links that make a candidate built on fn (fn's factor first, then
// factors of total size m) zero where fn's function is.
void AddAnchorLinks(const Fn& fn, Candidate* c) {
  if (fn.anchor.empty()) return;
  int m = 1;
  for (std::size_t i = 1; i < c->factors.size(); ++i) m *= c->factors[i].second.size();
  for (int j = 0; j < m; ++j)
    for (std::size_t k = 1; k <= fn.anchor.size(); ++k)
      c->links.push_back({0, j, static_cast<int>(k) * m + j, fn.anchor[k - 1]});
}

// The measured theta directions, one per direction (a direction at +-180 seen
// on both sides of the wrap is one), and the Nyquist harmonic N/2 when there
// are N >= 6 (even, N/2 <= kMaxThetaHarmonic) equally spaced ones, else 0.
struct Directions {
  std::vector<double> deg;  // wrapped, sorted
  int nyquist = 0;
};

Directions MeasuredDirections(const ChannelInfo& ti) {
  Directions d;
  d.deg = ti.levels;
  if (d.deg.size() >= 2 && d.deg.front() + 360.0 - d.deg.back() <= kDirectionTolDeg) d.deg.pop_back();
  const int nd = static_cast<int>(d.deg.size());
  bool equal = nd >= 6 && nd % 2 == 0 && nd / 2 <= kMaxThetaHarmonic;
  for (int k = 0; equal && k < nd; ++k) {
    const double gap = k + 1 < nd ? d.deg[static_cast<std::size_t>(k) + 1] - d.deg[static_cast<std::size_t>(k)]
                                  : d.deg.front() + 360.0 - d.deg.back();
    equal = std::abs(gap - 360.0 / nd) <= kDirectionTolDeg;
  }
  if (equal) d.nyquist = nd / 2;
  return d;
}

}  // namespace

bool CandidateOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (max_smooth_functions < 1 || max_smooth_functions > 8) return fail("max_smooth_functions must be in 1..8");
  if (max_wave_functions < 1 || max_wave_functions > 16) return fail("max_wave_functions must be in 1..16");
  if (max_categorical_levels < 2) return fail("max_categorical_levels must be >= 2");
  return true;
}

bool ChannelKnownAtRunTime(const std::string& ch, const CandidateOptions& o) {
  std::string base;
  if (model::ParseLagChannel(ch, &base, nullptr)) return ChannelKnownAtRunTime(base, o);  // the runtime runs the filter
  if (ch == "t_s" || ch == "station" || ch == "comp_mm") return false;
  if (std::find(o.unknown_channels.begin(), o.unknown_channels.end(), ch) != o.unknown_channels.end()) return false;
  if (IsDerived(ch)) return o.motion_inputs;
  return true;
}

bool SessionOnly(const std::string& channel) { return channel == "t_s" || channel == "station"; }

std::string LateralBlockName(const Candidate& c, const Candidate::Lateral& l) {
  return c.name + (l.axis == model::kAxisX ? "[x]" : "[y]");
}

model::Model WithCandidate(const model::Model& spec, const Candidate& c) {
  model::Model m = spec;
  model::Block b;
  b.name = c.name;
  b.compensable = c.compensable;
  for (const auto& [var, basis] : c.factors) b.factors.push_back({m.AddVariable(var), basis});
  if (c.scales_base) {
    if (m.blocks().empty()) throw std::invalid_argument("candidate '" + c.name + "': no block to scale");
    const model::Block& base = m.blocks().front();
    if (b.factors.size() != 1 || base.factors.size() + 1 > static_cast<std::size_t>(model::kMaxFactors))
      throw std::invalid_argument("candidate '" + c.name + "': the scaled block has too many factors");
    b.factors.insert(b.factors.end(), base.factors.begin(), base.factors.end());
    b.scales = 0;
  }
  auto links_of = [&](int cb, int main_index) {
    std::vector<model::Link> out;
    for (const auto& l : c.links)
      if (l.block == cb) out.push_back({l.coefficient, main_index, l.source, l.weight});
    return out;
  };
  b.links = links_of(0, -1);
  const int main_index = m.AddBlock(b);
  for (std::size_t i = 0; i < c.lateral.size(); ++i) {
    const auto& l = c.lateral[i];
    model::Block h;
    h.name = LateralBlockName(c, l);
    h.compensable = false;
    h.axis = l.axis;
    for (const auto& [var, basis] : l.factors) h.factors.push_back({m.AddVariable(var), basis});
    h.links = links_of(static_cast<int>(i) + 1, main_index);
    m.AddBlock(h);
  }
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
    c.order = vars.size() > 1 || c.scales_base ? 2 : 1;  // a main effect is a function of one variable
    c.compensable = true;
    for (const auto& ch : c.channels) c.compensable = c.compensable && ChannelKnownAtRunTime(ch, o);
    for (const auto& q : out)
      if (q.name == c.name) return;
    out.push_back(std::move(c));
  };
  auto finish_fn = [&](Candidate c, const Fn& fn) {  // c's factors start with fn's
    AddAnchorLinks(fn, &c);
    finish(std::move(c));
  };
  const int ix = p.FindChannel("x_mm"), ith = p.FindChannel("theta_deg");
  const ChannelInfo xi = Info(p, ix), ti = Info(p, ith), zinfo = Info(p, p.FindChannel("z_mm"));
  const double zm = p.z_max_mm > 0 ? p.z_max_mm : 1.0;
  const int nth = ti.num_levels;

  // The arm slide's own error motions: x powers beyond the paper's x^2.
  if (xi.num_levels >= 3) {
    std::vector<std::vector<int>> pows = {{1}, {3}, {1, 3}};
    if (xi.num_levels >= 4) pows.push_back({3, 4});
    if (xi.num_levels >= 5) pows.push_back({1, 3, 4});
    for (const auto& pw : pows) {
      std::string n = "(x/xm)^{";
      for (std::size_t i = 0; i < pw.size(); ++i) {
        if (i) n += ',';
        n += std::to_string(pw[i]);  // not "," + ...: GCC 12 -Wrestrict false positive
      }
      finish({n + "}", "bending", {"x_mm"}, true, "", {{"x_mm", model::Basis::Power(pw, xm)}}});
    }
  }

  for (int c = 0; c < static_cast<int>(p.channel_names.size()); ++c) {
    const std::string& ch = p.channel_names[static_cast<std::size_t>(c)];
    if (ch == "station" || ch == "comp_mm" || ch == "x_mm") continue;
    const ChannelInfo ci = Info(p, c);
    if (ci.num_levels < 2) continue;
    const bool derived = IsDerived(ch);
    const bool direction = derived && EndsWith(ch, ":direction");
    if (derived && !direction && ci.num_levels < 3) continue;
    const bool lag = model::ParseLagChannel(ch, nullptr, nullptr);
    const bool theta = ch == "theta_deg", axis = ch == "z_mm" || ch == "T_mm" || theta;
    const bool time = ch == "t_s";
    // A direction channel is categorical too: -1, +1 and 0 (no move yet) are three states.
    const bool categorical = (direction || (!derived && !axis && !time)) && ci.integer &&
                             ci.num_levels <= o.max_categorical_levels;
    if (categorical && ci.estimable.size() < 2) continue;
    // The channel's functions.
    std::vector<Fn> fns;
    if (theta) {
      for (int h = 1; 2 * h <= nth - 1 && h <= kMaxThetaHarmonic; ++h)
        fns.push_back({"h" + std::to_string(h) + "(theta)", {{ch, model::Basis::FourierAc(h)}}, 2 * h});
      // Six (an even number N >= 6, N/2 <= kMaxThetaHarmonic) equally spaced directions: harmonic N/2 is seen at them as
      // cos N/2 (theta - theta_1), alternating in sign (its sine vanishes at
      // every one), but a fold that leaves a direction out cannot choose it,
      // so the base model lacks it (fit::DirectionSpecs). Offered with the
      // sag's own shapes below; one function, so no null direction between.
      const Directions d = MeasuredDirections(ti);
      if (d.nyquist > 0)
        fns.push_back({"cos" + std::to_string(d.nyquist) + "(theta)", {{ch, model::Basis::Cosine(d.nyquist, d.deg.front())}}, 1, true});
    } else if (categorical) {
      std::vector<double> others(ci.estimable.begin() + 1, ci.estimable.end());
      const std::string label = direction ? "dir(" + ch.substr(0, ch.size() - 10) + ")" : "levels(" + ch + ")";
      fns.push_back({label, {{ch, model::Basis::Indicator(others)}}, ci.num_levels - 1});
    } else {
      const int cap = lag ? 1  // a lagged sensor: linear (its tau is the extra freedom)
                          : std::min(ci.num_levels - 1, (ch == "z_mm" || ch == "T_mm") ? o.max_wave_functions : o.max_smooth_functions);
      std::set<int> degrees;
      for (int n : {1, 2, 3, 4, 6, 8, 12, 16})
        if (n <= cap) degrees.insert(n);
      // A sensor (an extra channel or its lag) is zero at its median; an
      // axis, time and a motion state at 0 (home, the start, at rest).
      const bool sensor = !axis && !time && (!derived || lag);
      for (int n : degrees)
        fns.push_back(sensor ? Anchored(ch, ci, n) : Fn{"f" + std::to_string(n) + "(" + ch + ")", Poly(ch, ci, n), n});
    }
    const std::string kind1 = theta ? "runout" : time ? "drift" : direction ? "direction" : axis ? "axis" : lag ? "lag" : "offset";
    std::string adv;
    if (time)
      adv = "the structure drifts over time (warm-up): run the robot through its warm-up cycle longer before "
            "calibrating, or log a temperature sensor the controller also reads";
    else if (direction)
      adv = "the error depends on the direction the axis last moved (backlash): approach every calibration and "
            "working pose from the same side, or give the controller a direction input";
    else if (derived && !lag)
      adv = "the error depends on the motion state: approach every pose the same way";
    for (const Fn& fn : fns) {
      // 1: the function alone.
      finish_fn({fn.label, kind1, {ch}, true, adv, fn.factors}, fn);
      // (x/xm)^k: bending that varies with the channel. The paper block spans
      // theta and z up to z^2 times (x/xm)^2: those are not offered.
      for (int k : {1, 2, 3}) {
        if (xi.num_levels < 2) break;
        if (k == 2 && theta && !fn.beyond_base) continue;
        Factors f = fn.factors;
        std::string label = fn.label;
        if (k == 2 && ch == "z_mm") {
          if (fn.size < 3) continue;
          const double zs = std::max({std::abs(ci.lo), std::abs(ci.hi), 1e-9});
          std::vector<int> pw;
          for (int d = 3; d <= fn.size; ++d) pw.push_back(d);
          f = {{ch, model::Basis::Power(pw, zs)}};
          label = "z^{3.." + std::to_string(fn.size) + "}";
        }
        f.emplace_back("x_mm", model::Basis::Power({k}, xm));
        finish_fn({label + "*(x/xm)^" + std::to_string(k), "interaction", {ch, "x_mm"}, true, adv, f}, fn);
      }
      // Growth along the column: the channel times z (a temperature, a load
      // on the z carriage), alone and with the fork's x^2.
      const ChannelInfo& zi = zinfo;
      if (ch != "z_mm" && (!theta || fn.beyond_base) && zi.num_levels >= 2) {
        Factors f = fn.factors;
        f.emplace_back("z_mm", model::Basis::Power({0, 1}, zm));
        finish_fn({fn.label + "*(1,z/zm)", "interaction", {ch, "z_mm"}, true, adv, f}, fn);
        if (xi.num_levels >= 2 && f.size() < static_cast<std::size_t>(model::kMaxFactors)) {
          Factors g = fn.factors;
          g.emplace_back("x_mm", model::Basis::Power({2}, xm));
          g.emplace_back("z_mm", model::Basis::Power({1}, zm));
          if (g.size() <= static_cast<std::size_t>(model::kMaxFactors))
            finish_fn({fn.label + "*(x/xm)^2*(z/zm)", "interaction", {ch, "x_mm", "z_mm"}, true, adv, g}, fn);
        }
      }
      // Lever arms: tilts of the axis or the channel's state times u, v, rho.
      if (!theta && nth >= 3 && xi.num_levels >= 2 && fn.size * 6 <= 48) {
        Factors f = fn.factors;
        f.emplace_back("x_mm", model::Basis::Power({0, 1}, xm));
        f.emplace_back("theta_deg", model::Basis::Fourier(1));
        if (f.size() <= static_cast<std::size_t>(model::kMaxFactors))
          finish_fn({fn.label + "*lever", axis ? "tilt" : "interaction", {ch, "x_mm", "theta_deg"}, true, adv, f}, fn);
        // The rail's roll and pitch about a pivot below the carriage also
        // move the reflector by tilt(T) times its height (1, z/zm), in X and Y.
        if (ch == "T_mm" && zinfo.num_levels >= 2 && f.size() <= static_cast<std::size_t>(model::kMaxFactors)) {
          Candidate t{fn.label + "*lever3d", "tilt", {ch, "x_mm", "theta_deg", "z_mm"}, true, adv, f};
          for (int a : {model::kAxisX, model::kAxisY}) {
            Factors h = fn.factors;
            h.emplace_back("z_mm", model::Basis::Power({0, 1}, zm));
            t.lateral.push_back({a, h});
          }
          finish(t);
        }
        // The rigid tilt (see candidates.hpp): per function t of T, the
        // coefficients of (x/xm) cos, (x/xm) sin are A = eb xm, B = -ea xm;
        // those of cos, sin are (r0 A + e B)/xm, (r0 B - e A)/xm; the
        // lateral z/zm terms are zm A/xm in X and zm B/xm in Y; the sag's
        // constant s(T) is free (the pivot off the theta axis, and the
        // linear term the stations' rotation leaves when it takes the tilt's
        // mean), its x/xm term zero.
        if (ch == "T_mm" && zinfo.num_levels >= 2 && std::isfinite(o.r0_mm) && std::isfinite(o.e_mm)) {
          Factors g = fn.factors;
          g.emplace_back("x_mm", model::Basis::Power({0, 1}, xm));
          g.emplace_back("theta_deg", model::Basis::Fourier(1));
          Candidate t{fn.label + "*tilt", "tilt", {ch, "x_mm", "theta_deg", "z_mm"}, true, adv, g};
          for (int a : {model::kAxisX, model::kAxisY}) {
            Factors h = fn.factors;
            h.emplace_back("z_mm", model::Basis::Power({0, 1}, zm));
            t.lateral.push_back({a, h});
          }
          const double r = o.r0_mm / xm, e = o.e_mm / xm;
          for (int k = 0; k < fn.size; ++k) {
            // (x/xm)^{0,1} (x) (1, cos, sin)
            const int cos0 = 6 * k + 1, sin0 = 6 * k + 2, one1 = 6 * k + 3, cos1 = 6 * k + 4, sin1 = 6 * k + 5;
            t.links.push_back({0, cos0, cos1, r});
            t.links.push_back({0, cos0, sin1, e});
            t.links.push_back({0, sin0, sin1, r});
            t.links.push_back({0, sin0, cos1, -e});
            t.links.push_back({0, one1, cos1, 0.0});           // held at zero
            t.links.push_back({1, 2 * k + 1, cos1, zm / xm});  // X: (1, z/zm)
            t.links.push_back({2, 2 * k + 1, sin1, zm / xm});  // Y
          }
          finish(t);
        }
      }
    }
    // The sag scaled by the channel (payload, arm, temperature of the arm).
    if (!axis && !time && !derived && !direction) {
      Candidate k;
      k.kind = "scale";
      k.channels = {ch, "x_mm", "z_mm", "theta_deg"};
      k.scales_base = true;
      if (categorical) {
        std::vector<double> others(ci.estimable.begin() + 1, ci.estimable.end());
        k.name = "sag*levels(" + ch + ")";
        k.factors = {{ch, model::Basis::Indicator(others)}};
      } else {
        const double s = std::max({std::abs(ci.lo), std::abs(ci.hi), 1e-9});
        k.name = "sag*f1(" + ch + ")";
        k.factors = {{ch, model::Basis::Power({1}, s)}};
      }
      finish(k);
    }
  }
  return out;
}

std::vector<Candidate> CompletionCandidates(const fit::FitProblem& p, const model::Model& base, const CandidateOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw std::invalid_argument("CandidateOptions: " + why);
  std::vector<Candidate> out;
  const int ith = p.FindChannel("theta_deg");
  if (ith < 0 || base.blocks().empty()) return out;
  const model::Block& b0 = base.blocks().front();
  const model::Basis* tb = nullptr;
  model::Factor xf{-1, {}}, zf{-1, {}};
  for (const auto& f : b0.factors) {
    const std::string& v = base.variables()[static_cast<std::size_t>(f.variable)];
    if (v == "theta_deg") tb = &f.basis;
    else if (v == "x_mm") xf = f;
    else if (v == "z_mm") zf = f;
  }
  if (tb == nullptr || xf.variable < 0) return out;
  const Directions d = MeasuredDirections(Info(p, ith));
  const int nd = static_cast<int>(d.deg.size());
  if (nd < 5) return out;  // 4 directions: the paper's block interpolates them
  // The base's theta functions at the directions, orthonormalised.
  Eigen::MatrixXd B(nd, tb->size());
  std::vector<double> row(static_cast<std::size_t>(tb->size()));
  for (int k = 0; k < nd; ++k) {
    tb->Evaluate(d.deg[static_cast<std::size_t>(k)], row.data(), nullptr);
    for (int j = 0; j < tb->size(); ++j) B(k, j) = row[static_cast<std::size_t>(j)];
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(B);
  qr.setThreshold(1e-9);
  Eigen::MatrixXd Q = Eigen::MatrixXd(qr.householderQ()).leftCols(qr.rank());
  // Harmonics in order (low first: a sag's dependence on the direction is
  // smooth), each kept when enough of it lies outside what is kept already.
  std::vector<std::pair<int, double>> family;
  for (int h = 1; 2 * h <= nd && h <= kMaxThetaHarmonic; ++h) {
    if (2 * h == nd && d.nyquist == h) continue;  // equally spaced: the Nyquist cosine below is all they see of it
    family.emplace_back(h, 0.0);
    family.emplace_back(h, 90.0 / h);  // sin h theta
  }
  if (d.nyquist > 0) family.emplace_back(d.nyquist, d.deg.front());
  std::vector<std::pair<int, double>> kept;
  std::string label;
  for (const auto& [h, phase] : family) {
    if (Q.cols() >= nd) break;
    const model::Basis one = model::Basis::Cosine(h, phase);
    Eigen::VectorXd f(nd);
    for (int k = 0; k < nd; ++k) one.Evaluate(d.deg[static_cast<std::size_t>(k)], &f[k], nullptr);
    if (f.norm() < 1e-9 * std::sqrt(static_cast<double>(nd))) continue;  // vanishes at every direction
    const Eigen::VectorXd r = f - Q * (Q.transpose() * f);
    if (r.norm() < kMinCompletionFraction * f.norm()) continue;
    Q.conservativeResize(Eigen::NoChange, Q.cols() + 1);
    Q.col(Q.cols() - 1) = r / r.norm();
    kept.emplace_back(h, phase);
    char t[48];
    std::snprintf(t, sizeof t, phase == 0.0 ? "%d" : "%d@%g", h, phase);
    label += (label.empty() ? "" : ",");
    label += t;
  }
  if (kept.empty()) return out;
  const model::Basis hb = model::Basis::Harmonics(kept);
  const std::string fn = "cos{" + label + "}(theta)";
  const double zm = p.z_max_mm > 0 ? p.z_max_mm : 1.0;
  const std::string xs = xf.basis.kind() == model::BasisKind::kPower && xf.basis.size() == 1
                             ? "(x/xm)^" + std::to_string(static_cast<int>(xf.basis.params().front()))
                             : std::string("x-shape");
  auto add = [&](const std::string& shape, std::vector<std::pair<std::string, model::Basis>> factors) {
    Candidate c;
    c.name = fn + "*" + shape;
    c.kind = "harmonics";
    c.channels = {"theta_deg", "x_mm"};
    if (factors.size() > 1) c.channels.push_back("z_mm");
    c.factors = {{"theta_deg", hb}};
    for (auto& f : factors) c.factors.push_back(std::move(f));
    c.order = 2;
    c.compensable = ChannelKnownAtRunTime("theta_deg", o);
    out.push_back(std::move(c));
  };
  // The Nyquist cosine alone times x^2 is BuildCandidates' cos3(theta)*(x/xm)^2.
  const bool nyquist_only = kept.size() == 1 && d.nyquist > 0 && kept.front().first == d.nyquist;
  if (!nyquist_only) add(xs, {{"x_mm", xf.basis}});
  add(xs + "*(1,z/zm)", {{"x_mm", xf.basis}, {"z_mm", model::Basis::Power({0, 1}, zm)}});
  if (zf.variable >= 0 && zf.basis.size() > 2) add(xs + "*sag(z)", {{"x_mm", xf.basis}, {"z_mm", zf.basis}});
  return out;
}

}  // namespace libfit::diag

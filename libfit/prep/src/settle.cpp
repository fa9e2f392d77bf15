#include "libfit/prep/settle.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace libfit::prep {

using io::Log;
bool SettleOptions::IsValid(std::string* error) const {
  auto bad = [error](const char* m) {
    if (error) *error = m;
    return false;
  };
  auto pos = [](double v) { return v > 0 && std::isfinite(v); };
  if (!(default_s >= 0) || !std::isfinite(default_s)) return bad("SettleOptions::default_s must be finite and >= 0");
  if (!(min_s >= 0) || !std::isfinite(min_s)) return bad("SettleOptions::min_s must be finite and >= 0");
  if (!pos(tolerance)) return bad("SettleOptions::tolerance must be finite and > 0");
  if (!pos(bin_s)) return bad("SettleOptions::bin_s must be finite and > 0");
  if (!(late_fraction > 0 && late_fraction < 1)) return bad("SettleOptions::late_fraction must be in (0, 1)");
  if (!(hold_s >= 0) || !std::isfinite(hold_s)) return bad("SettleOptions::hold_s must be finite and >= 0");
  if (min_dwells < 1) return bad("SettleOptions::min_dwells must be >= 1");
  return true;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Median of chi-square with 3 degrees of freedom: median d^2 = 2.366 sigma^2
// for noise alone (a ringing amplitude A adds about A^2 / 2, its mean square).
constexpr double kChi2Median3 = 2.365974;

double Median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const auto m = static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[static_cast<std::size_t>(m)];
}

struct Bin {
  double tau_s, ms, se;  // centre, pooled mean square (mm^2), its standard error
  std::size_t dwells;
};

// F + B exp(-2 alpha tau) by weighted least squares (weights n / ms^2:
// relative errors, the curve spans decades), alpha on a log grid.
struct Decay {
  double F = 0, B = 0, alpha = 0;
};

Decay FitDecay(const std::vector<Bin>& bins) {
  Decay best;
  double best_sse = std::numeric_limits<double>::infinity();
  constexpr int kGrid = 400;
  const double a_lo = 0.02, a_hi = 50.0;  // 1/s
  for (int g = 0; g < kGrid; ++g) {
    const double alpha = a_lo * std::pow(a_hi / a_lo, g / (kGrid - 1.0));
    double sw = 0, sx = 0, sxx = 0, sy = 0, sxy = 0;
    for (const Bin& b : bins) {
      const double w = static_cast<double>(b.dwells) / (b.ms * b.ms), x = std::exp(-2 * alpha * b.tau_s);
      sw += w, sx += w * x, sxx += w * x * x, sy += w * b.ms, sxy += w * x * b.ms;
    }
    const double det = sw * sxx - sx * sx;
    double F = det > 0 ? (sy * sxx - sx * sxy) / det : sy / sw;
    double B = det > 0 ? (sw * sxy - sx * sy) / det : 0.0;
    if (B < 0) B = 0, F = sy / sw;
    if (F < 0) F = 0, B = sxy / sxx;
    double sse = 0;
    for (const Bin& b : bins) {
      const double r = b.ms - F - B * std::exp(-2 * alpha * b.tau_s);
      sse += static_cast<double>(b.dwells) / (b.ms * b.ms) * r * r;
    }
    if (sse < best_sse) best_sse = sse, best = {F, B, alpha};
  }
  return best;
}

}  // namespace

SettleEstimate EstimateSettle(const Log& log, const std::vector<char>& moving, const std::vector<char>& usable,
                              double period_s, const SettleOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  const std::size_t n = log.size();
  if (moving.size() != n || usable.size() != n) throw std::invalid_argument("EstimateSettle: flags do not match the log");
  SettleEstimate e;
  e.window_s = e.default_s = o.default_s;
  e.needed_s = kNaN;
  e.basis = "too-few-dwells";
  const double bin = std::max(o.bin_s, 2.0 * period_s);
  auto station = [&](std::size_t i) { return log.station.empty() ? 0 : log.station[i]; };
  const double* X[3] = {log.X_mm.data(), log.Y_mm.data(), log.Z_mm.data()};
  if (log.X_mm.size() != n || log.Y_mm.size() != n || log.Z_mm.size() != n) return e;

  std::vector<double> durations;
  std::vector<std::vector<double>> pooled;   // per bin: each dwell's median d^2
  std::vector<std::vector<double>> rows_d2;  // per bin of the current dwell
  std::vector<std::size_t> late;
  for (std::size_t i = 1; i < n; ++i) {
    if (!(moving[i - 1] && !moving[i])) continue;
    const double t_stop = log.t_s[i - 1];
    std::size_t j = i;
    while (j < n && !moving[j] && station(j) == station(i)) ++j;
    const bool to_motion = j < n && moving[j];
    const double L = log.t_s[j - 1] - t_stop;
    const std::size_t begin = i, end = j;
    i = j - 1;
    if (L < 2 * bin) continue;  // not a stop: the velocity flickering about its threshold
    if (to_motion) durations.push_back(L);
    // Late reference: mean of the last late_fraction, outliers (> 5 robust sigma) out.
    late.clear();
    for (std::size_t r = begin; r < end; ++r)
      if (usable[r] && log.t_s[r] - t_stop >= (1.0 - o.late_fraction) * L) late.push_back(r);
    if (late.size() < 3) continue;
    double mean[3];
    std::vector<char> kept(late.size(), 1);
    for (int a = 0; a < 3; ++a) {
      std::vector<double> v;
      for (std::size_t r : late) v.push_back(X[a][r]);
      const double med = Median(v);
      for (double& x : v) x = std::abs(x - med);
      const double s = std::max(1.4826 * Median(v), 1e-4);
      for (std::size_t k = 0; k < late.size(); ++k)
        if (std::abs(X[a][late[k]] - med) > 5 * s) kept[k] = 0;
    }
    std::size_t nl = 0;
    double sum[3] = {0, 0, 0};
    for (std::size_t k = 0; k < late.size(); ++k)
      if (kept[k]) {
        ++nl;
        for (int a = 0; a < 3; ++a) sum[a] += X[a][late[k]];
      }
    if (nl < 3) continue;
    for (int a = 0; a < 3; ++a) mean[a] = sum[a] / static_cast<double>(nl);
    // E d^2 = 3 sigma^2 (1 - 1/nl) for a row in the reference, (1 + 1/nl) for any other.
    const double in_ref = 1.0 - 1.0 / static_cast<double>(nl), out_ref = 1.0 + 1.0 / static_cast<double>(nl);
    const auto nb = static_cast<std::size_t>(L / bin) + 1;
    rows_d2.assign(nb, {});
    std::size_t k = 0;
    for (std::size_t r = begin; r < end; ++r) {
      while (k < late.size() && late[k] < r) ++k;
      if (!usable[r]) continue;
      const bool ref = k < late.size() && late[k] == r && kept[k];
      double d2 = 0;
      for (int a = 0; a < 3; ++a) d2 += (X[a][r] - mean[a]) * (X[a][r] - mean[a]);
      const auto b = std::min(nb - 1, static_cast<std::size_t>((log.t_s[r] - t_stop) / bin));
      rows_d2[b].push_back(d2 / (ref ? in_ref : out_ref));
    }
    if (pooled.size() < nb) pooled.resize(nb);
    for (std::size_t b = 0; b < nb; ++b)
      if (!rows_d2[b].empty()) pooled[b].push_back(Median(rows_d2[b]));
    ++e.dwells;
  }
  e.dwell_median_s = durations.empty() ? kNaN : Median(durations);

  // Pooled bins: 10 % trimmed mean over dwells (gross outliers, glitches).
  const std::size_t need = std::max<std::size_t>(3, static_cast<std::size_t>(o.min_dwells) / 2);
  std::vector<Bin> bins;
  for (std::size_t b = 0; b < pooled.size(); ++b) {
    std::vector<double>& v = pooled[b];
    if (v.size() < need) continue;
    std::sort(v.begin(), v.end());
    const std::size_t cut = v.size() / 20;
    double s = 0, ss = 0;
    const std::size_t m = v.size() - 2 * cut;
    for (std::size_t k = cut; k < v.size() - cut; ++k) s += v[k];
    const double mean = s / static_cast<double>(m);
    for (std::size_t k = cut; k < v.size() - cut; ++k) ss += (v[k] - mean) * (v[k] - mean);
    const double se = m > 1 ? std::sqrt(ss / static_cast<double>(m - 1) / static_cast<double>(m)) : mean;
    if (!(mean > 0)) continue;
    bins.push_back({(static_cast<double>(b) + 0.5) * bin, mean, se, v.size()});
    e.curve.push_back({bins.back().tau_s, std::sqrt(mean), v.size()});
  }
  if (e.dwells < static_cast<std::size_t>(o.min_dwells) || bins.size() < 3) return e;

  const Decay d = FitDecay(bins);
  constexpr double kFloor = kChi2Median3 * 1e-4 * 1e-4;  // 0.1 um per axis: below any tracker
  const double F = std::max(d.F, kFloor);
  const double sigma2 = F / kChi2Median3;
  const double tol2 = o.tolerance * o.tolerance * sigma2;
  e.noise_mm = std::sqrt(sigma2);
  e.ringing_at_stop_mm = std::sqrt(d.B);
  e.decay_per_s = d.alpha;
  e.needed_s = d.B > tol2 ? std::log(d.B / tol2) / (2.0 * d.alpha) : 0.0;
  e.extrapolated = e.needed_s > bins.back().tau_s + 0.5 * bin;
  // Proven shorter: every bin from needed_s on, up to default_s, within tolerance at 2 SE.
  bool proven = e.needed_s < o.default_s, any = false;
  for (const Bin& b : bins) {
    if (b.tau_s + 0.5 * bin <= e.needed_s || b.tau_s - 0.5 * bin >= o.default_s) continue;
    any = true;
    if (b.ms - F + 2.0 * b.se > tol2) proven = false;
  }
  proven = proven && any;
  if (std::isfinite(e.dwell_median_s) && e.needed_s + o.hold_s > e.dwell_median_s) {
    e.window_s = std::max(o.default_s, std::min(e.needed_s, e.dwell_median_s - o.hold_s));
    e.basis = "dwell-limited";
  } else if (e.needed_s > o.default_s) {
    e.window_s = e.needed_s;
    e.basis = "data";
  } else if (proven) {
    e.window_s = std::max(e.needed_s, o.min_s);
    e.basis = "data-shorter";
  } else {
    e.window_s = o.default_s;
    e.basis = "default";
  }
  e.ringing_at_window_mm = std::sqrt(d.B * std::exp(-2.0 * d.alpha * e.window_s));
  return e;
}

}  // namespace libfit::prep

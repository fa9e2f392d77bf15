#include "libfit/prep/derived.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace libfit::prep {

using io::Log;
using io::Channel;
bool DerivedOptions::IsValid(std::string* error) const {
  if (!(direction_deadband_mm >= 0) || !std::isfinite(direction_deadband_mm) || !(direction_deadband_deg >= 0) ||
      !std::isfinite(direction_deadband_deg)) {
    if (error) *error = "DerivedOptions: deadbands must be finite and >= 0";
    return false;
  }
  if (!(min_span_s >= 0) || !std::isfinite(min_span_s)) {
    if (error) *error = "DerivedOptions::min_span_s must be finite and >= 0";
    return false;
  }
  return true;
}

namespace {

// The distinct times of t (rows sharing a time form one point: their mean y,
// and they all get its value) and the outer points of each three-point
// difference: lo[k] the nearest point at least span before k, hi[k] the
// nearest at least span after (the farthest there is when none is; span 0:
// the neighbours). Built once per log, used for every axis.
class Grid {
 public:
  Grid(const std::vector<double>& t, double span) : t_(t), span_(span * (1.0 - 1e-9)) {
    const std::size_t n = t.size();
    for (std::size_t i = 1; i < n && !repeats_; ++i) repeats_ = t[i] == t[i - 1];
    if (repeats_) {
      for (std::size_t i = 0; i < n; ++i)
        if (i == 0 || t[i] != t[i - 1]) ut_.push_back(t[i]), first_.push_back(i);
      first_.push_back(n);
    }
    const std::vector<double>& pt = points();
    const std::size_t m = pt.size();
    const double s = span_;
    lo_.resize(m), hi_.resize(m);
    std::size_t lo = 0, hi = 0;
    for (std::size_t k = 0; k < m; ++k) {
      while (lo + 1 < k && pt[k] - pt[lo + 1] >= s) ++lo;
      lo_[k] = k == 0 ? 0 : std::min(lo, k - 1);
      if (hi <= k) hi = std::min(k + 1, m - 1);
      while (hi + 1 < m && pt[hi] - pt[k] < s) ++hi;
      hi_[k] = hi;
    }
  }

  // d/dt (v) and d2/dt2 (a) of y per row; either may be null.
  void Derive(const std::vector<double>& y, std::vector<double>* v, std::vector<double>* a) const {
    if (y.size() != t_.size()) throw std::invalid_argument("derived: t and y differ in length");
    const std::vector<double>& pt = points();
    const std::size_t m = pt.size();
    std::vector<double> own_y;
    if (repeats_) {
      own_y.resize(m);
      for (std::size_t k = 0; k < m; ++k) {
        double sum = 0.0;
        for (std::size_t i = first_[k]; i < first_[k + 1]; ++i) sum += y[i];
        own_y[k] = first_[k + 1] - first_[k] > 1 ? sum / static_cast<double>(first_[k + 1] - first_[k]) : sum;
      }
    }
    const std::vector<double>& py = repeats_ ? own_y : y;
    std::vector<double> pv, pa;
    if (v) Velocities(pt, py, repeats_ ? &pv : v);
    if (a) Accelerations(pt, py, repeats_ ? &pa : a);
    if (!repeats_) return;
    for (auto [out, pts] : {std::pair{v, &pv}, std::pair{a, &pa}}) {
      if (!out) continue;
      out->resize(t_.size());
      for (std::size_t k = 0; k < m; ++k)
        for (std::size_t i = first_[k]; i < first_[k + 1]; ++i) (*out)[i] = (*pts)[k];
    }
  }

 private:
  const std::vector<double>& points() const { return repeats_ ? ut_ : t_; }

  // Sides of point k that reach the span (near the log's ends one does not).
  bool LoSpans(const std::vector<double>& t, std::size_t k) const { return k > 0 && t[k] - t[lo_[k]] >= span_; }
  bool HiSpans(const std::vector<double>& t, std::size_t k) const {
    return k + 1 < t.size() && t[hi_[k]] - t[k] >= span_;
  }

  void Velocities(const std::vector<double>& t, const std::vector<double>& y, std::vector<double>* out) const {
    const std::size_t n = t.size();
    std::vector<double>& v = *out;
    v.assign(n, 0.0);
    if (n == 2) v[0] = v[1] = (y[1] - y[0]) / (t[1] - t[0]);
    if (n < 3) return;
    // Second-order three-point derivatives on a non-uniform grid: central at
    // k from a < k < b (the middle term written as a difference so a constant
    // y gives exactly 0), one-sided at k from k < a < b or b < a < k.
    auto central = [&](std::size_t a, std::size_t k, std::size_t b) {
      const double h1 = t[k] - t[a], h2 = t[b] - t[k];
      const double d1 = (y[k] - y[a]) / h1, d2 = (y[b] - y[k]) / h2;
      return (h2 * d1 + h1 * d2) / (h1 + h2);
    };
    auto forward = [&](std::size_t k, std::size_t a, std::size_t b) {
      const double h1 = t[a] - t[k], h2 = t[b] - t[a];
      const double d1 = (y[a] - y[k]) / h1, d2 = (y[b] - y[a]) / h2;
      return d1 - h1 * (d2 - d1) / (h1 + h2);
    };
    auto backward = [&](std::size_t k, std::size_t a, std::size_t b) {
      const double g2 = t[k] - t[a], g1 = t[a] - t[b];
      const double e2 = (y[k] - y[a]) / g2, e1 = (y[a] - y[b]) / g1;
      return e2 + g2 * (e2 - e1) / (g1 + g2);
    };
    for (std::size_t k = 0; k < n; ++k) {
      const bool lo = LoSpans(t, k), hi = HiSpans(t, k);
      // Where one side is short (the first and last span of the log), one-sided
      // over the long side: a short step would amplify position noise.
      if (hi && !lo && hi_[hi_[k]] > hi_[k]) v[k] = forward(k, hi_[k], hi_[hi_[k]]);
      else if (lo && !hi && lo_[lo_[k]] < lo_[k]) v[k] = backward(k, lo_[k], lo_[lo_[k]]);
      else if (k == 0) v[k] = forward(0, 1, 2);
      else if (k + 1 == n) v[k] = backward(n - 1, n - 2, n - 3);
      else v[k] = central(lo_[k], k, hi_[k]);
    }
  }

  void Accelerations(const std::vector<double>& t, const std::vector<double>& y, std::vector<double>* out) const {
    const std::size_t n = t.size();
    std::vector<double>& a = *out;
    a.assign(n, 0.0);
    if (n < 3) return;
    std::size_t first = n, last = 0;  // points whose both sides reach the span
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const std::size_t l = lo_[k], r = hi_[k];
      const double h1 = t[k] - t[l], h2 = t[r] - t[k];
      const double d1 = (y[k] - y[l]) / h1, d2 = (y[r] - y[k]) / h2;
      a[k] = 2.0 * (d2 - d1) / (h1 + h2);
      if (LoSpans(t, k) && HiSpans(t, k)) first = std::min(first, k), last = k;
    }
    if (first > last) first = 1, last = n - 2;
    // Within a span of the ends: the value of the nearest full stencil.
    for (std::size_t k = 0; k < first; ++k) a[k] = a[first];
    for (std::size_t k = last + 1; k < n; ++k) a[k] = a[last];
  }

  const std::vector<double>& t_;
  double span_;                      // k / rate is not exactly k steps of 1 / rate: a hair under
  bool repeats_ = false;
  std::vector<double> ut_;           // distinct times (when rows repeat one)
  std::vector<std::size_t> first_;   // first row of each distinct time, then t.size()
  std::vector<std::size_t> lo_, hi_;
};

}  // namespace

double DifferenceSpan(const TimeBase& time_base, const DerivedOptions& options) {
  return std::max(options.min_span_s, kSpanQuanta * time_base.jitter_s);
}

std::vector<double> Velocity(const std::vector<double>& t_s, const std::vector<double>& y, double min_span_s) {
  std::vector<double> v;
  Grid(t_s, min_span_s).Derive(y, &v, nullptr);
  return v;
}

std::vector<double> Acceleration(const std::vector<double>& t_s, const std::vector<double>& y, double min_span_s) {
  std::vector<double> a;
  Grid(t_s, min_span_s).Derive(y, nullptr, &a);
  return a;
}

std::vector<double> Direction(const std::vector<double>& y, double deadband) {
  std::vector<double> d(y.size(), 0.0);
  double dir = 0.0;
  double extreme = y.empty() ? 0.0 : y[0];  // last max (dir > 0) / min (dir < 0); start value while dir == 0
  for (std::size_t i = 0; i < y.size(); ++i) {
    const double v = y[i];
    if (dir > 0) {
      if (v > extreme) extreme = v;
      else if (v < extreme - deadband) dir = -1, extreme = v;
    } else if (dir < 0) {
      if (v < extreme) extreme = v;
      else if (v > extreme + deadband) dir = 1, extreme = v;
    } else {
      if (v > extreme + deadband) dir = 1, extreme = v;
      else if (v < extreme - deadband) dir = -1, extreme = v;
    }
    d[i] = dir;
  }
  return d;
}

std::vector<double> UnwrapDeg(const std::vector<double>& theta_deg) {
  std::vector<double> u(theta_deg.size());
  double shift = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (i > 0) {
      const double step = theta_deg[i] + shift - u[i - 1];
      shift -= 360.0 * std::round(step / 360.0);
    }
    u[i] = theta_deg[i] + shift;
  }
  return u;
}

std::vector<std::string> AxisColumns(const Log& log) {
  std::vector<std::string> cols;
  for (const char* c : {"z_mm", "theta_deg", "x_mm"})
    if (log.Find(c) != nullptr) cols.emplace_back(c);
  if (log.has_T && log.Find("T_mm") != nullptr) cols.emplace_back("T_mm");
  return cols;
}

void AddDerivedChannels(Log& log, const DerivedOptions& options) {
  std::string err;
  if (!options.IsValid(&err)) throw std::invalid_argument(err);
  auto put = [&log](const std::string& name, std::vector<double> v) {
    for (Channel& c : log.derived)
      if (c.name == name) {
        c.values = std::move(v);
        return;
      }
    log.derived.push_back(Channel{name, std::move(v)});
  };
  const Grid grid(log.t_s, DifferenceSpan(EstimateTimeBase(log.t_s), options));
  for (const std::string& col : AxisColumns(log)) {
    const bool angle = col == "theta_deg";
    const std::vector<double> unwrapped = angle ? UnwrapDeg(*log.Find(col)) : std::vector<double>{};
    const std::vector<double>& y = angle ? unwrapped : *log.Find(col);
    std::vector<double> v, a;
    grid.Derive(y, &v, &a);
    put(col + ":velocity", std::move(v));
    put(col + ":acceleration", std::move(a));
    put(col + ":direction", Direction(y, angle ? options.direction_deadband_deg : options.direction_deadband_mm));
  }
}

}  // namespace libfit::prep

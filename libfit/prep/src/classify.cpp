#include "libfit/prep/classify.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include "libfit/io/error.hpp"

namespace libfit::prep {

using io::Log;
using io::SampleClass;
using io::InputError;
using io::FormatLocation;
bool ClassifyOptions::IsValid(std::string* error) const {
  auto bad = [error](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(velocity_threshold_mm_s > 0) || !std::isfinite(velocity_threshold_mm_s))
    return bad("ClassifyOptions::velocity_threshold_mm_s must be finite and > 0");
  if (!(velocity_threshold_deg_s > 0) || !std::isfinite(velocity_threshold_deg_s))
    return bad("ClassifyOptions::velocity_threshold_deg_s must be finite and > 0");
  if (!(settle_s >= 0) || !std::isfinite(settle_s)) return bad("ClassifyOptions::settle_s must be finite and >= 0");
  if (relock_samples < 0) return bad("ClassifyOptions::relock_samples must be >= 0");
  if (!(relock_s >= 0) || !std::isfinite(relock_s)) return bad("ClassifyOptions::relock_s must be finite and >= 0");
  if (!(gap_factor > 1) || !std::isfinite(gap_factor)) return bad("ClassifyOptions::gap_factor must be finite and > 1");
  if (!settle.IsValid(error) || !derived.IsValid(error)) return false;
  return true;
}

std::size_t ClassifySummary::count(SampleClass c) const noexcept {
  switch (c) {
    case SampleClass::kSettled: return settled;
    case SampleClass::kNoMeasurement: return no_measurement;
    case SampleClass::kDynamic: return dynamic;
    case SampleClass::kRelock: return relock;
  }
  return 0;
}

namespace {

std::string G(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

// 1-based column of t_s in the file (0 when unknown).
long TimeColumn(const Log& log) {
  for (std::size_t c = 0; c < log.header.size(); ++c)
    if (log.header[c] == "t_s") return static_cast<long>(c) + 1;
  return 0;
}

long LineOf(const Log& log, std::size_t row) { return row < log.line.size() ? log.line[row] : 0; }

// What a period of P "seconds" would be in a smaller unit, if that is a
// plausible rate: "as milliseconds: 50 Hz".
std::string UnitHint(double period) {
  const struct {
    const char* name;
    double scale;
  } units[] = {{"milliseconds", 1e-3}, {"microseconds", 1e-6}, {"nanoseconds", 1e-9}, {"minutes", 60.0}, {"hours", 3600.0}};
  for (const auto& u : units) {
    const double p = period * u.scale;
    if (p >= 1e-4 && p <= 1.0) return " (as " + std::string(u.name) + ": " + G(1.0 / p) + " Hz?)";
  }
  return "";
}

// Speed of one axis where it moves fastest: 99th percentile of |v| over rows
// with v != 0 (robust to a glitched row), and its travel (max - min).
struct AxisSpeed {
  std::string column;
  bool angle = false;
  double peak = 0.0, travel = 0.0;
  std::size_t peak_row = 0;
};

AxisSpeed Speed(const std::string& col, const std::vector<double>& y, const std::vector<double>& v) {
  AxisSpeed s;
  s.column = col;
  s.angle = col == "theta_deg";
  std::vector<double> a;
  double lo = INFINITY, hi = -INFINITY;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (std::isfinite(y[i])) lo = std::min(lo, y[i]), hi = std::max(hi, y[i]);
    if (v[i] != 0 && std::isfinite(v[i])) a.push_back(std::abs(v[i]));
  }
  s.travel = hi >= lo ? hi - lo : 0.0;
  if (a.empty()) return s;
  const auto k = static_cast<std::ptrdiff_t>(0.99 * static_cast<double>(a.size() - 1));
  std::nth_element(a.begin(), a.begin() + k, a.end());
  s.peak = a[static_cast<std::size_t>(k)];
  double best = INFINITY;
  for (std::size_t i = 0; i < v.size(); ++i)
    if (std::abs(std::abs(v[i]) - s.peak) < best) best = std::abs(std::abs(v[i]) - s.peak), s.peak_row = i;
  return s;
}

}  // namespace

ClassifyOptions ClassifyOptionsFor(const Log& log) {
  ClassifyOptions o;
  auto it = log.metadata.find("tracker_sampling");
  if (it != log.metadata.end() && it->second == "points") o.relock_samples = 0, o.relock_s = 0.0;
  return o;
}

std::vector<SampleClass> ClassifySamples(const Log& log, const ClassifyOptions& o, ClassifySummary* summary) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  const std::size_t n = log.size();
  if (log.Find("z_mm") == nullptr || log.Find("theta_deg") == nullptr || log.Find("x_mm") == nullptr)
    throw std::invalid_argument("ClassifySamples: the log has no controller columns (z_mm, theta_deg, x_mm)");
  ClassifySummary s;
  s.total = n;
  const long tcol = TimeColumn(log);

  // Time base; a time column that cannot be seconds is refused.
  s.time_base = EstimateTimeBase(log.t_s, o.gap_factor);
  const TimeBase& tb = s.time_base;
  if (n >= 2 && log.t_s.front() == log.t_s.back())
    throw InputError(log.path, LineOf(log, 0), tcol,
                     "t_s does not advance: all " + std::to_string(n) + " rows have t_s = " + G(log.t_s.front()) +
                         "; t_s must be the sample time in seconds");
  if (n >= 2 && (tb.period_s > kMaxPeriod_s || tb.period_s < kMinPeriod_s))
    throw InputError(log.path, LineOf(log, 0), tcol,
                     "t_s advances " + G(tb.period_s) + " per row (" + G(tb.rate_hz()) +
                         " Hz): not a sample time in seconds" + UnitHint(tb.period_s) +
                         "; a tracker log samples between " + G(1 / kMaxPeriod_s) + " Hz and " + G(1 / kMinPeriod_s) + " Hz");
  s.span_s = DifferenceSpan(tb, o.derived);
  if (tb.quantum_s > kCoarseQuantum_s && tb.quantum_s > tb.period_s)
    s.warnings.push_back(FormatLocation(log.path, 0, 0) + ": t_s has a resolution of " + G(tb.quantum_s) +
                         " s at " + G(tb.rate_hz()) + " Hz: motion and settling are timed to that resolution only");

  // Moving rows: any axis above its velocity threshold.
  std::vector<char> moving(n, 0);
  std::vector<AxisSpeed> speeds;
  std::vector<char> stalled(n, 0);
  std::size_t first_stall = n;
  for (const std::string& col : AxisColumns(log)) {
    const bool angle = col == "theta_deg";
    const std::vector<double> unwrapped = angle ? UnwrapDeg(*log.Find(col)) : std::vector<double>{};
    const std::vector<double>& y = angle ? unwrapped : *log.Find(col);
    const std::vector<double>* derived = log.Find(col + ":velocity");
    const std::vector<double> own = derived ? std::vector<double>{} : Velocity(log.t_s, y, s.span_s);
    const std::vector<double>& v = derived ? *derived : own;
    const double thr = angle ? o.velocity_threshold_deg_s : o.velocity_threshold_mm_s;
    for (std::size_t i = 0; i < n; ++i)
      if (std::abs(v[i]) > thr) moving[i] = 1;
    speeds.push_back(Speed(col, y, v));
    // A stamp held for longer than the time base explains while the axis
    // moves: the clock stopped, the rows are motion without time.
    const std::size_t stall = 2 * tb.normal_repeat + 1;
    const double tol = angle ? 1e-3 : 1e-2;  // deg, mm: the grouping's pose tolerances
    for (std::size_t i = 0; i < n;) {
      std::size_t j = i + 1;
      while (j < n && log.t_s[j] == log.t_s[i]) ++j;
      if (j - i > stall) {
        const auto [lo, hi] = std::minmax_element(y.begin() + static_cast<std::ptrdiff_t>(i),
                                                  y.begin() + static_cast<std::ptrdiff_t>(j));
        if (*hi - *lo > tol) {
          first_stall = std::min(first_stall, i);
          for (std::size_t r = i; r < j; ++r) {
            if (!stalled[r]) ++s.stalled_rows;
            stalled[r] = moving[r] = 1;
          }
        }
      }
      i = j;
    }
  }
  // Implausible axis speeds: t_s in the wrong unit.
  bool travelled = false, plausible = false;
  const AxisSpeed* fastest = nullptr;
  for (const AxisSpeed& a : speeds) {
    const double min_travel = a.angle ? 10.0 : 100.0;
    if (a.travel < min_travel) continue;
    travelled = true;
    if (a.peak >= (a.angle ? kMinPeakSpeed_deg_s : kMinPeakSpeed_mm_s)) plausible = true;
    if (!fastest || a.peak * (a.angle ? 10.0 : 1.0) > fastest->peak * (fastest->angle ? 10.0 : 1.0)) fastest = &a;
    if (a.peak > (a.angle ? kMaxPeakSpeed_deg_s : kMaxPeakSpeed_mm_s))
      s.warnings.push_back(FormatLocation(log.path, LineOf(log, a.peak_row), tcol) + ": " + a.column + " moves at " +
                           G(a.peak) + (a.angle ? " deg/s" : " mm/s") + ": t_s may not be in seconds" +
                           UnitHint(tb.period_s));
  }
  if (travelled && !plausible) {
    std::string what;
    for (const AxisSpeed& a : speeds)
      if (a.travel >= (a.angle ? 10.0 : 100.0))
        what += (what.empty() ? "" : ", ") + a.column + " " + G(a.peak) + (a.angle ? " deg/s" : " mm/s") + " over " +
                G(a.travel) + (a.angle ? " deg" : " mm");
    throw InputError(log.path, LineOf(log, fastest->peak_row), tcol,
                     "t_s is not in seconds: the axes move at most " + what + " (a robot moves >= " +
                         G(kMinPeakSpeed_mm_s) + " mm/s or " + G(kMinPeakSpeed_deg_s) + " deg/s); t_s advances " +
                         G(tb.period_s) + " per row" + UnitHint(tb.period_s));
  }
  if (s.stalled_rows > 0) {
    s.warnings.push_back(FormatLocation(log.path, LineOf(log, first_stall), tcol) + ": t_s does not advance while the axes move (" +
                         std::to_string(s.stalled_rows) + " rows, first here): classed dynamic");
  }

  // Beam breaks: a no-measurement row or a gap in t_s; usable rows for the settle estimate.
  std::vector<char> breaks(n, 0), usable(n, 0);
  {
    bool prev_measured = true;
    for (std::size_t i = 0; i < n; ++i) {
      const bool measured = log.measured(i);
      const bool gap = i > 0 && tb.IsGap(log.t_s[i] - log.t_s[i - 1]);
      if (measured && i > 0 && (!prev_measured || gap)) {
        breaks[i] = 1;
        if (gap && prev_measured) ++s.time_gaps;
      }
      prev_measured = measured;
    }
  }
  auto relock_pass = [&](std::vector<SampleClass>* cls) {
    bool in_relock = false;
    long relock_count = 0;
    double relock_t = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const double t = log.t_s[i];
      if (breaks[i]) in_relock = true, relock_count = 0, relock_t = t;
      if (!log.measured(i)) {
        (*cls)[i] = SampleClass::kNoMeasurement;
        in_relock = false;
      } else if (in_relock && (relock_count < o.relock_samples || t - relock_t < o.relock_s)) {
        (*cls)[i] = SampleClass::kRelock;
        ++relock_count;
      } else {
        in_relock = false;  // count and time only grow: the window is over
      }
    }
  };
  std::vector<SampleClass> out(n, SampleClass::kSettled);
  relock_pass(&out);
  for (std::size_t i = 0; i < n; ++i) usable[i] = out[i] == SampleClass::kSettled;

  if (o.settle_from_data) {
    SettleOptions so = o.settle;
    so.default_s = o.settle_s;
    s.settle = EstimateSettle(log, moving, usable, tb.period_s, so);
    if (s.settle.basis == "dwell-limited")
      s.warnings.push_back(FormatLocation(log.path, 0, 0) + ": dwells last " + G(s.settle.dwell_median_s) +
                           " s (median), shorter than the structure needs: its ringing (" +
                           G(s.settle.ringing_at_stop_mm) + " mm rms at the stop, decay " + G(s.settle.decay_per_s) +
                           "/s) falls within " + G(so.tolerance) + " x the noise (" + G(s.settle.noise_mm) +
                           " mm) only after " + G(s.settle.needed_s) + " s; settle window " + G(s.settle.window_s) +
                           " s leaves " + G(s.settle.ringing_at_window_mm) + " mm rms of ringing in the fit; dwell >= " +
                           G(s.settle.needed_s + so.hold_s) + " s");
  } else {
    s.settle.window_s = s.settle.default_s = o.settle_s;
    s.settle.needed_s = std::numeric_limits<double>::quiet_NaN();
    s.settle.basis = "fixed";
  }
  const double settle = s.settle.window_s;

  bool have_motion = false;
  double last_motion_t = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = log.t_s[i];
    if (moving[i]) {
      // One motion: moving rows closer than two difference spans (the
      // velocity flickers about its threshold as a move starts and ends).
      if (!have_motion || (!moving[i - 1] && t - last_motion_t > 2 * s.span_s)) ++s.motion_segments;
      have_motion = true;
      last_motion_t = t;
    }
    if (breaks[i] && log.measured(i)) ++s.beam_breaks;
    if (out[i] == SampleClass::kSettled && (moving[i] || (have_motion && t - last_motion_t <= settle)))
      out[i] = SampleClass::kDynamic;
    switch (out[i]) {
      case SampleClass::kSettled: ++s.settled; break;
      case SampleClass::kNoMeasurement: ++s.no_measurement; break;
      case SampleClass::kDynamic: ++s.dynamic; break;
      case SampleClass::kRelock: ++s.relock; break;
    }
  }
  if (summary) *summary = std::move(s);
  return out;
}

}  // namespace libfit::prep

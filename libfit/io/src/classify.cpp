#include "libfit/io/classify.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "libfit/io/derived.hpp"

namespace libfit::io {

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

  // Moving rows: any axis above its velocity threshold.
  std::vector<char> moving(n, 0);
  for (const std::string& col : AxisColumns(log)) {
    const bool angle = col == "theta_deg";
    const std::vector<double> v = Velocity(log.t_s, angle ? UnwrapDeg(*log.Find(col)) : *log.Find(col));
    const double thr = angle ? o.velocity_threshold_deg_s : o.velocity_threshold_mm_s;
    for (std::size_t i = 0; i < n; ++i)
      if (std::abs(v[i]) > thr) moving[i] = 1;
  }

  const double step = MedianTimeStep(log.t_s);
  const double gap = step > 0 ? o.gap_factor * step : INFINITY;
  ClassifySummary s;
  s.total = n;
  std::vector<SampleClass> out(n, SampleClass::kSettled);
  bool have_motion = false;
  double last_motion_t = 0;
  bool in_relock = false;
  long relock_count = 0;
  double relock_t = 0;
  bool prev_measured = true;
  for (std::size_t i = 0; i < n; ++i) {
    const double t = log.t_s[i];
    if (moving[i]) {
      if (i == 0 || !moving[i - 1]) ++s.motion_segments;
      have_motion = true;
      last_motion_t = t;
    }
    const bool measured = log.measured(i);
    const bool time_gap = i > 0 && t - log.t_s[i - 1] > gap;
    if (measured && i > 0 && (!prev_measured || time_gap)) {
      in_relock = true;
      relock_count = 0;
      relock_t = t;
      ++s.beam_breaks;
    }
    prev_measured = measured;
    SampleClass c;
    if (!measured) {
      c = SampleClass::kNoMeasurement;
      in_relock = false;
    } else if (in_relock && (relock_count < o.relock_samples || t - relock_t < o.relock_s)) {
      c = SampleClass::kRelock;
      ++relock_count;
    } else {
      in_relock = false;  // count and time only grow: the window is over
      c = (moving[i] || (have_motion && t - last_motion_t <= o.settle_s)) ? SampleClass::kDynamic
                                                                          : SampleClass::kSettled;
    }
    out[i] = c;
    switch (c) {
      case SampleClass::kSettled: ++s.settled; break;
      case SampleClass::kNoMeasurement: ++s.no_measurement; break;
      case SampleClass::kDynamic: ++s.dynamic; break;
      case SampleClass::kRelock: ++s.relock; break;
    }
  }
  if (summary) *summary = s;
  return out;
}

}  // namespace libfit::io

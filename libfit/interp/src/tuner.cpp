#include "libfit/interp/tuner.hpp"

#include <algorithm>
#include <cmath>

#include "libfit/interp/path_error.hpp"

namespace libfit::interp {

bool TuneOptions::IsValid(std::string* why) const {
  if (!(std::isfinite(default_tol_mm) && default_tol_mm >= 0.0)) {
    if (why) *why = "default_tol_mm must be >= 0";
    return false;
  }
  if (!(std::isfinite(length_resolution_mm) && length_resolution_mm > 0.0)) {
    if (why) *why = "length_resolution_mm must be > 0";
    return false;
  }
  if (!(std::isfinite(time_resolution_s) && time_resolution_s >= 0.0)) {
    if (why) *why = "time_resolution_s must be >= 0";
    return false;
  }
  return true;
}

namespace {
// Deviation of junction k, and the window length; -1 when the program fails to load.
double Measure(const Program& p, int k, double* cycle_s, PlanError* error) {
  Interpolator ip;
  if (!ip.Load(p, Method::kDual, error)) return -1.0;
  const auto geo = ip.geometry();
  std::vector<bool> mask(geo.size(), false);
  const bool junction = k >= 0 && k + 1 < static_cast<int>(geo.size());
  if (junction) mask[k] = mask[k + 1] = true;
  const bool any = junction && (geo[k].type != SegmentType::kPtp || geo[k + 1].type != SegmentType::kPtp);
  double dev = 0.0;
  JointSetpoint sp;
  for (;;) {
    const Status st = ip.Tick(&sp);
    if (any && sp.segment == k + 1 && sp.segment_prev == k)
      dev = std::max(dev, PathDistance(geo, sp.tcp.x_mm, sp.tcp.y_mm, nullptr, &mask));
    if (st != Status::kWorking) break;
  }
  if (cycle_s) *cycle_s = sp.t_s;
  return dev;
}
}  // namespace

double JunctionDeviation(const Program& program, int k, PlanError* error) {
  return Measure(program, k, nullptr, error);
}

bool TuneOverlaps(Program* program, const TuneOptions& opt, TuneSummary* summary, PlanError* error) {
  std::string why;
  if (!opt.IsValid(&why)) {
    if (error) *error = PlanError{-1, "", why};
    return false;
  }
  Program& p = *program;
  const int n = static_cast<int>(p.segments.size());
  const double ts = p.sample_time_s;
  TuneSummary sum;
  // Start from no overlap anywhere, then open junctions in order.
  for (auto& s : p.segments) {
    s.overlap_s = 0.0;
    s.overlap_mm = -1.0;
  }
  {
    Interpolator probe;
    if (!probe.Load(p, Method::kDual, error)) return false;
  }
  for (int k = 0; k + 1 < n; ++k) {
    SegmentSpec& s = p.segments[k];
    JunctionTuning j;
    j.segment = k;
    j.tol_mm = s.corner_tol_mm >= 0.0 ? s.corner_tol_mm : opt.default_tol_mm;
    const bool by_length = s.type != SegmentType::kPtp;
    Interpolator probe;
    probe.Load(p, Method::kDual, nullptr);
    const SegmentPlan& a = probe.plan().segments[k];
    const SegmentPlan& b = probe.plan().segments[k + 1];
    auto set = [&](double v) {
      if (by_length) {
        s.overlap_mm = v;
        s.overlap_s = 0.0;
      } else {
        s.overlap_s = v;
        s.overlap_mm = -1.0;
      }
    };
    auto feasible = [&](double v, double* dev) {
      set(v);
      ++j.evaluations;
      const double d = Measure(p, k, nullptr, nullptr);
      *dev = d;
      return d >= 0.0 && d <= j.tol_mm;
    };
    double lo = 0.0, dev_lo = 0.0;
    double hi = by_length ? a.geometry.length * a.geometry.MmPerUnit()
                          : std::min(a.duration_steps, b.duration_steps) * ts;
    const double res = by_length ? opt.length_resolution_mm : std::max(opt.time_resolution_s, ts);
    double dev_hi = 0.0;
    if (j.tol_mm > 0.0 && feasible(hi, &dev_hi)) {
      lo = hi;
      dev_lo = dev_hi;
    } else if (j.tol_mm > 0.0) {
      while (hi - lo > res) {
        const double mid = 0.5 * (lo + hi);
        double d = 0.0;
        if (feasible(mid, &d)) {
          lo = mid;
          dev_lo = d;
        } else {
          hi = mid;
        }
      }
    }
    set(lo);
    if (!by_length) s.overlap_s = std::floor(lo / ts + 1e-9) * ts;
    j.deviation_mm = dev_lo;
    Interpolator fin;
    if (!fin.Load(p, Method::kDual, error)) return false;
    j.overlap_s = fin.plan().segments[k].overlap_samples * ts;
    j.overlap_mm = by_length ? s.overlap_mm : -1.0;
    j.deviation_mm = Measure(p, k, nullptr, nullptr);
    sum.evaluations += j.evaluations;
    sum.junctions.push_back(j);
    (void)b;
  }
  Measure(p, -1, &sum.cycle_time_s, nullptr);
  if (summary) *summary = sum;
  return true;
}

}  // namespace libfit::interp

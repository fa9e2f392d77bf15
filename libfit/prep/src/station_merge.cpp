#include "libfit/prep/station_merge.hpp"

#include "libfit/prep/time_base.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "libfit/prep/derived.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/time_stamp.hpp"

namespace libfit::prep {

using io::Log;
using io::Channel;
using io::InputError;
using io::ParseTimeStamp;
using io::SecondsBetween;
using io::TimeStamp;
using io::kTimeOriginKey;
namespace {

// Offset t_controller - t_tracker implied by the two logs' time origins; NaN without both.
double OriginOffset(const Log& tracker, const Log& controller) {
  auto ito = tracker.metadata.find(kTimeOriginKey), ico = controller.metadata.find(kTimeOriginKey);
  if (ito == tracker.metadata.end() || ico == controller.metadata.end()) return std::numeric_limits<double>::quiet_NaN();
  TimeStamp a, b;
  std::string err;
  if (!ParseTimeStamp(ito->second, &a, &err))
    throw InputError(tracker.path, 0, 0, "metadata time_origin '" + ito->second + "': " + err);
  if (!ParseTimeStamp(ico->second, &b, &err))
    throw InputError(controller.path, 0, 0, "metadata time_origin '" + ico->second + "': " + err);
  double d = 0;
  if (!SecondsBetween(b, a, &d))
    throw InputError(tracker.path, 0, 0,
                     "time_origin '" + ito->second + "' and the controller's '" + ico->second +
                         "' cannot be compared: one has a time zone, the other not");
  return d;
}

// The rows of `log` where keep[i] (every per-row column, extras and lines).
Log SubsetRows(const Log& log, const std::vector<char>& keep) {
  Log out;
  out.path = log.path;
  out.sha256 = log.sha256;
  out.metadata = log.metadata;
  out.header = log.header;
  out.has_T = log.has_T, out.has_station = log.has_station, out.has_valid = log.has_valid, out.has_comp = log.has_comp;
  const std::size_t n = log.size();
  auto take = [&](const auto& src, auto& dst) {
    if (src.size() != n) return;
    for (std::size_t i = 0; i < n; ++i)
      if (keep[i]) dst.push_back(src[i]);
  };
  take(log.t_s, out.t_s), take(log.z_mm, out.z_mm), take(log.theta_deg, out.theta_deg), take(log.x_mm, out.x_mm);
  take(log.T_mm, out.T_mm), take(log.X_mm, out.X_mm), take(log.Y_mm, out.Y_mm), take(log.Z_mm, out.Z_mm);
  take(log.station, out.station), take(log.valid, out.valid), take(log.comp_mm, out.comp_mm), take(log.line, out.line);
  for (const Channel& c : log.extra) {
    out.extra.push_back(Channel{c.name, {}});
    take(c.values, out.extra.back().values);
  }
  return out;
}

}  // namespace

bool StationMergeOptions::IsValid(std::string* error) const {
  if (!merge.IsValid(error)) return false;
  if (!(clock_window_s > 0) || !std::isfinite(clock_window_s)) {
    if (error) *error = "StationMergeOptions::clock_window_s must be finite and > 0";
    return false;
  }
  if (!(point_period_s > 0)) {
    if (error) *error = "StationMergeOptions::point_period_s must be > 0";
    return false;
  }
  return true;
}

std::vector<Log> MergeStations(const std::vector<Log>& trackers, const Log& controller,
                               const StationMergeOptions& o, std::vector<StationMergeSummary>* summaries) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  if (trackers.empty()) throw std::invalid_argument("MergeStations: no tracker log");
  std::vector<Log> merged;
  std::vector<StationMergeSummary> sums;
  std::vector<std::pair<double, double>> spans;  // tracker time spans on the controller clock
  for (const Log& t : trackers) {
    auto tm = t.metadata.find("time");
    if (tm != t.metadata.end() && tm->second.rfind("none", 0) == 0)
      throw InputError(t.path, 0, 0, "the points carry no time (metadata time: " + tm->second +
                                         "): they cannot be placed on the controller's clock; export them with their time stamps");
    StationMergeSummary s;
    s.tracker_path = t.path;
    s.origin_offset_s = OriginOffset(t, controller);
    MergeOptions mo = o.merge;
    mo.points = t.size() >= 2 && EstimateTimeBase(t.t_s).median_step_s > o.point_period_s;
    MergeSummary est;
    if (!std::isnan(mo.offset_s)) {
      s.offset_source = "given";
    } else if (mo.points) {
      const bool start = std::isfinite(s.origin_offset_s);
      mo.offset_s = EstimatePointClockOffset(t, controller, s.origin_offset_s, o.clock_window_s, &est);
      s.offset_source = start ? "time origins, refined at the controller's rests" : "controller's rests";
    } else if (std::isfinite(s.origin_offset_s)) {
      mo.offset_min_s = std::max(mo.offset_min_s, s.origin_offset_s - o.clock_window_s);
      mo.offset_max_s = std::min(mo.offset_max_s, s.origin_offset_s + o.clock_window_s);
      if (!(mo.offset_min_s < mo.offset_max_s))
        throw InputError(t.path, 0, 0, "the time origins' offset is outside the clock offset search range");
      s.offset_source = "time origins, refined by the motion";
    } else {
      s.offset_source = "estimated from the motion";
    }
    merged.push_back(MergeLogs(t, controller, mo, &s.merge));
    if (mo.points && s.offset_source != "given") {
      s.merge.estimated = true;
      s.merge.offset_sigma_s = est.offset_sigma_s;
      s.merge.points_at_rest = est.points_at_rest;
      s.merge.message = est.message;
    }
    if (s.merge.message == "clock offset given" && s.offset_source != "given") s.merge.message.clear();
    const double off = s.merge.offset_s;
    spans.emplace_back(t.t_s.front() + off, t.t_s.back() + off);
    sums.push_back(std::move(s));
  }
  if (trackers.size() > 1) {
    const std::size_t n = controller.size(), K = trackers.size();
    std::vector<std::vector<char>> keep(K, std::vector<char>(n, 0));
    for (std::size_t j = 0; j < n; ++j) {
      const double t = controller.t_s[j];
      bool any = false;
      std::size_t nearest = 0;
      double d_min = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < K; ++k) {
        const double d = t < spans[k].first ? spans[k].first - t : t > spans[k].second ? t - spans[k].second : 0.0;
        if (d == 0.0) keep[k][j] = 1, any = true;
        if (d < d_min) d_min = d, nearest = k;
      }
      if (!any) keep[nearest][j] = 1;
    }
    for (std::size_t k = 0; k < K; ++k) {
      merged[k] = SubsetRows(merged[k], keep[k]);
      merged[k].path = trackers[k].path;
      if (merged[k].size() == 0)
        throw InputError(trackers[k].path, 0, 0, "no controller row falls in this tracker's time span");
    }
  }
  for (std::size_t k = 0; k < merged.size(); ++k) sums[k].rows = merged[k].size();
  if (summaries) *summaries = std::move(sums);
  return merged;
}

}  // namespace libfit::prep

// EstimatePointClockOffset (merge.hpp): the clock offset of a stop-and-measure
// tracker log from the controller's rest intervals.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "libfit/prep/classify.hpp"
#include "libfit/prep/derived.hpp"
#include "libfit/io/error.hpp"
#include "libfit/prep/merge.hpp"

namespace libfit::prep {

using io::Log;
using io::InputError;
namespace {

// [begin, end] times (s, controller clock) of the runs of rows with every axis still.
std::vector<std::pair<double, double>> RestIntervals(const Log& c) {
  const ClassifyOptions co;  // the classifier's thresholds: one definition of "still"
  const std::size_t n = c.size();
  std::vector<char> still(n, 1);
  auto mark = [&](const std::vector<double>& y, double threshold) {
    const std::vector<double> v = Velocity(c.t_s, y);
    for (std::size_t i = 0; i < n; ++i)
      if (!(std::abs(v[i]) <= threshold)) still[i] = 0;
  };
  mark(c.z_mm, co.velocity_threshold_mm_s);
  mark(c.x_mm, co.velocity_threshold_mm_s);
  if (c.T_mm.size() == n) mark(c.T_mm, co.velocity_threshold_mm_s);
  mark(UnwrapDeg(c.theta_deg), co.velocity_threshold_deg_s);
  std::vector<std::pair<double, double>> runs;
  for (std::size_t i = 0; i < n;) {
    if (!still[i]) {
      ++i;
      continue;
    }
    std::size_t j = i;
    while (j + 1 < n && still[j + 1]) ++j;
    runs.emplace_back(c.t_s[i], c.t_s[j]);
    i = j + 1;
  }
  return runs;
}

// Least squares y ~ X b (rows of 6 regressors): column-scaled, rank-revealing
// QR; columns the data do not determine (|R_kk| below 1e-5 of the largest,
// a normal-equation pivot of 1e-10) are dropped. Returns the residual sum of
// squares.
double LinearRss(const std::vector<std::array<double, 6>>& X, const std::vector<double>& y) {
  const auto n = static_cast<Eigen::Index>(X.size());
  Eigen::Matrix<double, Eigen::Dynamic, 6> A(n, 6);
  for (Eigen::Index i = 0; i < n; ++i)
    for (int a = 0; a < 6; ++a) A(i, a) = X[static_cast<std::size_t>(i)][static_cast<std::size_t>(a)];
  const Eigen::Map<const Eigen::VectorXd> yv(y.data(), n);
  Eigen::Matrix<double, 6, 1> d;
  for (int a = 0; a < 6; ++a) {
    const double norm = A.col(a).norm();
    d(a) = norm > 0 ? 1.0 / norm : 0.0;
  }
  A = A * d.asDiagonal();
  Eigen::ColPivHouseholderQR<Eigen::Matrix<double, Eigen::Dynamic, 6>> qr(A);
  qr.setThreshold(1e-5);
  const Eigen::VectorXd b = qr.solve(yv);
  return (yv - A * b).squaredNorm();
}

// How well the points, placed on the controller rows at `offset`, fit the
// contract's kinematics: M = R P + t with P = [T + (r0 + x) cos th - e sin th,
// (r0 + x) sin th + e cos th, z] is, per tracker axis, linear in the
// regressors T + x cos th, x sin th, z, cos th, sin th, 1 (R relaxed to any
// matrix, r0 and e absorbed). The rms residual (mm) is the sag's scale at the
// right offset and the robot's stroke at a wrong one (points on other poses).
double GeometricRms(const Log& tracker, const Log& controller, double offset) {
  std::vector<std::array<double, 6>> X;
  std::vector<double> ys[3];
  const std::vector<double>& tc = controller.t_s;
  const bool has_T = controller.T_mm.size() == controller.size();
  for (std::size_t i = 0; i < tracker.size(); ++i) {
    if (!tracker.measured(i)) continue;
    const double t = tracker.t_s[i] + offset;
    auto it = std::lower_bound(tc.begin(), tc.end(), t);
    std::size_t j = static_cast<std::size_t>(it - tc.begin());
    if (j == tc.size() || (j > 0 && t - tc[j - 1] <= tc[j] - t)) j = j == 0 ? 0 : j - 1;
    const double th = controller.theta_deg[j] * M_PI / 180.0, x = controller.x_mm[j];
    const double T = has_T ? controller.T_mm[j] : 0.0;
    X.push_back({T + x * std::cos(th), x * std::sin(th), controller.z_mm[j], std::cos(th), std::sin(th), 1.0});
    ys[0].push_back(tracker.X_mm[i]);
    ys[1].push_back(tracker.Y_mm[i]);
    ys[2].push_back(tracker.Z_mm[i]);
  }
  if (X.size() < 7) return std::numeric_limits<double>::quiet_NaN();
  double rss = 0.0;
  for (const auto& y : ys) rss += LinearRss(X, y);
  return std::sqrt(rss / static_cast<double>(X.size()));
}

}  // namespace

double EstimatePointClockOffset(const Log& tracker, const Log& controller, double start_s, double window_s,
                                MergeSummary* summary) {
  if (controller.size() < 2 || controller.Find("z_mm") == nullptr || controller.Find("theta_deg") == nullptr ||
      controller.Find("x_mm") == nullptr)
    throw InputError(controller.path, 0, 0, "not a controller log (needs t_s, z_mm, theta_deg, x_mm and at least 2 rows)");
  if (!(window_s > 0) || std::isinf(start_s)) throw std::invalid_argument("EstimatePointClockOffset: bad start or window");
  std::vector<double> tp;
  for (std::size_t i = 0; i < tracker.size(); ++i)
    if (tracker.measured(i)) tp.push_back(tracker.t_s[i]);
  if (tp.empty()) throw InputError(tracker.path, 0, 0, "no measured point to place on the controller's clock");
  const std::vector<std::pair<double, double>> runs = RestIntervals(controller);
  if (runs.empty()) throw InputError(controller.path, 0, 0, "the controller log never rests: no place for stop-and-measure points");

  double lo, hi;
  const bool has_start = std::isfinite(start_s);
  if (has_start) {
    lo = start_s - window_s, hi = start_s + window_s;
  } else {  // every offset keeping the points inside the controller's span
    lo = controller.t_s.front() - tp.front();
    hi = controller.t_s.back() - tp.back();
    if (!(lo <= hi))
      throw InputError(tracker.path, 0, 0, "the points span more time than the controller log: give the clock offset");
  }
  // Point i is at rest for offsets in [a_r - t_i, b_r - t_i] of each rest run r.
  std::vector<std::pair<double, int>> ev;  // (offset, +1 open / -1 close)
  for (double t : tp) {
    auto first = std::lower_bound(runs.begin(), runs.end(), t + lo,
                                  [](const std::pair<double, double>& r, double x) { return r.second < x; });
    for (auto r = first; r != runs.end() && r->first - t <= hi; ++r) {
      const double a = std::max(lo, r->first - t), b = std::min(hi, r->second - t);
      if (a > b) continue;
      ev.emplace_back(a, +1);
      ev.emplace_back(b, -1);
    }
  }
  if (ev.empty()) throw InputError(tracker.path, 0, 0, "no offset in the search range puts a point at a controller rest");
  // Closed intervals: opens before closes at the same offset.
  std::sort(ev.begin(), ev.end(), [](const auto& x, const auto& y) { return x.first < y.first || (x.first == y.first && x.second > y.second); });
  int cover = 0, best = 0;
  std::vector<std::pair<double, double>> segs;  // maximal segments of maximum cover
  auto consider = [&](double a, double b, int c) {
    if (c > best) {
      best = c;
      segs.assign(1, {a, b});
    } else if (c == best && c > 0) {
      if (!segs.empty() && segs.back().second >= a) segs.back().second = std::max(segs.back().second, b);
      else segs.emplace_back(a, b);
    }
  };
  for (std::size_t k = 0; k < ev.size();) {
    const double x = ev[k].first;
    while (k < ev.size() && ev[k].first == x && ev[k].second > 0) ++cover, ++k;
    consider(x, x, cover);  // closed intervals: the ones closing at x still count here
    while (k < ev.size() && ev[k].first == x && ev[k].second < 0) --cover, ++k;
    if (k < ev.size()) consider(x, ev[k].first, cover);
  }
  const auto n_points = static_cast<int>(tp.size());
  if (2 * best < n_points) {
    char b[240];
    std::snprintf(b, sizeof b,
                  "at best %d of %d points fall inside a controller rest interval: the logs do not belong together, "
                  "or the clock offset is outside the search range",
                  best, n_points);
    throw InputError(tracker.path, 0, 0, b);
  }
  // Several offsets put as many points at rest (a regular program repeats its
  // stops): the geometry decides, the one whose poses fit the kinematics best.
  std::size_t pick = 0;
  double rms_best = std::numeric_limits<double>::quiet_NaN(), rms_second = rms_best;
  if (segs.size() > 1) {
    std::vector<double> rms(segs.size());
    for (std::size_t k = 0; k < segs.size(); ++k) {
      rms[k] = GeometricRms(tracker, controller, 0.5 * (segs[k].first + segs[k].second));
      if (std::isfinite(rms[k]) && !(rms[k] >= rms[pick])) pick = k;
    }
    rms_best = rms[pick];
    for (std::size_t k = 0; k < segs.size(); ++k)
      if (k != pick && !(rms[k] >= rms_second)) rms_second = rms[k];
    if (!std::isfinite(rms_best) || !(rms_second > 2.0 * rms_best)) {
      char b[300];
      std::snprintf(b, sizeof b,
                    "%zu separate clock offsets put %d of %d points at rest and fit the kinematics about as well "
                    "(rms %.3g and %.3g mm): give --clock-offset or a time_origin in both logs",
                    segs.size(), best, n_points, rms_best, rms_second);
      throw InputError(tracker.path, 0, 0, b);
    }
  }
  MergeSummary s;
  s.point_mode = true;
  s.estimated = true;
  s.offset_s = 0.5 * (segs[pick].first + segs[pick].second);
  s.offset_sigma_s = (segs[pick].second - segs[pick].first) / std::sqrt(12.0);
  s.points = tp.size();
  s.points_at_rest = static_cast<std::size_t>(best);
  s.tracker_rows = tracker.size();
  s.controller_rows = controller.size();
  char b[240];
  std::snprintf(b, sizeof b, "clock offset %.3f s +- %.3f s from the controller's rest intervals (%d of %d points at rest)",
                s.offset_s, s.offset_sigma_s, best, n_points);
  s.message = b;
  if (segs.size() > 1) {
    std::snprintf(b, sizeof b, "; of %zu such offsets the kinematics fit best here (rms %.3g mm, next %.3g mm)", segs.size(),
                  rms_best, rms_second);
    s.message += b;
  }
  if (summary) *summary = s;
  return s.offset_s;
}

}  // namespace libfit::prep

#include "libfit/prep/time_base.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace libfit::prep {
namespace {

// Greatest common divisor of two positive reals, to within eps.
double ApproxGcd(double a, double b, double eps) {
  if (a < b) std::swap(a, b);
  while (b > eps) {
    double r = std::fmod(a, b);
    if (b - r <= eps) r = 0.0;
    a = b;
    b = r;
  }
  return a;
}

// Quantile q in [0, 1] of v (reorders v).
double Quantile(std::vector<double>& v, double q) {
  const auto k = static_cast<std::ptrdiff_t>(std::floor(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

// The stamps' grid: the largest q that 99 % of the positive steps are integer
// multiples of (0 when there is none, i.e. the stamps are not rounded).
// Candidates from a sample of the steps, confirmed on all of them.
double Quantum(const std::vector<double>& t, std::vector<double> sample, double median_step) {
  constexpr double kCover = 0.99;
  const double eps = 1e-4 * median_step;
  std::sort(sample.begin(), sample.end());
  // Clusters of equal steps (within eps), most frequent first.
  std::vector<std::pair<std::size_t, double>> clusters;  // (count, value)
  for (std::size_t i = 0; i < sample.size();) {
    std::size_t j = i + 1;
    while (j < sample.size() && sample[j] - sample[i] <= eps) ++j;
    clusters.emplace_back(j - i, sample[i + (j - i) / 2]);
    i = j;
  }
  std::sort(clusters.begin(), clusters.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  double q = 0.0;
  std::size_t covered = 0;
  for (const auto& [count, value] : clusters) {
    q = q == 0.0 ? value : ApproxGcd(q, value, eps);
    covered += count;
    if (static_cast<double>(covered) >= kCover * static_cast<double>(sample.size())) break;
  }
  if (!(q > 1e-3 * median_step) || !(q > 1e-12)) return 0.0;
  // Confirm on every step and refine q from the multiples (rounding noise cancels).
  double sum = 0.0, units = 0.0;
  std::size_t multiples = 0, positive = 0;
  for (std::size_t i = 1; i < t.size(); ++i) {
    const double d = t[i] - t[i - 1];
    if (!(d > 0)) continue;
    ++positive;
    const double k = std::round(d / q);
    if (k >= 1 && std::abs(d / q - k) <= 0.01) ++multiples, sum += d, units += k;
  }
  if (static_cast<double>(multiples) < kCover * static_cast<double>(positive)) return 0.0;
  return sum / units;
}

}  // namespace

TimeBase EstimateTimeBase(const std::vector<double>& t_s, double gap_factor) {
  TimeBase tb;
  const std::size_t n = t_s.size();
  tb.gap_s = std::numeric_limits<double>::infinity();
  if (n < 2) return tb;
  tb.steps = n - 1;
  // Quantiles from an even sample of at most kSample steps (memory and time
  // independent of the log's length); sums and counts over every step.
  constexpr std::size_t kSample = 100000;
  const std::size_t stride = std::max<std::size_t>(1, (n - 1) / kSample);
  std::vector<double> pos;
  std::size_t run = 1;
  for (std::size_t i = 1; i < n; ++i) {
    const double d = t_s[i] - t_s[i - 1];
    if (d > 0) {
      run = 1;
      if (i % stride == 0) pos.push_back(d);
    } else {
      ++tb.repeated;
      tb.max_repeat = std::max(tb.max_repeat, ++run);
    }
  }
  if (pos.empty())
    for (std::size_t i = 1; i < n; ++i)
      if (t_s[i] > t_s[i - 1]) pos.push_back(t_s[i] - t_s[i - 1]);
  if (pos.empty()) return tb;
  {
    std::vector<double> tmp = pos;
    tb.median_step_s = Quantile(tmp, 0.5);
  }
  tb.quantum_s = Quantum(t_s, std::move(pos), tb.median_step_s);
  const double m = tb.median_step_s, q = tb.quantum_s;
  // Regular steps (zeros included: rows sharing a rounded stamp are samples).
  const double thr0 = std::max(gap_factor * m, m + 1.5 * q);
  double sum = 0.0;
  std::size_t count = 0;
  std::vector<double> regular;
  for (std::size_t i = 1; i < n; ++i) {
    const double d = t_s[i] - t_s[i - 1];
    if (d > thr0) continue;
    sum += d, ++count;
    if (i % stride == 0) regular.push_back(d);
  }
  tb.period_s = sum / static_cast<double>(count);
  const double P = tb.period_s;
  if (regular.empty()) regular.push_back(P);
  const double lo = Quantile(regular, 0.001), hi = Quantile(regular, 0.999);
  tb.jitter_s = std::max(std::abs(hi - P), std::abs(P - lo));
  if (q > 0) {
    const double r = P / q;
    if (std::abs(r - std::round(r)) > 1e-3 || r < 0.5) tb.jitter_s = std::max(tb.jitter_s, q);
    if (q > P) tb.normal_repeat = static_cast<std::size_t>(std::ceil(q / P - 1e-9));
  }
  tb.gap_s = std::max(gap_factor * P, P + 1.5 * tb.jitter_s);
  for (std::size_t i = 1; i < n; ++i)
    if (t_s[i] - t_s[i - 1] > tb.gap_s) ++tb.gaps;
  return tb;
}

}  // namespace libfit::prep

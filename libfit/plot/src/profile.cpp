#include "libfit/plot/profile.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace libfit::plot {

BinnedProfile ComputeProfile(std::span<const double> x, std::span<const double> r, int max_bins,
                             double band_sigmas) {
  if (x.size() != r.size()) throw std::invalid_argument("libfit::plot::ComputeProfile: x and r differ in length");
  max_bins = std::max(max_bins, 1);
  std::vector<std::pair<double, double>> pts;
  pts.reserve(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    if (std::isfinite(x[i]) && std::isfinite(r[i])) pts.emplace_back(x[i], r[i]);
  BinnedProfile p;
  if (pts.empty()) return p;
  std::sort(pts.begin(), pts.end());
  // Distinct values, equal within 1e-9 of the range (dwell positions repeat exactly).
  const double lo = pts.front().first, hi = pts.back().first;
  const double tol = 1e-9 * std::max({1.0, std::fabs(lo), std::fabs(hi)});
  std::vector<std::size_t> starts{0};
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (pts[i].first - pts[i - 1].first > tol) {
      starts.push_back(i);
      if (starts.size() > static_cast<std::size_t>(max_bins)) break;
    }
  std::vector<int> bin(pts.size());
  int nbins = 0;
  if (starts.size() <= static_cast<std::size_t>(max_bins)) {
    p.categorical = true;
    nbins = static_cast<int>(starts.size());
    for (std::size_t b = 0; b < starts.size(); ++b) {
      const std::size_t end = b + 1 < starts.size() ? starts[b + 1] : pts.size();
      for (std::size_t i = starts[b]; i < end; ++i) bin[i] = static_cast<int>(b);
    }
  } else {
    nbins = max_bins;
    for (std::size_t i = 0; i < pts.size(); ++i)
      bin[i] = std::min(nbins - 1, static_cast<int>((pts[i].first - lo) / (hi - lo) * nbins));
  }
  std::vector<double> sx(nbins, 0.0), sr(nbins, 0.0), srr(nbins, 0.0);
  std::vector<int> n(nbins, 0);
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const auto b = static_cast<std::size_t>(bin[i]);
    sx[b] += pts[i].first;
    sr[b] += pts[i].second;
    ++n[b];
  }
  for (std::size_t i = 0; i < pts.size(); ++i) {  // two-pass variance
    const auto b = static_cast<std::size_t>(bin[i]);
    const double d = pts[i].second - sr[b] / n[b];
    srr[b] += d * d;
  }
  for (std::size_t b = 0; b < static_cast<std::size_t>(nbins); ++b) {
    if (n[b] < 2) continue;
    const double mean = sr[b] / n[b];
    const double se = std::sqrt(srr[b] / (n[b] - 1) / n[b]);
    p.center.push_back(sx[b] / n[b]);
    p.mean.push_back(mean);
    p.lo.push_back(mean - band_sigmas * se);
    p.hi.push_back(mean + band_sigmas * se);
    p.count.push_back(n[b]);
  }
  return p;
}

}  // namespace libfit::plot

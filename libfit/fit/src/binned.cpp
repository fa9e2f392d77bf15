#include "libfit/fit/binned.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "libfit/model/basis.hpp"

namespace libfit::fit {

namespace {

BinnedResidual Bin(std::vector<std::pair<double, double>> pts, int max_bins) {
  BinnedResidual out;
  out.groups = static_cast<int>(pts.size());
  if (pts.empty()) return out;
  std::sort(pts.begin(), pts.end());
  const double range = pts.back().first - pts.front().first;
  const double tol = std::max(1e-6 * range, 1e-12);
  // Distinct levels: runs of sorted values closer than tol.
  std::vector<std::size_t> level_start = {0};
  for (std::size_t i = 1; i < pts.size(); ++i)
    if (pts[i].first - pts[i - 1].first > tol) level_start.push_back(i);
  out.levels = static_cast<int>(level_start.size());
  // Bin boundaries (indices into pts, at level starts so a level is never split).
  std::vector<std::size_t> cuts;
  if (out.levels <= max_bins) {
    out.per_level = true;
    cuts = level_start;
  } else {
    cuts.push_back(0);
    std::size_t li = 0;
    for (int b = 1; b < max_bins; ++b) {
      const std::size_t target = pts.size() * static_cast<std::size_t>(b) / static_cast<std::size_t>(max_bins);
      while (li < level_start.size() && level_start[li] < target) ++li;
      if (li < level_start.size() && level_start[li] > cuts.back()) cuts.push_back(level_start[li]);
    }
  }
  cuts.push_back(pts.size());
  for (const auto& p : pts) out.mean_mm += p.second;
  out.mean_mm /= static_cast<double>(pts.size());
  for (const auto& p : pts) out.ss_total_mm2 += (p.second - out.mean_mm) * (p.second - out.mean_mm);
  for (std::size_t b = 0; b + 1 < cuts.size(); ++b) {
    ResidualBin bin;
    const std::size_t i0 = cuts[b], i1 = cuts[b + 1];
    bin.n = static_cast<int>(i1 - i0);
    bin.lo = pts[i0].first;
    bin.hi = pts[i1 - 1].first;
    double sv = 0.0, sr = 0.0;
    for (std::size_t i = i0; i < i1; ++i) {
      sv += pts[i].first;
      sr += pts[i].second;
    }
    bin.center = sv / bin.n;
    bin.mean_mm = sr / bin.n;
    for (std::size_t i = i0; i < i1; ++i) bin.ss_mm2 += (pts[i].second - bin.mean_mm) * (pts[i].second - bin.mean_mm);
    if (bin.n >= 2) bin.se_mm = std::sqrt(bin.ss_mm2 / (bin.n - 1) / bin.n);
    out.bins.push_back(bin);
  }
  return out;
}

}  // namespace

BinnedResidual BinResidual(std::span<const double> value, std::span<const double> residual_mm, int max_bins) {
  if (value.size() != residual_mm.size()) throw std::invalid_argument("BinResidual: value and residual differ in length");
  std::vector<std::pair<double, double>> pts;
  for (std::size_t i = 0; i < value.size(); ++i)
    if (std::isfinite(value[i]) && std::isfinite(residual_mm[i])) pts.emplace_back(value[i], residual_mm[i]);
  return Bin(std::move(pts), std::max(max_bins, 1));
}

BinnedResidual BinResidual(const FitProblem& problem, const std::vector<double>& residual_mm, int channel,
                           int max_bins) {
  if (static_cast<int>(residual_mm.size()) != problem.num_groups())
    throw std::invalid_argument("BinResidual: residual size differs from groups");
  const std::string& name = problem.channel_names.at(static_cast<std::size_t>(channel));
  const bool theta = name == "theta_deg";
  std::vector<std::pair<double, double>> pts;  // (channel value, residual)
  for (int g = 0; g < problem.num_groups(); ++g) {
    double v = problem.channel(g, channel);
    const double r = residual_mm[static_cast<std::size_t>(g)];
    if (!std::isfinite(v) || !std::isfinite(r)) continue;
    if (theta) v = model::WrapDeg(v);
    pts.emplace_back(v, r);
  }
  BinnedResidual out = Bin(std::move(pts), std::max(max_bins, 1));
  out.channel = name;
  return out;
}

}  // namespace libfit::fit

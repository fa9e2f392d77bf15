#include "libfit/diag/profile.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "libfit/diag/stats.hpp"
#include "libfit/model/basis.hpp"

namespace libfit::diag {

bool ProfileOptions::IsValid(std::string* error) const {
  if (max_bins < 2) {
    if (error) *error = "max_bins must be >= 2";
    return false;
  }
  if (!(confidence > 0.0 && confidence < 1.0)) {
    if (error) *error = "confidence must be in (0, 1)";
    return false;
  }
  return true;
}

ResidualProfile Profile(const fit::FitProblem& problem, const std::vector<double>& residual_mm, int channel,
                        const ProfileOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("ProfileOptions: " + why);
  if (static_cast<int>(residual_mm.size()) != problem.num_groups())
    throw std::invalid_argument("Profile: residual size differs from groups");
  ResidualProfile out;
  out.channel = problem.channel_names.at(static_cast<std::size_t>(channel));
  const bool theta = out.channel == "theta_deg";
  std::vector<std::pair<double, double>> pts;  // (channel value, residual)
  for (int g = 0; g < problem.num_groups(); ++g) {
    double v = problem.channel(g, channel);
    const double r = residual_mm[static_cast<std::size_t>(g)];
    if (!std::isfinite(v) || !std::isfinite(r)) continue;
    if (theta) v = model::WrapDeg(v);
    pts.emplace_back(v, r);
  }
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
  if (out.levels <= options.max_bins) {
    cuts = level_start;
  } else {
    const int B = options.max_bins;
    cuts.push_back(0);
    std::size_t li = 0;
    for (int b = 1; b < B; ++b) {
      const std::size_t target = pts.size() * static_cast<std::size_t>(b) / static_cast<std::size_t>(B);
      while (li < level_start.size() && level_start[li] < target) ++li;
      if (li < level_start.size() && level_start[li] > cuts.back()) cuts.push_back(level_start[li]);
    }
  }
  cuts.push_back(pts.size());
  double total_mean = 0.0;
  for (const auto& p : pts) total_mean += p.second;
  total_mean /= static_cast<double>(pts.size());
  double ss_between = 0.0, ss_within = 0.0, ss_total = 0.0;
  for (const auto& p : pts) ss_total += (p.second - total_mean) * (p.second - total_mean);
  for (std::size_t b = 0; b + 1 < cuts.size(); ++b) {
    ProfileBin bin;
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
    double ss = 0.0;
    for (std::size_t i = i0; i < i1; ++i) ss += (pts[i].second - bin.mean_mm) * (pts[i].second - bin.mean_mm);
    ss_within += ss;
    ss_between += bin.n * (bin.mean_mm - total_mean) * (bin.mean_mm - total_mean);
    if (bin.n >= 2) {
      bin.se_mm = std::sqrt(ss / (bin.n - 1) / bin.n);
      const double q = TQuantile(options.confidence, bin.n - 1);
      bin.ci_lo_mm = bin.mean_mm - q * bin.se_mm;
      bin.ci_hi_mm = bin.mean_mm + q * bin.se_mm;
    } else {
      bin.se_mm = std::numeric_limits<double>::quiet_NaN();
      bin.ci_lo_mm = bin.ci_hi_mm = std::numeric_limits<double>::quiet_NaN();
    }
    out.bins.push_back(bin);
  }
  const int B = static_cast<int>(out.bins.size());
  const int n = out.groups;
  out.variance_explained = ss_total > 0.0 ? ss_between / ss_total : 0.0;
  if (B >= 2 && n > B && ss_within > 0.0) {
    out.f_stat = (ss_between / (B - 1)) / (ss_within / (n - B));
    out.p_value = FSurvival(out.f_stat, B - 1, n - B);
  }
  return out;
}

std::vector<ResidualProfile> ProfileAll(const fit::FitProblem& problem, const std::vector<double>& residual_mm,
                                        const ProfileOptions& options) {
  std::vector<ResidualProfile> out;
  for (int c = 0; c < static_cast<int>(problem.channel_names.size()); ++c)
    out.push_back(Profile(problem, residual_mm, c, options));
  return out;
}

nlohmann::json ToJson(const ResidualProfile& p) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  nlohmann::json bins = nlohmann::json::array();
  for (const auto& b : p.bins)
    bins.push_back({{"lo", b.lo}, {"hi", b.hi}, {"center", b.center}, {"n", b.n}, {"mean_mm", num(b.mean_mm)},
                    {"se_mm", num(b.se_mm)}, {"ci_lo_mm", num(b.ci_lo_mm)}, {"ci_hi_mm", num(b.ci_hi_mm)}});
  return {{"channel", p.channel}, {"groups", p.groups}, {"levels", p.levels},
          {"variance_explained", p.variance_explained}, {"f_stat", num(p.f_stat)}, {"p_value", num(p.p_value)},
          {"bins", bins}};
}

}  // namespace libfit::diag

#include "libfit/diag/profile.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "libfit/diag/stats.hpp"
#include "libfit/fit/binned.hpp"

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
  const fit::BinnedResidual binned = fit::BinResidual(problem, residual_mm, channel, options.max_bins);
  ResidualProfile out;
  out.channel = binned.channel;
  out.groups = binned.groups;
  out.levels = binned.levels;
  if (binned.groups == 0) return out;
  const double total_mean = binned.mean_mm;
  double ss_between = 0.0, ss_within = 0.0;
  for (const fit::ResidualBin& b : binned.bins) {
    ProfileBin bin;
    bin.lo = b.lo;
    bin.hi = b.hi;
    bin.center = b.center;
    bin.n = b.n;
    bin.mean_mm = b.mean_mm;
    bin.se_mm = b.se_mm;
    ss_within += b.ss_mm2;
    ss_between += bin.n * (bin.mean_mm - total_mean) * (bin.mean_mm - total_mean);
    if (bin.n >= 2) {
      const double q = TQuantile(options.confidence, bin.n - 1);
      bin.ci_lo_mm = bin.mean_mm - q * bin.se_mm;
      bin.ci_hi_mm = bin.mean_mm + q * bin.se_mm;
    } else {
      bin.ci_lo_mm = bin.ci_hi_mm = std::numeric_limits<double>::quiet_NaN();
    }
    out.bins.push_back(bin);
  }
  const int B = static_cast<int>(out.bins.size());
  const int n = out.groups;
  out.variance_explained = binned.ss_total_mm2 > 0.0 ? ss_between / binned.ss_total_mm2 : 0.0;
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

// Binned residual profiles: the residual of a fit (per dwell group, mm)
// against one channel, with a confidence band per bin, the share of variance
// the binned means explain, and a one-way ANOVA F-test in which the dwell
// groups (not the correlated samples inside them) are the independent units.
// The bins are fit::BinResidual's (libfit/fit/binned.hpp), the plots' too.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libfit/fit/binned.hpp"
#include "libfit/fit/problem.hpp"

namespace libfit::diag {

struct ProfileOptions {
  int max_bins = fit::kDefaultMaxBins;  // channels with more distinct levels get equal-count bins
  double confidence = 0.95;    // two-sided level of each bin's band (Student t on the groups)
  bool IsValid(std::string* error) const;
};

struct ProfileBin {
  double lo = 0.0, hi = 0.0;   // channel range of the bin (channel unit)
  double center = 0.0;         // mean channel value in the bin
  int n = 0;                   // groups
  double mean_mm = 0.0, se_mm = 0.0, ci_lo_mm = 0.0, ci_hi_mm = 0.0;
};

struct ResidualProfile {
  std::string channel;
  int groups = 0;                    // groups with a finite residual and channel value
  int levels = 0;                    // distinct channel values (1e-6 of the range apart)
  std::vector<ProfileBin> bins;
  double variance_explained = 0.0;   // between-bin / total sum of squares about the mean
  double f_stat = 0.0, p_value = 1.0;  // ANOVA of the bins (1 when fewer than 2 bins)
};

// residual_mm: one value per FitProblem group (NaN: not used). theta_deg is wrapped.
ResidualProfile Profile(const fit::FitProblem& problem, const std::vector<double>& residual_mm, int channel,
                        const ProfileOptions& options);

// Every channel of the problem, in FitProblem::channel_names order.
std::vector<ResidualProfile> ProfileAll(const fit::FitProblem& problem, const std::vector<double>& residual_mm,
                                        const ProfileOptions& options);

nlohmann::json ToJson(const ResidualProfile& p);

}  // namespace libfit::diag

// The residual of a fit (per dwell group, mm) binned against one channel:
// the one binning of the diagnosis's residual profiles (libfit/diag/profile.hpp
// adds the confidence bands and the ANOVA) and of the plots' binned means.
// A channel with at most max_bins distinct levels gets one bin per level,
// others equal-count bins cut at level starts (a level is never split).
#pragma once

#include <limits>
#include <span>
#include <string>
#include <vector>

#include "libfit/fit/problem.hpp"

namespace libfit::fit {

inline constexpr int kDefaultMaxBins = 8;

struct ResidualBin {
  double lo = 0.0, hi = 0.0;  // channel range of the bin (channel unit)
  double center = 0.0;        // mean channel value in the bin
  int n = 0;                  // groups
  double mean_mm = 0.0;       // mean residual
  double ss_mm2 = 0.0;        // sum of squared deviations from mean_mm
  double se_mm = std::numeric_limits<double>::quiet_NaN();  // sd / sqrt(n); NaN when n < 2
};

struct BinnedResidual {
  std::string channel;        // empty from the span overload
  int groups = 0;             // pairs with a finite residual and channel value
  int levels = 0;             // distinct channel values (1e-6 of the range apart)
  bool per_level = false;     // one bin per level (levels <= max_bins)
  std::vector<ResidualBin> bins;
  double mean_mm = 0.0;       // over the groups
  double ss_total_mm2 = 0.0;  // sum of squares about mean_mm
};

// value and residual_mm pairwise; non-finite pairs are left out. max_bins >= 1.
BinnedResidual BinResidual(std::span<const double> value, std::span<const double> residual_mm,
                           int max_bins = kDefaultMaxBins);

// residual_mm: one value per FitProblem group (NaN: not used); theta_deg is wrapped.
// Throws std::invalid_argument when the sizes differ, std::out_of_range for a bad channel.
BinnedResidual BinResidual(const FitProblem& problem, const std::vector<double>& residual_mm, int channel,
                           int max_bins = kDefaultMaxBins);

}  // namespace libfit::fit

// Binned residual profile: the mean residual per bin of a channel with a
// confidence band, the picture a field engineer reads a missing effect from.
// The inputs are per dwell group (the independent units), not raw
// samples.
#pragma once

#include <span>
#include <vector>

namespace libfit::plot {

struct BinnedProfile {
  std::vector<double> center;    // mean channel value of the bin's points
  std::vector<double> mean;      // mean residual
  std::vector<double> lo, hi;    // mean -+ band_sigmas standard errors (sd / sqrt(n))
  std::vector<int> count;        // points per bin (bins with fewer than 2 are left out)
  bool categorical = false;      // one bin per distinct channel value
};

// Bins x into max_bins equal-width bins over its finite range, or one bin per
// distinct value when x has at most max_bins of them (arm ids, stations,
// dwell positions). Pairs with a non-finite x or r are ignored.
BinnedProfile ComputeProfile(std::span<const double> x, std::span<const double> r, int max_bins = 12,
                             double band_sigmas = 2.0);

}  // namespace libfit::plot

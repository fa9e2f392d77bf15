// Binned residual profile as plot data: the mean residual per bin of a
// channel with a band, the picture a field engineer reads a missing effect
// from. The bins are the diagnosis's (fit::BinResidual, filled by the glue
// in from_fit.hpp); the inputs are per dwell group, not raw samples.
#pragma once

#include <vector>

namespace libfit::plot {

struct BinnedProfile {
  std::vector<double> center;    // mean channel value of the bin's points
  std::vector<double> mean;      // mean residual
  std::vector<double> lo, hi;    // mean -+ 2 standard errors (sd / sqrt(n))
  std::vector<int> count;        // points per bin (bins with fewer than 2 are left out)
  bool categorical = false;      // one bin per distinct channel value
};

}  // namespace libfit::plot

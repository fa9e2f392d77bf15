// Envelope check of invertibility (offline, configuration time): the map
// z_r -> z' = z_r + dz(z_r, ...) must be strictly increasing over the
// envelope (dz'/dz_r = 1 + d(dz)/dz > 0), else forward kinematics is not
// unique there. Model::Forward checks the slope at each root it returns; this
// reports the whole envelope before a model is exported or loaded.
#pragma once

#include <string>
#include <vector>

#include "libfit/model/model.hpp"

namespace libfit::model {

struct EnvelopeGrid {
  // Per slot of the model: lo[k] <= v <= hi[k] and the number of samples
  // n[k] >= 1 (n = 1 samples lo). Slot 0 (z) is the target position z_r.
  std::vector<double> lo, hi;
  std::vector<int> n;
  bool IsValid(const Model& m, std::string* why) const;
};

// A grid for z in [0, z_max], x in [0, x_max], theta over a full turn (5 deg)
// and every extra slot at the single value extra_values[k - 3] (0 if absent).
EnvelopeGrid DefaultEnvelope(const Model& m, double x_max_mm, double z_max_mm,
                             const std::vector<double>& extra_values = {});

struct InvertibilityReport {
  bool invertible = false;      // min_slope > min_allowed_slope at every sample
  double min_slope = 0.0;       // min over the grid of dz'/dz_r = 1 + d(dz)/dz
  std::vector<double> at;       // input where the minimum is attained
  long long samples = 0;
};

// Samples the grid (throws std::invalid_argument on a bad grid or more than
// max_samples points). min_allowed_slope: e.g. 0 (strictly increasing) or a
// margin such as 0.5.
InvertibilityReport CheckInvertibility(const Model& m, const EnvelopeGrid& grid, double min_allowed_slope = 0.0,
                                       long long max_samples = 20000000);

}  // namespace libfit::model

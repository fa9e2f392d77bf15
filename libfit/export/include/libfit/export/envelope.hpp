// The compensation file's envelope from what a fit measured
// (docs/comp_file.md "envelope"). Outside it the runtime clamps
// (runtime::CompensatorOptions), so it must be neither wider than the data
// nor narrower than what the model holds.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "libfit/model/model.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace libfit::exporter {

// One range per measured channel a controller knows, in `ranges`' order:
//  - t_s, station and comp_mm are left out (no controller input);
//  - a derived channel (name with ':', a lagged sensor or a direction) only
//    when a compensable block of `model` reads it;
//  - theta_deg: its measured [min, max], or the full turn [min, min + 360]
//    when every theta factor of `model` is periodic and the measured
//    directions go all around (the wrap-around gap, from the last direction
//    back to the first, no wider than the widest gap between neighbours):
//    the model then interpolates there as between any two directions.
// `ranges`: channel -> [min, max] over the fit's groups (units of the
// channel: mm, deg, ...). `theta_deg`: the measured direction of each group
// (deg, any order, repeats allowed; NaN ignored).
std::vector<runtime::ChannelRange> MakeEnvelope(const model::Model& model,
                                                const std::map<std::string, std::pair<double, double>>& ranges,
                                                const std::vector<double>& theta_deg);

// Tolerance (deg) of the wrap-around gap against the widest interior gap:
// a group's direction is its first sample's, a few hundredths of a degree
// off the commanded one.
inline constexpr double kFullTurnGapToleranceDeg = 0.05;

}  // namespace libfit::exporter

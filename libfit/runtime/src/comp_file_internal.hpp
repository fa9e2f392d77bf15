// Internal: shared by the writer/loader (comp_file.cpp) and the Compensator.
#pragma once

#include <vector>

#include "libfit/runtime/comp_file.hpp"

namespace libfit::runtime::internal {

// Only compensable blocks, only the variables they use (z, x, theta first).
model::Model PruneModel(const model::Model& in);

// Validates file content with an already pruned model (finite values,
// ranges, envelope coverage, monotonicity). Fills *e on failure.
LoadStatus ValidateContent(const model::Model& pruned, const CompFile& f, LoadError* e);

// 1 + sign d(dz)/dz >= kMinZSlope on a grid over the envelope (with a bound
// between z nodes): sign +1 for Eq. 9, -1 for the exact motor-z inverse.
LoadStatus CheckMonotone(const model::Model& m, const std::vector<ChannelRange>& env, double sign, LoadError* e);

}  // namespace libfit::runtime::internal

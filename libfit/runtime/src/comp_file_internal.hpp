// Internal: shared by the writer/loader (comp_file.cpp) and the Compensator.
#pragma once

#include <string>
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

// The stored legacy table agrees with the projection of the model: what the
// two tables predict over the projection grid differs by at most 1e-6 mm
// (+ 1e-6 of the largest |dz|), and the projection figures match. False with
// a message otherwise (an edited file whose checksum was recomputed).
bool LegacyAgrees(const model::Model& m, const std::vector<ChannelRange>& envelope, double x_max_mm, double z_max_mm,
                  const LegacyTable& stored, std::string* why);

}  // namespace libfit::runtime::internal

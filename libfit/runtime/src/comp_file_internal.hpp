// Internal: shared by the loader (comp_file.cpp, comp_file_load.cpp) and the Compensator.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "libfit/runtime/comp_file.hpp"

namespace libfit::runtime::internal {

// Parses, checks and reads a compensation file (comp_file_load.cpp); fills
// *e (status, line, column, message) on failure.
LoadStatus LoadText(std::string_view text, CompFile* out, LoadError* e);

// Validates file content with an already pruned model (finite values,
// ranges, envelope coverage, monotonicity). Fills *e on failure.
LoadStatus ValidateContent(const model::Model& pruned, const CompFile& f, LoadError* e);

// 1 + sign d(dz)/dz >= kMinZSlope on a grid over the envelope (with a bound
// between z nodes): sign +1 for Eq. 9, -1 for the exact motor-z inverse.
LoadStatus CheckMonotone(const model::Model& m, const std::vector<ChannelRange>& env, double sign, LoadError* e);

// The stored legacy table is the model's projection, checked without a
// least-squares solve (legacy_residual.cpp): over the projection grid the
// least-squares correction of any single delta (LegacyResidual::correction_mm)
// changes dz by at most tol = 1e-6 mm + 1e-6 of the largest |dz|, and the
// stated rms / max / grid points are what the stored table leaves (within
// tol + 1e-6 relative). False with a message otherwise (an edited file whose
// checksum was recomputed).
bool LegacyAgrees(const model::Model& m, const std::vector<ChannelRange>& envelope, double x_max_mm, double z_max_mm,
                  const LegacyTable& stored, std::string* why);

}  // namespace libfit::runtime::internal

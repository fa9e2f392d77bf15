// Internal: shared by the writer/loader (comp_file.cpp) and the Compensator.
#pragma once

#include "libfit/runtime/comp_file.hpp"

namespace libfit::runtime::internal {

// Only compensable blocks, only the variables they use (z, x, theta first).
model::Model PruneModel(const model::Model& in);

// Validates file content with an already pruned model (finite values,
// ranges, envelope coverage, monotonicity). Fills *e on failure.
LoadStatus ValidateContent(const model::Model& pruned, const CompFile& f, LoadError* e);

}  // namespace libfit::runtime::internal

// The envelope grids (libfit/runtime/envelope_grid.hpp) under the internal
// names the runtime's own sources use.
#pragma once

#include "libfit/runtime/envelope_grid.hpp"

namespace libfit::runtime::internal {
using runtime::BuildGrid;
using runtime::FindRange;
using runtime::ForEachGridPoint;
using runtime::GridAxis;
using runtime::GridPoints;
using runtime::GridSizes;
using runtime::ThetaPeriodic;
}  // namespace libfit::runtime::internal

// The paper's 12-delta table of a compensation file (LegacyTable,
// comp_file.hpp) against its model, over the projection grid: the grid the
// offline projection (libfit/export/legacy.hpp ProjectToPaper) fits on, and
// the residual figures it states. The loader recomputes them from the stored
// table, with no least-squares solve, to refuse a table that is not the
// model's projection (docs/comp_file.md, "Legacy projection").
#pragma once

#include <array>
#include <vector>

#include "libfit/model/model.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "libfit/runtime/envelope_grid.hpp"

namespace libfit::runtime {

// Grid sizes of the projection (points per axis over the envelope).
inline constexpr int kLegacyGridZ = 21;
inline constexpr int kLegacyGridX = 21;
inline constexpr int kLegacyGridThetaFull = 72;  // every 5 deg over a full circle
inline constexpr int kLegacyGridChannel = 5;     // per extra channel (levels for indicators)
inline constexpr long kLegacyMaxGridPoints = 400000;

// The projection grid over the envelope (fewer channel levels when it would
// exceed kLegacyMaxGridPoints). Throws std::invalid_argument when the
// envelope lacks a model variable.
std::vector<GridAxis> LegacyGrid(const model::Model& model, const std::vector<ChannelRange>& envelope);

// Residual r = dz_model - dz_paper(delta) over LegacyGrid.
struct LegacyResidual {
  double rms_mm = 0.0;
  double max_abs_mm = 0.0;
  long grid_points = 0;
  double model_max_abs_mm = 0.0;  // largest |dz_model| on the grid (scale of tolerances)
  // Per paper regressor a_k = d dz_paper / d delta_k (k = 4 i + j): the
  // least-squares correction of delta_k alone, s_k = (a_k . r) / (a_k . a_k),
  // as the largest change it makes to dz on the grid, |s_k| max|a_k|, mm.
  // Zero at a least-squares optimum (first-order optimality: r is orthogonal
  // to every regressor), whatever solver found it; 0 for a regressor that
  // vanishes on the grid (a delta the envelope does not determine).
  std::array<double, 12> correction_mm{};
};

LegacyResidual EvaluateLegacyTable(const model::Model& model, const std::vector<ChannelRange>& envelope,
                                   double x_max_mm, double z_max_mm, const model::Deltas& delta_mm);

}  // namespace libfit::runtime

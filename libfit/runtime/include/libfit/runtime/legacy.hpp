// Projection of a general model onto the paper's 12-delta form (paper Eq.
// 5-8) for controllers that only implement the paper's formula, and its
// export as CSV or a C header (`deflect export`).
#pragma once

#include <string>
#include <vector>

#include "libfit/runtime/comp_file.hpp"

namespace libfit::runtime {

// Grid sizes of the projection (points per axis over the envelope).
inline constexpr int kLegacyGridZ = 21;
inline constexpr int kLegacyGridX = 21;
inline constexpr int kLegacyGridThetaFull = 72;  // every 5 deg over a full circle
inline constexpr int kLegacyGridChannel = 5;     // per extra channel (levels for indicators)
inline constexpr long kLegacyMaxGridPoints = 400000;

// Least squares over the grid: min sum (dz_model - dz_paper(delta))^2,
// 12x12 normal equations solved by a symmetric eigen-decomposition (minimum
// norm when the envelope does not determine every delta, e.g. x range 0).
// Throws std::invalid_argument when the envelope lacks a model variable.
LegacyTable ProjectToPaper(const model::Model& model, const std::vector<ChannelRange>& envelope,
                           double x_max_mm, double z_max_mm);

// "i,j,z_mm,theta_deg,delta_mm" rows (i = 1..3 z nodes, j = 1..4 theta nodes
// -90, 0, 90, 180) with '#' comment lines stating strokes and projection error.
std::string LegacyCsv(const CompFile& file);
// A C header defining DEFLECT_X_MAX_MM, DEFLECT_Z_MAX_MM and
// static const double deflect_delta_mm[3][4], with the same comments.
std::string LegacyCHeader(const CompFile& file);

}  // namespace libfit::runtime

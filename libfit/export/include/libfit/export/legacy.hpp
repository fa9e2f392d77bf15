// Projection of a general model onto the paper's 12-delta form (paper Eq.
// 5-8) for controllers that only implement the paper's formula, and its
// export as CSV or a C header (`deflect export`). Offline; the grid and the
// residual figures are the runtime's (libfit/runtime/legacy_residual.hpp),
// which the loader checks a stored table against.
#pragma once

#include <string>
#include <vector>

#include "libfit/runtime/comp_file.hpp"
#include "libfit/runtime/legacy_residual.hpp"

namespace libfit::exporter {

// Least squares over runtime::LegacyGrid: min sum (dz_model -
// dz_paper(delta))^2, 12x12 normal equations solved by a symmetric
// eigen-decomposition (minimum norm when the envelope does not determine
// every delta, e.g. x range 0). Throws std::invalid_argument when the
// envelope lacks a model variable.
runtime::LegacyTable ProjectToPaper(const model::Model& model, const std::vector<runtime::ChannelRange>& envelope,
                                    double x_max_mm, double z_max_mm);

// "i,j,z_mm,theta_deg,delta_mm" rows (i = 1..3 z nodes, j = 1..4 theta nodes
// -90, 0, 90, 180) with '#' comment lines stating strokes and projection error.
std::string LegacyCsv(const runtime::CompFile& file);
// A C header defining DEFLECT_X_MAX_MM, DEFLECT_Z_MAX_MM and
// static const double deflect_delta_mm[3][4], with the same comments.
std::string LegacyCHeader(const runtime::CompFile& file);

}  // namespace libfit::exporter

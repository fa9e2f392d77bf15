// Path error (paper Section 4.1, Table 2): distance of the TCP from the
// programmed LP/CP geometry, i.e. from the union of the segments' curves,
// measured in the xy plane.
#pragma once

#include <vector>

#include "libfit/interp/program.hpp"

namespace libfit::interp {

// Unsigned distance in mm to the nearest LP/CP segment; signed_mm (may be
// null) receives it with the side (+ left of travel) of that segment.
// Returns -1 when the program has no LP/CP segment. mask (may be null) picks segments.
double PathDistance(const std::vector<SegmentGeometry>& geometry, double x_mm, double y_mm,
                    double* signed_mm = nullptr, const std::vector<bool>* mask = nullptr) noexcept;

// Running statistics of the signed path error (Table 2: Emax, p-p, rms).
struct PathErrorStats {
  long samples = 0;
  double max_abs_mm = 0.0, min_signed_mm = 0.0, max_signed_mm = 0.0, sum_sq = 0.0;
  void Add(double signed_mm) noexcept;
  double PeakToPeak() const noexcept { return samples ? max_signed_mm - min_signed_mm : 0.0; }
  double Rms() const noexcept;
};

}  // namespace libfit::interp

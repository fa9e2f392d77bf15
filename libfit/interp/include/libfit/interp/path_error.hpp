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

// PathDistance for long programs: a bounding-box hierarchy over the LP/CP
// segments, identical geometry kept once (a repeated cycle is one cycle),
// searched nearest-first from the hinted segments. Same value as
// PathDistance (ties go to the lowest segment index) in about O(log n) a
// query, unless many distinct segments lie within the path error of the
// point. Builds at construction (allocates); queries allocate nothing.
class PathIndex {
 public:
  explicit PathIndex(const std::vector<SegmentGeometry>& geometry, const std::vector<bool>* mask = nullptr);
  // hint_a, hint_b: segments likely nearest (the moving ones), -1 for none.
  double Distance(double x_mm, double y_mm, double* signed_mm = nullptr, int hint_a = -1,
                  int hint_b = -1) const noexcept;

 private:
  struct Box {
    double x0, y0, x1, y1;
  };
  struct Node {
    Box box;
    int left = -1, right = -1;  // children (inner node)
    int first = 0, count = 0;   // segments order_[first, first + count) (leaf: count > 0)
  };
  static double BoxDistance(const Box& b, double x, double y) noexcept;
  std::vector<SegmentGeometry> segments_;  // distinct LP/CP geometry
  std::vector<int> index_;                 // original (lowest) index of each
  std::vector<int> unique_of_;             // original index -> distinct segment, -1 if none
  std::vector<Box> boxes_;
  std::vector<int> order_;                 // leaf ranges point here
  std::vector<Node> nodes_;
};

// Running statistics of the signed path error (Table 2: Emax, p-p, rms).
struct PathErrorStats {
  long samples = 0;
  double max_abs_mm = 0.0, min_signed_mm = 0.0, max_signed_mm = 0.0, sum_sq = 0.0;
  void Add(double signed_mm) noexcept;
  double PeakToPeak() const noexcept { return samples ? max_signed_mm - min_signed_mm : 0.0; }
  double Rms() const noexcept;
};

}  // namespace libfit::interp

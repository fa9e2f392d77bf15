// FIR moving-average acc/dec filters, exact in discrete time (paper Eq. 1, 3):
//   H(z) = (1/m) (1 - z^-m) / (1 - z^-1),  m = round(t_s / Ts) taps.
// First order = one moving average (trapezoidal velocity for a pulse input),
// second order = two cascaded (S-curve). Capacity is fixed by Reserve() at
// configuration; Reset() and Step() never allocate.
#pragma once

#include <array>
#include <vector>

namespace libfit::interp {

inline constexpr int kMaxFilterDims = 4;
inline constexpr int kMaxFilterStages = 2;

// y[n] = (1/m) sum_{j=0}^{m-1} x[n-j] over dims channels, ring buffer + running sum.
class MovingAverage {
 public:
  // Configuration time (allocates): room for up to max_taps taps of dims channels.
  void Reserve(int max_taps, int dims);
  // Sets m taps (1 <= m <= capacity) and zeroes the state; false if m is out of range.
  bool Reset(int taps) noexcept;
  void Step(const double* in, double* out) noexcept;
  int taps() const noexcept { return taps_; }
  int capacity() const noexcept { return cap_; }

 private:
  std::vector<double> buf_;
  int cap_ = 0, dims_ = 1, taps_ = 1, head_ = 0;
  std::array<double, kMaxFilterDims> sum_{};
};

// Tap counts of one filter: stages = filter order (1 or 2).
struct FilterShape {
  int stages = 1;
  std::array<int, kMaxFilterStages> taps{1, 1};
  // Samples the output keeps changing after a step of the input: sum (m_i - 1).
  int Settle() const noexcept;
  // Mean delay of a step through the filter in samples: sum (m_i - 1) / 2.
  double Lag() const noexcept;
};

// Cascade of FilterShape::stages moving averages over dims channels (the
// single-filter method filters joint increments with this).
class FirFilter {
 public:
  void Reserve(int max_taps, int dims);
  bool Reset(const FilterShape& shape) noexcept;
  void Step(const double* in, double* out) noexcept;
  const FilterShape& shape() const noexcept { return shape_; }

 private:
  std::array<MovingAverage, kMaxFilterStages> stage_;
  FilterShape shape_;
  int dims_ = 1;
};

// Scalar acc/dec filter with independent acceleration and deceleration:
// the input rate u[n] is split into its rising part u+ (running sum of the
// positive steps of u) and falling part u- (of the negative steps),
// u = u+ + u-; u+ goes through the acc filter, u- through the dec filter,
// y = H_acc(u+) + H_dec(u-). Both parts are linear time-invariant, so with
// acc == dec this is exactly one moving average of u. The sum of the
// output differs from the sum of the input by (Lag_dec - Lag_acc) * P, P the
// sum of the positive steps of u (see Generator in interpolator.cpp).
class AccDecFilter {
 public:
  void Reserve(int max_taps);
  bool Reset(const FilterShape& acc, const FilterShape& dec) noexcept;
  double Step(double u) noexcept;

 private:
  FirFilter acc_, dec_;
  double u_prev_ = 0.0, up_ = 0.0, down_ = 0.0;
};

}  // namespace libfit::interp

#include "libfit/interp/filter.hpp"

#include <algorithm>

namespace libfit::interp {

void MovingAverage::Reserve(int max_taps, int dims) {
  cap_ = std::max(1, max_taps);
  dims_ = std::clamp(dims, 1, kMaxFilterDims);
  buf_.assign(static_cast<std::size_t>(cap_) * dims_, 0.0);
  Reset(1);
}

bool MovingAverage::Reset(int taps) noexcept {
  if (taps < 1 || taps > cap_) return false;
  taps_ = taps;
  head_ = 0;
  std::fill(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(taps_) * dims_, 0.0);
  sum_.fill(0.0);
  return true;
}

void MovingAverage::Step(const double* in, double* out) noexcept {
  double* slot = buf_.data() + static_cast<std::ptrdiff_t>(head_) * dims_;
  const double inv = 1.0 / taps_;
  for (int d = 0; d < dims_; ++d) {
    sum_[d] += in[d] - slot[d];
    slot[d] = in[d];
    out[d] = sum_[d] * inv;
  }
  if (++head_ == taps_) head_ = 0;
}

int FilterShape::Settle() const noexcept {
  int s = 0;
  for (int i = 0; i < stages; ++i) s += taps[i] - 1;
  return s;
}

double FilterShape::Lag() const noexcept { return 0.5 * Settle(); }

void FirFilter::Reserve(int max_taps, int dims) {
  dims_ = std::clamp(dims, 1, kMaxFilterDims);
  for (auto& s : stage_) s.Reserve(max_taps, dims_);
}

bool FirFilter::Reset(const FilterShape& shape) noexcept {
  if (shape.stages < 1 || shape.stages > kMaxFilterStages) return false;
  for (int i = 0; i < shape.stages; ++i)
    if (!stage_[i].Reset(shape.taps[i])) return false;
  shape_ = shape;
  return true;
}

void FirFilter::Step(const double* in, double* out) noexcept {
  std::array<double, kMaxFilterDims> tmp{};
  const double* x = in;
  for (int i = 0; i < shape_.stages; ++i) {
    stage_[i].Step(x, tmp.data());
    x = tmp.data();
  }
  for (int d = 0; d < dims_; ++d) out[d] = tmp[d];
}

void AccDecFilter::Reserve(int max_taps) {
  acc_.Reserve(max_taps, 1);
  dec_.Reserve(max_taps, 1);
}

bool AccDecFilter::Reset(const FilterShape& acc, const FilterShape& dec) noexcept {
  u_prev_ = up_ = down_ = 0.0;
  return acc_.Reset(acc) && dec_.Reset(dec);
}

double AccDecFilter::Step(double u) noexcept {
  const double du = u - u_prev_;
  u_prev_ = u;
  if (du > 0.0) up_ += du; else down_ += du;
  double a = 0.0, d = 0.0;
  acc_.Step(&up_, &a);
  dec_.Step(&down_, &d);
  return a + d;
}

}  // namespace libfit::interp

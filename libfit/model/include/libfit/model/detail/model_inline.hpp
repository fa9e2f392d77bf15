// Not API: the inline definitions of model.hpp (included at its end), so the
// per-cycle Model::Evaluate reaches the block kernels without a call of its own.
#pragma once

#include <limits>

#include "libfit/model/detail/compiled.hpp"
#include "libfit/model/model.hpp"

namespace libfit::model {

// Inline (with Evaluate): the per-cycle call reaches the block kernels
// through one indirect call and no frame of its own.
inline double Model::EvaluateFixed(const double* in, double* J_dz_in, bool compensable_only) const noexcept {
  const int nv = num_variables();
  if (!detail::SlotsFinite(used_slots_, in, nv)) [[unlikely]] {
    if (J_dz_in)
      for (int k = 0; k < nv; ++k) J_dz_in[k] = std::numeric_limits<double>::quiet_NaN();
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double* T = tensor_.data();
  const detail::CompiledBlock* cb = compiled_.data();
  const detail::CompiledBlock* const end = cb + compiled_.size();
  const Block* b = blocks_.data();
  double dz = 0.0;
  if (J_dz_in) {
    detail::ZeroSmall(J_dz_in, nv);
    for (; cb != end; ++cb, ++b)
      if ((!compensable_only || b->compensable) && b->axis == kAxisSag) dz += cb->fixed_der(T + cb->tensor, *cb, *b, in, J_dz_in);
    return dz;
  }
  for (; cb != end; ++cb, ++b)
    if ((!compensable_only || b->compensable) && b->axis == kAxisSag) dz += cb->fixed_val(T + cb->tensor, *cb, *b, in, nullptr);
  return dz;
}

}  // namespace libfit::model

// Not API: the compiled per-cycle form of a Model (Model::Compile(), built in
// src/compile.cpp, kernels in src/kernels.cpp). Installed only because the
// inline Model::Evaluate (detail/model_inline.hpp) reads it; may change
// without notice.
#pragma once

#include "libfit/model/basis.hpp"

namespace libfit::model {

struct Block;

namespace detail {

// Compiled factor: monomials of t_f = (wrap(v) - shift) * mul, exponents
// lo..lo+n-1, dense tensor (z factor first when present, last fastest).
// A non-polynomial factor (Fourier, splines, indicator; at most one per
// block) is a "dot" axis: its basis values are evaluated and contracted
// directly (identity monomial matrix, t = v, mul = 1); it is the last axis.
struct CompiledFactor {
  int variable = 0;
  bool wrap = false;  // theta: WrapDeg first
  bool dot = false;   // values from the block's basis, not monomials
  double shift = 0.0, mul = 1.0;
  int lo = 0, n = 1;
  int mono = 0;    // offset in the model's monomial matrices of the size x n matrix
  int source = 0;  // index of the factor in the block
  // The monomial variable t = (wrap(v) - shift) * mul of this factor's slot.
  // Always inline: the large fixed kernels (kernels.cpp) would otherwise call it.
  [[gnu::always_inline]] double T(const double* in) const noexcept { return ((wrap ? WrapDeg(in[variable]) : in[variable]) - shift) * mul; }
};

struct CompiledBlock;
// Fixed-shape block evaluation (src/kernels.cpp) for blocks with <= 2
// contraction axes (T is N0 x N1): dz_b, and J_dz_in += its partials.
using FixedKernel = double (*)(const double* T, const CompiledBlock& cb, const Block& b, const double* in,
                               double* J_dz_in) noexcept;
// rows[r] = row r of T contracted along the last axis (Forward's z rows).
using FixedRows = void (*)(const double* T, double t1, const double* w, double* rows) noexcept;

struct CompiledBlock {
  bool ok = false;
  int nf = 0;
  bool z_first = false;  // factor 0 is the z factor
  CompiledFactor f[kMaxFactors];
  int tensor = 0, size = 0;  // offset/size in the model's tensor
  // Contraction axes: compiled axes with n > 1 or dot, in axis order.
  int ncax = 0;
  int cax[kMaxFactors] = {};
  FixedKernel fixed_val = nullptr, fixed_der = nullptr;  // null: generic nested Horner
  // The fixed kernels' axis order: the last contraction axis, the outer
  // one (N0 > 1), then the plain factors (copies of f[], contiguous).
  CompiledFactor fx[kMaxFactors];
  FixedRows fixed_rows = nullptr;  // z_first with 2 contraction axes
};

// Branch-free (runs every cycle): v - v is 0 for finite v, NaN for NaN and +-inf.
inline bool SlotsFinite(unsigned used_slots, const double* in, int nv) noexcept {
  double acc = 0.0;
  for (int k = 0; k < nv; ++k) {
    const double d = in[k] - in[k];
    acc += (used_slots >> k & 1u) != 0 ? d : 0.0;
  }
  return acc == 0.0;
}

// Zeroes J[0..n) with plain stores. GCC turns the obvious loop into a
// memset call, whose AVX-512 masked stores the blocks' J[k] += cannot
// store-forward from: that stall was 17 ns of a 31 ns paper-model Evaluate
// with Jacobian (AMD EPYC, runtime_bench). n is num_variables(): GCC's
// -Warray-bounds, inlining this at a caller's J[3], cannot know that.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Warray-bounds"
inline void ZeroSmall(double* J, int n) noexcept {
  switch (n) {
    case 8: J[7] = 0.0; [[fallthrough]];
    case 7: J[6] = 0.0; [[fallthrough]];
    case 6: J[5] = 0.0; [[fallthrough]];
    case 5: J[4] = 0.0; [[fallthrough]];
    case 4: J[3] = 0.0; [[fallthrough]];
    case 3: J[2] = 0.0; [[fallthrough]];
    case 2: J[1] = 0.0; [[fallthrough]];
    case 1: J[0] = 0.0; [[fallthrough]];
    case 0: return;
    default:
      for (int k = 0; k < n; ++k) J[k] = 0.0;
  }
}
#pragma GCC diagnostic pop

}  // namespace detail
}  // namespace libfit::model

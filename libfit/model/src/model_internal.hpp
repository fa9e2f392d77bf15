// Internal to libfit_model (src/): the evaluation helpers that the
// configuration/evaluate (model.cpp), forward (forward.cpp) and kernel
// (kernels.cpp) translation units share, inline so each keeps them inline.
#pragma once

#include <array>
#include <cmath>
#include <limits>

#include "libfit/model/detail/compiled.hpp"
#include "libfit/model/model.hpp"

namespace libfit::model::detail {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr int kMaxTensor = 256;   // bound on T (evaluation scratch per partial)
inline constexpr int kFixedMaxN0 = 4;    // fixed kernels' outer axis (z quadratic: 3, x cubic: 4)
inline constexpr int kFixedMaxN1 = 8;    // fixed kernels' last axis (paper sextic: 7)

// Picks cb's fixed kernels (kernels.cpp) from its shape; null when none fits.
void SelectFixedKernels(CompiledBlock* cb) noexcept;

// Internal linkage, one copy per translation unit (as when all of this was
// one file): GCC inlines and clones these as it did then.
namespace {

// ------------------------------------------------------------ generic path
using Values = std::array<std::array<double, kMaxBasisSize>, kMaxFactors>;

// Evaluates every factor of b at in (values, and derivatives when dv != null).
[[maybe_unused]] void EvalFactors(const Block& b, const double* in, Values& v, Values* dv) noexcept {
  for (size_t f = 0; f < b.factors.size(); ++f)
    b.factors[f].basis.Evaluate(in[b.factors[f].variable], v[f].data(), dv ? (*dv)[f].data() : nullptr);
}

// Visits every term of the tensor product (row-major, last factor fastest):
// fn(term index t, idx[0..nf)).
template <typename Fn>
void ForEachTerm(const Block& b, Fn&& fn) noexcept {
  const int nf = static_cast<int>(b.factors.size());
  std::array<int, kMaxFactors> idx{}, n{};
  for (int f = 0; f < nf; ++f) n[f] = b.factors[f].basis.size();
  for (int t = 0; t < b.size; ++t) {
    fn(t, idx);
    for (int f = nf - 1; f >= 0; --f) {
      if (++idx[f] < n[f]) break;
      idx[f] = 0;
    }
  }
}

// ------------------------------------------------------------ compiled form
// Contracts axes nf-1 .. first of the dense tensor T (dims n, last fastest)
// at t by Horner; when kDot the last axis is instead a dot product with the
// basis values w (derivatives dw). Leaves R = prod_{a<first} n_a values in
// val and, when der != null, der[a][0..R) = d/dt_a for each contracted axis
// a (the dot axis: d/dv). NL > 0: the innermost axis length as a constant.
// GCC 12 reports val[] as maybe-uninitialised: each val[r], r < R, is written
// by the innermost pass before any outer pass reads it (false positive).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
template <int NF, bool kDer, bool kDot, int NL>
inline void NestedHornerT(const double* T, const int* n, const double* t, int first, const double* w,
                          const double* dw, double* val, double (*der)[kMaxTensor]) noexcept {
  constexpr int nf = NF;
  int R = 1;
  for (int a = 0; a < nf - 1; ++a) R *= n[a];
  const int nl = NL > 0 ? NL : n[nf - 1];
  const double tl = t[nf - 1];
  for (int r = 0; r < R; ++r) {
    const double* c = T + r * nl;
    double f, df = 0.0;
    if constexpr (kDot) {
      f = 0.0;
      for (int i = 0; i < nl; ++i) {
        f += c[i] * w[i];
        if constexpr (kDer) df += c[i] * dw[i];
      }
    } else {
      f = c[nl - 1];
      for (int i = nl - 2; i >= 0; --i) {
        if constexpr (kDer) df = df * tl + f;
        f = f * tl + c[i];
      }
    }
    val[r] = f;
    if constexpr (kDer) der[nf - 1][r] = df;
  }
  for (int a = nf - 2; a >= first; --a) {
    const int na = n[a];
    const double ta = t[a];
    R /= na;
    if (na == 1) {
      if constexpr (kDer)
        for (int r = 0; r < R; ++r) der[a][r] = 0.0;  // n_a = 1: layout unchanged
      continue;
    }
    for (int r = 0; r < R; ++r) {  // in place: reads [r na, r na + na) >= r
      const double* c = val + r * na;
      double f = c[na - 1], df = 0.0;
      if constexpr (kDer) {
        for (int i = na - 2; i >= 0; --i) {
          df = df * ta + f;
          f = f * ta + c[i];
        }
        for (int g = a + 1; g < nf; ++g) {
          const double* d = der[g] + r * na;
          double h = d[na - 1];
          for (int i = na - 2; i >= 0; --i) h = h * ta + d[i];
          der[g][r] = h;
        }
        der[a][r] = df;
      } else {
        for (int i = na - 2; i >= 0; --i) f = f * ta + c[i];
      }
      val[r] = f;
    }
  }
}
#pragma GCC diagnostic pop

// Dispatch on the factor count and the innermost length so the loops unroll.
template <int NF, bool kDer, bool kDot>
inline void NestedHornerNL(const double* T, const int* n, const double* t, int first, const double* w,
                           const double* dw, double* val, double (*der)[kMaxTensor]) noexcept {
  switch (n[NF - 1]) {
    case 1: return NestedHornerT<NF, kDer, kDot, 1>(T, n, t, first, w, dw, val, der);
    case 2: return NestedHornerT<NF, kDer, kDot, 2>(T, n, t, first, w, dw, val, der);
    case 3: return NestedHornerT<NF, kDer, kDot, 3>(T, n, t, first, w, dw, val, der);
    case 4: return NestedHornerT<NF, kDer, kDot, 4>(T, n, t, first, w, dw, val, der);
    case 5: return NestedHornerT<NF, kDer, kDot, 5>(T, n, t, first, w, dw, val, der);
    case 6: return NestedHornerT<NF, kDer, kDot, 6>(T, n, t, first, w, dw, val, der);
    case 7: return NestedHornerT<NF, kDer, kDot, 7>(T, n, t, first, w, dw, val, der);
    default: return NestedHornerT<NF, kDer, kDot, 0>(T, n, t, first, w, dw, val, der);
  }
}

template <bool kDer, bool kDot>
inline void NestedHornerNF(const double* T, int nf, const int* n, const double* t, int first, const double* w,
                           const double* dw, double* val, double (*der)[kMaxTensor]) noexcept {
  switch (nf) {
    case 1: return NestedHornerNL<1, kDer, kDot>(T, n, t, first, w, dw, val, der);
    case 2: return NestedHornerNL<2, kDer, kDot>(T, n, t, first, w, dw, val, der);
    case 3: return NestedHornerNL<3, kDer, kDot>(T, n, t, first, w, dw, val, der);
    default: return NestedHornerNL<4, kDer, kDot>(T, n, t, first, w, dw, val, der);
  }
}

// der == null: values only. dot: the last axis is a dot axis (w, dw).
inline void NestedHorner(const double* T, int nf, const int* n, const double* t, int first, bool dot,
                         const double* w, const double* dw, double* val, double (*der)[kMaxTensor]) noexcept {
  if (der) {
    if (dot) return NestedHornerNF<true, true>(T, nf, n, t, first, w, dw, val, der);
    return NestedHornerNF<true, false>(T, nf, n, t, first, w, dw, val, der);
  }
  if (dot) return NestedHornerNF<false, true>(T, nf, n, t, first, w, dw, val, nullptr);
  return NestedHornerNF<false, false>(T, nf, n, t, first, w, dw, val, nullptr);
}

// t^lo and d(t^lo)/dt.
inline void PowLo(double t, int lo, double* p, double* dp) noexcept {
  double a = 1.0, b = 1.0;
  for (int i = 0; i < lo; ++i) {
    b = a;
    a *= t;
  }
  *p = a;
  *dp = lo == 0 ? 0.0 : lo * b;
}

inline void CompiledInputs(const CompiledBlock& cb, const Block& b, const double* in, int from, double* t, double* p,
                           double* dp, double* w, double* dw) noexcept {
  for (int a = from; a < cb.nf; ++a) {
    const CompiledFactor& cf = cb.f[a];
    if (cf.dot) {
      b.factors[static_cast<size_t>(cf.source)].basis.Evaluate(in[cf.variable], w, dw);
      t[a] = 0.0;
      p[a] = 1.0;
      dp[a] = 0.0;
      continue;
    }
    t[a] = cf.T(in);
    if (cf.lo == 0) {
      p[a] = 1.0;
      dp[a] = 0.0;
    } else {
      PowLo(t[a], cf.lo, &p[a], &dp[a]);
    }
  }
}

// H(t) = the contraction of T (the block's, in tensor) over every contraction axis; dH[a] (when
// dH != null) = dH/dt_a per compiled axis a (0 for plain axes).
inline double ContractBlock(const double* tensor, const CompiledBlock& cb, const double* t, const double* w,
                            const double* dw, double* dH) noexcept {
  const double* T = tensor + cb.tensor;
  if (dH)
    for (int a = 0; a < cb.nf; ++a) dH[a] = 0.0;
  if (cb.ncax == 0) return T[0];
  const int last = cb.cax[cb.ncax - 1];
  double tt[kMaxFactors];
  int nn[kMaxFactors];
  for (int i = 0; i < cb.ncax; ++i) {
    tt[i] = t[cb.cax[i]];
    nn[i] = cb.f[cb.cax[i]].n;
  }
  const bool dot = cb.f[last].dot;
  double val[kMaxTensor];
  if (!dH) {
    NestedHorner(T, cb.ncax, nn, tt, 0, dot, w, dw, val, nullptr);
    return val[0];
  }
  double der[kMaxFactors][kMaxTensor];
  NestedHorner(T, cb.ncax, nn, tt, 0, dot, w, dw, val, der);
  for (int i = 0; i < cb.ncax; ++i) dH[cb.cax[i]] = der[i][0];
  return val[0];
}

}  // namespace
}  // namespace libfit::model::detail

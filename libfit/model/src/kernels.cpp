// The fixed-shape block kernels of the compiled form: blocks with <= 2
// contraction axes, both lengths compile-time constants (Estrin along the
// last axis), reached through CompiledBlock's function pointers.
#include <array>
#include <utility>

#include "model_internal.hpp"

namespace libfit::model::detail {
namespace {

// The target has fused multiply-add (GCC contracts a * b + c into it).
#if defined(__FMA__) || defined(__ARM_FEATURE_FMA)
constexpr bool kHasFma = true;
#else
constexpr bool kHasFma = false;
#endif

// sum_i c[i] t^i by Estrin's scheme; tp = {t, t^2, t^4} (N <= 8). Level L
// pairs a[2i] + a[2i+1] t^(2^L); the recursion unrolls completely.
template <int N, int L = 0>
[[gnu::always_inline]] inline double Estrin(const double* c, const double* tp) noexcept {
  static_assert(N >= 1 && N <= 8 >> L);
  if constexpr (N == 1) {
    return c[0];
  } else {
    double a[(N + 1) / 2];
#pragma GCC unroll 4
    for (int i = 0; i < N / 2; ++i) a[i] = c[2 * i] + c[2 * i + 1] * tp[L];
    if constexpr (N % 2 != 0) a[N / 2] = c[N - 1];
    return Estrin<(N + 1) / 2, L + 1>(a, tp);
  }
}

// Fixed-shape rows for Forward: rows[r] = row r of T (N0 x N1) contracted
// along the last axis (Estrin in t1, or dot with w).
template <int N0, int N1, bool kDot>
void FixedRowsT(const double* T, double t1, const double* w, double* rows) noexcept {
  [[maybe_unused]] const double tp[3] = {t1, t1 * t1, t1 * t1 * (t1 * t1)};  // t, t^2, t^4
  for (int r = 0; r < N0; ++r) {
    const double* c = T + r * N1;
    double f;
    if constexpr (kDot) {
      f = 0.0;
      for (int i = 0; i < N1; ++i) f += c[i] * w[i];
    } else {
      f = Estrin<N1>(c, tp);
    }
    rows[r] = f;
  }
}


template <bool kDot, int... I>
constexpr std::array<FixedRows, sizeof...(I)> FixedRowsTable(std::integer_sequence<int, I...>) {
  return {&FixedRowsT<I / kFixedMaxN1 + 1, I % kFixedMaxN1 + 1, kDot>...};
}
using FixedSeq = std::make_integer_sequence<int, kFixedMaxN0 * kFixedMaxN1>;
constexpr std::array<FixedRows, kFixedMaxN0 * kFixedMaxN1> kFixedRows[2] = {FixedRowsTable<false>(FixedSeq{}),
                                                                              FixedRowsTable<true>(FixedSeq{})};

// Estrin with the derivative in t carried through the levels: *f = sum_i
// c[i] t^i, *df = d/dt; dc = d(c)/dt of this level's inputs (null at level
// 0: constants), dtp = d(tp)/dt.
template <int N, int L = 0>
[[gnu::always_inline]] inline void EstrinD(const double* c, const double* dc, const double* tp, const double* dtp,
                                           double* f, double* df) noexcept {
  if constexpr (N == 1) {
    *f = c[0];
    *df = L == 0 ? 0.0 : dc[0];
  } else {
    double a[(N + 1) / 2], da[(N + 1) / 2];
#pragma GCC unroll 4
    for (int i = 0; i < N / 2; ++i) {
      a[i] = c[2 * i] + c[2 * i + 1] * tp[L];
      if constexpr (L == 0)
        da[i] = c[2 * i + 1];
      else
        da[i] = dc[2 * i] + dc[2 * i + 1] * tp[L] + c[2 * i + 1] * dtp[L];
    }
    if constexpr (N % 2 != 0) {
      a[N / 2] = c[N - 1];
      da[N / 2] = L == 0 ? 0.0 : dc[N - 1];
    }
    EstrinD<(N + 1) / 2, L + 1>(a, da, tp, dtp, f, df);
  }
}

// The whole block with both contraction lengths compile-time constants, so
// the Horner loops unroll and t, H and its partials stay in registers (the
// paper block is x^2 times a 3 x 7 tensor: z by theta). N0 == 1: a single
// contraction axis (the last).
template <int NF, int N0, int N1, bool kDot, bool kDer>
double FixedBlock(const double* T, const CompiledBlock& cb, const Block& b, const double* in,
                         double* J_dz_in) noexcept {
  // cb.fx: [0] the last contraction axis, [1] the outer one when N0 > 1, then
  // the plain (single-power, t^lo) factors. Contraction axes have lo = 0
  // (PrepareCompiled), so they contribute H only.
  constexpr int kFirstPlain = N0 > 1 ? 2 : 1;
  double w[kDot ? kMaxBasisSize : 1], dw[kDot && kDer ? kMaxBasisSize : 1];
  double t1 = 0.0, t0 = 0.0;
  if constexpr (kDot) {
    const CompiledFactor& cf = cb.fx[0];
    b.factors[static_cast<size_t>(cf.source)].basis.Evaluate(in[cf.variable], w, kDer ? dw : nullptr);
  } else {
    t1 = cb.fx[0].T(in);
  }
  if constexpr (N0 > 1 && NF > 1) t0 = cb.fx[1].T(in);
  // Contract the outer axis first (its powers e_r = t0^r, de_r = r t0^(r-1)),
  // then one Horner along the last axis: three independent chains (H,
  // dH/dt0, dH/dt1), so the latency is one Horner of length N1.
  double e[N0], de[N0];
  e[0] = 1.0;
  de[0] = 0.0;
  for (int r = 1; r < N0; ++r) {
    e[r] = e[r - 1] * t0;
    de[r] = r * e[r - 1];
  }
  double c[N1];
  [[maybe_unused]] double cd[N1];
  for (int i = 0; i < N1; ++i) {
    double sc = T[i], sd = 0.0;
    for (int r = 1; r < N0; ++r) {
      sc += T[r * N1 + i] * e[r];
      if constexpr (kDer) sd += T[r * N1 + i] * de[r];
    }
    c[i] = sc;
    if constexpr (kDer) cd[i] = sd;
  }
  double H;
  [[maybe_unused]] double dH0 = 0.0, dH1 = 0.0;
  if constexpr (kDot) {
    H = 0.0;
    for (int i = 0; i < N1; ++i) {
      H += c[i] * w[i];
      if constexpr (kDer) {
        dH1 += c[i] * dw[i];
        dH0 += cd[i] * w[i];
      }
    }
  } else {
    // Along the last axis. Value only: Estrin, log2(N1) levels of
    // multiply-adds instead of Horner's N1 - 1 in a row (the control cycle
    // waits on that chain). With the Jacobian: Estrin carrying d/dt1
    // without FMA (a Horner step is then a multiply and an add, ~7 cycles);
    // with FMA one Horner step is a single fused op and its three chains
    // (H, dH/dt0, dH/dt1) measured faster than Estrin (runtime_bench,
    // -march=native).
    const double t2 = t1 * t1;
    const double tp[3] = {t1, t2, t2 * t2};  // t, t^2, t^4
    if constexpr (kDer && kHasFma) {
      H = c[N1 - 1];
      dH0 = cd[N1 - 1];
      for (int i = N1 - 2; i >= 0; --i) {
        dH1 = dH1 * t1 + H;
        dH0 = dH0 * t1 + cd[i];
        H = H * t1 + c[i];
      }
    } else if constexpr (kDer) {
      const double dtp[3] = {1.0, 2.0 * t1, 4.0 * t1 * t2};  // d(tp)/dt
      EstrinD<N1>(c, nullptr, tp, dtp, &H, &dH1);
      dH0 = Estrin<N1>(cd, tp);
    } else {
      H = Estrin<N1>(c, tp);
    }
  }
  // Plain factors: P = prod t_k^lo_k.
  constexpr int kPlain = NF > kFirstPlain ? NF - kFirstPlain : 0;
  [[maybe_unused]] double p[kPlain > 0 ? kPlain : 1], dp[kPlain > 0 ? kPlain : 1];
  double P = 1.0;
#pragma GCC unroll 4
  for (int k = 0; k < kPlain; ++k) {
    const CompiledFactor& cf = cb.fx[kFirstPlain + k];
    const double ta = cf.T(in);
    switch (cf.lo) {  // t^lo, d(t^lo)/dt
      case 0: p[k] = 1.0, dp[k] = 0.0; break;
      case 1: p[k] = ta, dp[k] = 1.0; break;
      case 2: p[k] = ta * ta, dp[k] = 2.0 * ta; break;
      default: PowLo(ta, cf.lo, &p[k], &dp[k]);
    }
    P *= p[k];
  }
  if constexpr (kDer) {
    // dt/dv = mul (wrap has unit slope; a dot axis has mul = 1)
    const double g1 = P * dH1 * cb.fx[0].mul;
    [[maybe_unused]] double g0 = 0.0;
    if constexpr (N0 > 1 && NF > 1) g0 = P * dH0 * cb.fx[1].mul;
    double gp[kPlain > 0 ? kPlain : 1];
#pragma GCC unroll 4
    for (int k = 0; k < kPlain; ++k) {
      double others = H;  // H prod_{j != k} p_j
#pragma GCC unroll 4
      for (int j = 0; j < kPlain; ++j)
        if (j != k) others *= p[j];
      gp[k] = others * dp[k] * cb.fx[kFirstPlain + k].mul;
    }
    J_dz_in[cb.fx[0].variable] += g1;
    if constexpr (N0 > 1 && NF > 1) J_dz_in[cb.fx[1].variable] += g0;
#pragma GCC unroll 4
    for (int k = 0; k < kPlain; ++k) J_dz_in[cb.fx[kFirstPlain + k].variable] += gp[k];
  }
  return P * H;
}

template <bool kDot, bool kDer, int... I>
constexpr std::array<FixedKernel, sizeof...(I)> FixedBlockTable(std::integer_sequence<int, I...>) {
  return {&FixedBlock<I / (kFixedMaxN0 * kFixedMaxN1) + 1, I / kFixedMaxN1 % kFixedMaxN0 + 1, I % kFixedMaxN1 + 1, kDot,
                     kDer>...};
}

template <int NF, bool kDer>
double FixedPlain(const double* T, const CompiledBlock& cb, const Block&, const double* in,
                         double* J_dz_in) noexcept {
  double p[NF], dp[NF];
  double P = T[0];
#pragma GCC unroll 4
  for (int k = 0; k < NF; ++k) {
    const CompiledFactor& cf = cb.fx[k];
    const double t = cf.T(in);
    PowLo(t, cf.lo, &p[k], &dp[k]);
    P *= p[k];
  }
  if constexpr (kDer) {
    double g[NF];
#pragma GCC unroll 4
    for (int k = 0; k < NF; ++k) {
      double others = T[0];
#pragma GCC unroll 4
      for (int j = 0; j < NF; ++j)
        if (j != k) others *= p[j];
      g[k] = others * dp[k] * cb.fx[k].mul;
    }
#pragma GCC unroll 4
    for (int k = 0; k < NF; ++k) J_dz_in[cb.fx[k].variable] += g[k];
  }
  return P;
}

}  // namespace

void SelectFixedKernels(CompiledBlock* cb) noexcept {
  // [dot][der]
  using BlockSeq = std::make_integer_sequence<int, kMaxFactors * kFixedMaxN0 * kFixedMaxN1>;
  static constexpr std::array<FixedKernel, kMaxFactors * kFixedMaxN0 * kFixedMaxN1> kFixedKernels[2][2] = {
      {FixedBlockTable<false, false>(BlockSeq{}), FixedBlockTable<false, true>(BlockSeq{})},
      {FixedBlockTable<true, false>(BlockSeq{}), FixedBlockTable<true, true>(BlockSeq{})}};
  cb->fixed_val = cb->fixed_der = nullptr;
  cb->fixed_rows = nullptr;
  if (cb->ncax == 0) {  // a product of single powers
    static constexpr FixedKernel kPlain[kMaxFactors][2] = {{&FixedPlain<1, false>, &FixedPlain<1, true>},
                                                           {&FixedPlain<2, false>, &FixedPlain<2, true>},
                                                           {&FixedPlain<3, false>, &FixedPlain<3, true>},
                                                           {&FixedPlain<4, false>, &FixedPlain<4, true>}};
    for (int a = 0; a < cb->nf; ++a) cb->fx[a] = cb->f[a];
    cb->fixed_val = kPlain[cb->nf - 1][0];
    cb->fixed_der = kPlain[cb->nf - 1][1];
    return;
  }
  if (cb->ncax > 2) return;
  const int n0 = cb->ncax == 2 ? cb->f[cb->cax[0]].n : 1;
  const CompiledFactor& last = cb->f[cb->cax[cb->ncax - 1]];
  const int n1 = last.n;
  if (n0 > kFixedMaxN0 || n1 > kFixedMaxN1) return;
  const int i = (n0 - 1) * kFixedMaxN1 + (n1 - 1);
  const int k = (cb->nf - 1) * kFixedMaxN0 * kFixedMaxN1 + i;
  const int dot = last.dot ? 1 : 0;
  int at = 0;
  cb->fx[at++] = last;
  if (cb->ncax == 2) cb->fx[at++] = cb->f[cb->cax[0]];
  for (int a = 0; a < cb->nf; ++a)
    if (a != cb->cax[0] && a != cb->cax[cb->ncax - 1]) cb->fx[at++] = cb->f[a];
  cb->fixed_val = kFixedKernels[dot][0][static_cast<size_t>(k)];
  cb->fixed_der = kFixedKernels[dot][1][static_cast<size_t>(k)];
  // Forward keeps z symbolic: rows over z when z is the outer contraction axis.
  if (cb->ncax == 2 && cb->z_first && cb->cax[0] == 0) cb->fixed_rows = kFixedRows[dot][static_cast<size_t>(i)];
}

}  // namespace libfit::model::detail

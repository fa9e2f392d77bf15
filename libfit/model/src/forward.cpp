// Forward kinematics and the exact inverse (paper Section 3.2, Eq. 9-17):
// the quadratic root for models quadratic in z (generic, compiled and
// fixed-kernel forms) and the safeguarded Newton iteration otherwise.
#include <array>
#include <cmath>

#include "libfit/model/model.hpp"
#include "model_internal.hpp"

namespace libfit::model {
using detail::CompiledBlock;
using detail::CompiledFactor;
using detail::EvalFactors;
using detail::ForEachTerm;
using detail::kMaxTensor;
using detail::kNaN;
using detail::PowLo;
using detail::Values;

namespace {

// Forward bracket: start at z' -+ (|dz(z')| + 1 mm), double at most this often.
constexpr int kMaxBracketExpansions = 8;

// z' = z_r + a z_r^2 + b z_r + c: A = a, B = 1 + b, C = c - z'.
ForwardResult SolveQuadratic(double a, double b, double c, double zc) noexcept {
  const double A = a, B = 1.0 + b, C = c - zc;
  if (!std::isfinite(A) || !std::isfinite(B) || !std::isfinite(C)) return {ForwardStatus::kNonFinite, kNaN, 1};
  const double det = B * B - 4.0 * A * C;
  if (!(B > 0.0) || !(det >= 0.0)) return {ForwardStatus::kNotInvertible, kNaN, 1};
  const double z_r = -2.0 * C / (B + std::sqrt(det));
  if (!std::isfinite(z_r)) return {ForwardStatus::kNonFinite, kNaN, 1};
  const double slope = 1.0 + 2.0 * a * z_r + b;  // dz'/dz_r at the root (= sqrt(Det))
  if (!(slope > 0.0)) return {ForwardStatus::kNotInvertible, z_r, 1};
  return {ForwardStatus::kOk, z_r, 1};
}

// a[0..2] (powers of z) += q t^power, t = m (z - s), power <= 2 (QuadraticInZ).
inline void AddZPower(double q, int power, double m, double s, double* a) noexcept {
  switch (power) {
    case 0: a[0] += q; break;
    case 1:
      a[1] += q * m;
      a[0] -= q * m * s;
      break;
    default: {
      const double m2 = m * m;
      a[2] += q * m2;
      a[1] -= 2.0 * q * m2 * s;
      a[0] += q * m2 * s * s;
    }
  }
}

}  // namespace

ForwardResult Model::Forward(const double* in) const noexcept { return Solve(in, 1.0); }

ForwardResult Model::SolveMotorZ(const double* in) const noexcept { return Solve(in, -1.0); }

// in[kSlotZ] = z + sign dz(z), solved for z.
ForwardResult Model::Solve(const double* in, double sign) const noexcept {
  if (!UsedInputsFinite(in) || !std::isfinite(in[kSlotZ])) return {ForwardStatus::kNonFinite, kNaN, 0};
  if (quadratic_in_z_ && forward_fixed_ && !dirty_) return ForwardFixed(in, sign);
  if (quadratic_in_z_ && all_compiled_ && !dirty_) return ForwardCompiled(in, sign);
  return quadratic_in_z_ ? ForwardQuadratic(in, sign) : ForwardBracketed(in, sign);
}

ForwardResult Model::ForwardGeneric(const double* in) const noexcept {
  if (!UsedInputsFinite(in) || !std::isfinite(in[kSlotZ])) return {ForwardStatus::kNonFinite, kNaN, 0};
  return quadratic_in_z_ ? ForwardQuadratic(in, 1.0) : ForwardBracketed(in, 1.0);
}

// dz(z) = a z^2 + b z + c (Eq. 9-10): A = a, B = 1 + b, C = c - z'. The root
// with positive slope dz'/dz_r = 2 A z_r + B = sqrt(Det) is
// z_r = -2 C / (B + sqrt(Det)), which is also exact as A -> 0 (Eq. 16 is its
// limit), so the paper's A ~ 0 branch (Eq. 17) is not needed.
ForwardResult Model::ForwardQuadratic(const double* in, double sign) const noexcept {
  double a = 0.0, b = 0.0, c = 0.0;
  Values v;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const Block& blk = blocks_[bi];
    if (blk.axis != kAxisSag) continue;
    const int nf = static_cast<int>(blk.factors.size());
    const int zf = z_factor_[bi];
    EvalFactors(blk, in, v, nullptr);  // the z factor's values are not used
    const double* coef = coeffs_.data() + blk.offset;
    const double* zp = z_poly_.data() + z_poly_offset_[bi];
    ForEachTerm(blk, [&](int t, const std::array<int, kMaxFactors>& idx) {
      if (coef[t] == 0.0) return;
      double p = coef[t];
      for (int f = 0; f < nf; ++f)
        if (f != zf) p *= v[f][idx[f]];
      if (zf < 0) {
        c += p;
      } else {
        const double* q = zp + 3 * idx[zf];
        c += p * q[0];
        b += p * q[1];
        a += p * q[2];
      }
    });
  }
  return SolveQuadratic(sign * a, sign * b, sign * c, in[kSlotZ]);
}

// Safeguarded Newton on g(z) = z + dz(z) - z' inside a bracket [lo, hi] with
// g(lo) <= 0 <= g(hi). A step is Newton only if it lands strictly inside the
// bracket and the previous step at least halved the bracket; otherwise it
// bisects. After a Newton step a probe on the far side of the estimated root
// (z - 2 g/g') closes the bracket around it, so Newton's convergence shows up
// as bracket shrinkage. Hence no two consecutive steps fail to halve the
// bracket: after n steps its width is <= W0 / 2^floor(n/2), and it reaches
// kForwardTolMm within 2 ceil(log2(W0 / kForwardTolMm)) steps (<=
// kMaxForwardIterations for W0 <= 2^50 kForwardTolMm ~ 11 m; each step
// evaluates dz at most twice). Converged also when the Newton correction
// |g/g'| is below kForwardTolMm / 2.
ForwardResult Model::ForwardBracketed(const double* in, double sign) const noexcept {
  const int nv = num_variables();
  std::array<double, kMaxVariables> x{}, J{};
  for (int k = 0; k < nv; ++k) x[k] = in[k];
  const double zc = in[kSlotZ];
  auto g = [&](double z, double* dg) noexcept {
    x[kSlotZ] = z;
    const double dz = sign * Evaluate(x.data(), J.data());
    if (dg) *dg = 1.0 + sign * J[kSlotZ];
    return z + dz - zc;
  };

  double dg = 0.0;
  double gz = g(zc, &dg);
  if (!std::isfinite(gz) || !std::isfinite(dg)) return {ForwardStatus::kNonFinite, kNaN, 0};
  const double h0 = std::abs(gz) + 1.0;  // |dz(z')| + 1 mm
  double lo = zc - h0, hi = zc + h0, glo = g(lo, nullptr), ghi = g(hi, nullptr);
  for (int e = 1; e <= kMaxBracketExpansions && glo > 0.0; ++e) glo = g(lo = zc - h0 * std::ldexp(1.0, e), nullptr);
  for (int e = 1; e <= kMaxBracketExpansions && ghi < 0.0; ++e) ghi = g(hi = zc + h0 * std::ldexp(1.0, e), nullptr);
  if (!std::isfinite(glo) || !std::isfinite(ghi)) return {ForwardStatus::kNonFinite, kNaN, 0};
  if (glo > 0.0 || ghi < 0.0) return {ForwardStatus::kNotInvertible, kNaN, 0};

  double z = zc;
  if (gz < 0.0) lo = z; else hi = z;  // z' itself splits the bracket
  double width_before = hi - lo;
  bool last_halved = true;
  int it = 0;
  bool converged = gz == 0.0;
  while (!converged && it < kMaxForwardIterations) {
    ++it;
    const double zn = dg > 0.0 ? z - gz / dg : kNaN;
    if (dg > 0.0 && std::abs(zn - z) <= 0.5 * kForwardTolMm && zn >= lo && zn <= hi) {
      z = zn;
      converged = true;
      break;
    }
    const bool newton = dg > 0.0 && zn > lo && zn < hi && last_halved;
    z = newton ? zn : 0.5 * (lo + hi);
    gz = g(z, &dg);
    if (!std::isfinite(gz) || !std::isfinite(dg)) return {ForwardStatus::kNonFinite, kNaN, it};
    if (gz == 0.0) {
      converged = true;
      break;
    }
    if (gz < 0.0) lo = z; else hi = z;
    if (newton && dg > 0.0) {
      const double zp = z - 2.0 * gz / dg;  // beyond the estimated root
      if (zp > lo && zp < hi) {
        double dgp = 0.0;
        const double gp = g(zp, &dgp);
        if (!std::isfinite(gp) || !std::isfinite(dgp)) return {ForwardStatus::kNonFinite, kNaN, it};
        if (gp < 0.0) lo = zp; else hi = zp;
        if ((gp < 0.0) == (gz < 0.0)) {  // same side, closer to the root: continue from there
          z = zp;
          gz = gp;
          dg = dgp;
        }
      }
    }
    const double width = hi - lo;
    last_halved = width <= 0.5 * width_before;
    width_before = width;
    if (width <= kForwardTolMm) {
      z = 0.5 * (lo + hi);
      converged = true;
    }
  }
  if (!converged) return {ForwardStatus::kNotConverged, z, it};
  gz = g(z, &dg);
  if (!std::isfinite(gz) || !std::isfinite(dg)) return {ForwardStatus::kNonFinite, kNaN, it};
  if (!(dg > 0.0)) return {ForwardStatus::kNotInvertible, z, it};
  return {ForwardStatus::kOk, z, it};
}

// Forward through the fixed kernels: a z-free block adds its value to c; a
// block with z as the outer contraction axis (lo = 0, n_z <= 3) gives its z
// rows, P times the last axis contracted, expanded from t = m (z - s) to z.
ForwardResult Model::ForwardFixed(const double* in, double sign) const noexcept {
  double a[3] = {0.0, 0.0, 0.0};  // dz = a[2] z^2 + a[1] z + a[0]
  const double* T = tensor_.data();
  for (size_t bi = 0; bi < compiled_.size(); ++bi) {
    const CompiledBlock& cb = compiled_[bi];
    if (blocks_[bi].axis != kAxisSag) continue;
    if (z_factor_[bi] < 0) {
      a[0] += cb.fixed_val(T + cb.tensor, cb, blocks_[bi], in, nullptr);
      continue;
    }
    // z the outer of two contraction axes (fixed_rows), or the only one (rows = T).
    const bool two = cb.fixed_rows != nullptr;
    double rows[detail::kFixedMaxN0];
    if (two) {
      const CompiledFactor& last = cb.fx[0];
      double w[kMaxBasisSize];
      double t1 = 0.0;
      if (last.dot)
        blocks_[bi].factors[static_cast<size_t>(last.source)].basis.Evaluate(in[last.variable], w, nullptr);
      else
        t1 = last.T(in);
      cb.fixed_rows(T + cb.tensor, t1, w, rows);
    } else {
      for (int i = 0; i < cb.size; ++i) rows[i] = T[cb.tensor + i];
    }
    double P = 1.0;
    for (int k = two ? 2 : 1; k < cb.nf; ++k) {
      const CompiledFactor& cf = cb.fx[k];
      const double t = cf.T(in);
      double p, dp;
      PowLo(t, cf.lo, &p, &dp);
      P *= p;
    }
    const CompiledFactor& zf = cb.fx[two ? 1 : 0];
    for (int i = 0; i < zf.n; ++i) AddZPower(P * rows[i], zf.lo + i, zf.mul, zf.shift, a);
  }
  return SolveQuadratic(sign * a[2], sign * a[1], sign * a[0], in[kSlotZ]);
}

ForwardResult Model::ForwardCompiled(const double* in, double sign) const noexcept {
  // dz = a[2] z^2 + a[1] z + a[0] summed over blocks; per block the z
  // polynomial in t = (z - shift) mul is expanded to powers of z.
  double a[3] = {0.0, 0.0, 0.0};
  double val[kMaxTensor];
  for (size_t bi = 0; bi < compiled_.size(); ++bi) {
    const CompiledBlock& cb = compiled_[bi];
    if (blocks_[bi].axis != kAxisSag) continue;
    const int nf = cb.nf;
    double t[kMaxFactors] = {}, p[kMaxFactors], dp[kMaxFactors], w[kMaxBasisSize];
    const int from = cb.z_first ? 1 : 0;  // z stays symbolic
    detail::CompiledInputs(cb, blocks_[bi], in, from, t, p, dp, w, nullptr);
    double P = 1.0;
    for (int a = from; a < nf; ++a) P *= p[a];
    // z (axis 0 when z_first) leads the contraction axes when n_z > 1.
    const bool z_axis = cb.z_first && cb.f[0].n > 1;
    if (!z_axis) {
      val[0] = detail::ContractBlock(tensor_.data(), cb, t, w, nullptr, nullptr);
    } else if (cb.ncax == 1) {
      const double* T = tensor_.data() + cb.tensor;
      for (int i = 0; i < cb.size; ++i) val[i] = T[i];
    } else if (cb.fixed_rows != nullptr) {
      cb.fixed_rows(tensor_.data() + cb.tensor, t[cb.cax[1]], w, val);
    } else {
      double tt[kMaxFactors];
      int nn[kMaxFactors];
      for (int i = 0; i < cb.ncax; ++i) {
        tt[i] = t[cb.cax[i]];
        nn[i] = cb.f[cb.cax[i]].n;
      }
      detail::NestedHorner(tensor_.data() + cb.tensor, cb.ncax, nn, tt, 1, cb.f[cb.cax[cb.ncax - 1]].dot, w, nullptr, val,
                   nullptr);
    }
    if (!cb.z_first) {
      a[0] += P * val[0];
      continue;
    }
    for (int i = 0; i < cb.f[0].n; ++i) AddZPower(P * val[i], cb.f[0].lo + i, cb.f[0].mul, cb.f[0].shift, a);
  }
  return SolveQuadratic(sign * a[2], sign * a[1], sign * a[0], in[kSlotZ]);
}

}  // namespace libfit::model

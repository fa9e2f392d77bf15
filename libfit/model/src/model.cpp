#include "libfit/model/model.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace libfit::model {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Forward bracket: start at z' -+ (|dz(z')| + 1 mm), double at most this often.
constexpr int kMaxBracketExpansions = 8;

using Values = std::array<std::array<double, kMaxBasisSize>, kMaxFactors>;

// Evaluates every factor of b at in (values, and derivatives when dv != null).
void EvalFactors(const Block& b, const double* in, Values& v, Values* dv) noexcept {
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

}  // namespace

const char* ToString(ForwardStatus status) noexcept {
  switch (status) {
    case ForwardStatus::kOk: return "ok";
    case ForwardStatus::kNonFinite: return "non_finite";
    case ForwardStatus::kNotInvertible: return "not_invertible";
    case ForwardStatus::kNotConverged: return "not_converged";
  }
  return "unknown";
}

Model::Model(std::vector<std::string> variables) : variables_(std::move(variables)) {
  if (variables_.size() < 3 || variables_[0] != "z_mm" || variables_[1] != "x_mm" || variables_[2] != "theta_deg")
    throw std::invalid_argument("model: the first variables must be z_mm, x_mm, theta_deg");
  if (static_cast<int>(variables_.size()) > kMaxVariables)
    throw std::invalid_argument("model: at most " + std::to_string(kMaxVariables) + " variables");
  for (size_t i = 0; i < variables_.size(); ++i)
    for (size_t j = 0; j < i; ++j)
      if (variables_[i] == variables_[j]) throw std::invalid_argument("model: duplicate variable " + variables_[i]);
}

int Model::FindVariable(const std::string& name) const noexcept {
  for (size_t i = 0; i < variables_.size(); ++i)
    if (variables_[i] == name) return static_cast<int>(i);
  return -1;
}

int Model::AddVariable(const std::string& name) {
  const int k = FindVariable(name);
  if (k >= 0) return k;
  if (name.empty()) throw std::invalid_argument("model: empty variable name");
  if (num_variables() >= kMaxVariables)
    throw std::invalid_argument("model: at most " + std::to_string(kMaxVariables) + " variables");
  variables_.push_back(name);
  return num_variables() - 1;
}

int Model::AddBlock(Block block) {
  const int nf = static_cast<int>(block.factors.size());
  if (nf < 1 || nf > kMaxFactors)
    throw std::invalid_argument("model block '" + block.name + "': needs 1.." + std::to_string(kMaxFactors) + " factors");
  long long size = 1;
  int z_factors = 0, zf = -1;
  bool quadratic = true;
  for (int f = 0; f < nf; ++f) {
    const Factor& fac = block.factors[f];
    if (fac.variable < 0 || fac.variable >= num_variables())
      throw std::invalid_argument("model block '" + block.name + "': factor variable slot out of range");
    if (fac.basis.size() < 1 || fac.basis.size() > kMaxBasisSize)
      throw std::invalid_argument("model block '" + block.name + "': empty or oversized basis");
    size *= fac.basis.size();
    if (fac.variable == kSlotZ) {
      ++z_factors;
      zf = f;
      if (!fac.basis.IsQuadraticPolynomial()) quadratic = false;
    }
  }
  if (size > (1 << 20)) throw std::invalid_argument("model block '" + block.name + "': too many coefficients");
  if (z_factors > 1) quadratic = false;  // a product of z polynomials may exceed degree 2
  block.offset = num_coefficients();
  block.size = static_cast<int>(size);
  for (const Factor& fac : block.factors) used_slots_ |= 1u << fac.variable;
  z_factor_.push_back(z_factors == 1 ? zf : -1);
  z_poly_offset_.push_back(static_cast<int>(z_poly_.size()));
  if (z_factors == 1 && quadratic) {
    const Basis& zb = block.factors[zf].basis;
    const size_t at = z_poly_.size();
    z_poly_.resize(at + 3 * zb.size());
    zb.QuadraticCoefficients(z_poly_.data() + at);
  }
  quadratic_in_z_ = quadratic_in_z_ && quadratic;
  coeffs_.resize(coeffs_.size() + block.size, 0.0);
  blocks_.push_back(std::move(block));
  return static_cast<int>(blocks_.size()) - 1;
}

bool Model::UsedInputsFinite(const double* in) const noexcept {
  for (int k = 0; k < num_variables(); ++k)
    if ((used_slots_ >> k & 1u) && !std::isfinite(in[k])) return false;
  return true;
}

double Model::EvaluateMasked(const double* in, double* J_dz_in, bool compensable_only) const noexcept {
  const int nv = num_variables();
  if (J_dz_in)
    for (int k = 0; k < nv; ++k) J_dz_in[k] = 0.0;
  if (!UsedInputsFinite(in)) {
    if (J_dz_in)
      for (int k = 0; k < nv; ++k) J_dz_in[k] = kNaN;
    return kNaN;
  }
  double dz = 0.0;
  Values v, dv;
  for (const Block& b : blocks_) {
    if (compensable_only && !b.compensable) continue;
    const int nf = static_cast<int>(b.factors.size());
    EvalFactors(b, in, v, J_dz_in ? &dv : nullptr);
    const double* c = coeffs_.data() + b.offset;
    std::array<double, kMaxFactors> g{};  // d(block)/d(factor f's variable)
    ForEachTerm(b, [&](int t, const std::array<int, kMaxFactors>& idx) {
      if (c[t] == 0.0) return;
      // prefix/suffix products of the factor values (nf <= 4)
      std::array<double, kMaxFactors + 1> pre, suf;
      pre[0] = 1.0;
      for (int f = 0; f < nf; ++f) pre[f + 1] = pre[f] * v[f][idx[f]];
      dz += c[t] * pre[nf];
      if (!J_dz_in) return;
      suf[nf] = 1.0;
      for (int f = nf - 1; f >= 0; --f) suf[f] = suf[f + 1] * v[f][idx[f]];
      for (int f = 0; f < nf; ++f) g[f] += c[t] * pre[f] * dv[f][idx[f]] * suf[f + 1];
    });
    if (J_dz_in)
      for (int f = 0; f < nf; ++f) J_dz_in[b.factors[f].variable] += g[f];
  }
  return dz;
}

double Model::Evaluate(const double* in, double* J_dz_in) const noexcept { return EvaluateMasked(in, J_dz_in, false); }

double Model::EvaluateCompensable(const double* in, double* J_dz_in) const noexcept {
  return EvaluateMasked(in, J_dz_in, true);
}

void Model::DesignRow(const double* in, double* row, const bool* block_mask) const noexcept {
  Values v;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const Block& b = blocks_[bi];
    double* r = row + b.offset;
    if (block_mask && !block_mask[bi]) {
      for (int t = 0; t < b.size; ++t) r[t] = 0.0;
      continue;
    }
    EvalFactors(b, in, v, nullptr);
    const int nf = static_cast<int>(b.factors.size());
    ForEachTerm(b, [&](int t, const std::array<int, kMaxFactors>& idx) {
      double p = 1.0;
      for (int f = 0; f < nf; ++f) p *= v[f][idx[f]];
      r[t] = p;
    });
  }
}

ForwardResult Model::Forward(const double* in) const noexcept {
  if (!UsedInputsFinite(in) || !std::isfinite(in[kSlotZ])) return {ForwardStatus::kNonFinite, kNaN, 0};
  return quadratic_in_z_ ? ForwardQuadratic(in) : ForwardBracketed(in);
}

// dz(z) = a z^2 + b z + c (Eq. 9-10): A = a, B = 1 + b, C = c - z'. The root
// with positive slope dz'/dz_r = 2 A z_r + B = sqrt(Det) is
// z_r = -2 C / (B + sqrt(Det)), which is also exact as A -> 0 (Eq. 16 is its
// limit), so the paper's A ~ 0 branch (Eq. 17) is not needed.
ForwardResult Model::ForwardQuadratic(const double* in) const noexcept {
  double a = 0.0, b = 0.0, c = 0.0;
  Values v;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const Block& blk = blocks_[bi];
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
  const double A = a, B = 1.0 + b, C = c - in[kSlotZ];
  if (!std::isfinite(A) || !std::isfinite(B) || !std::isfinite(C)) return {ForwardStatus::kNonFinite, kNaN, 1};
  const double det = B * B - 4.0 * A * C;
  if (!(B > 0.0) || !(det >= 0.0)) return {ForwardStatus::kNotInvertible, kNaN, 1};
  const double z_r = -2.0 * C / (B + std::sqrt(det));
  if (!std::isfinite(z_r)) return {ForwardStatus::kNonFinite, kNaN, 1};
  const double slope = 1.0 + 2.0 * a * z_r + b;  // dz'/dz_r at the root (= sqrt(Det))
  if (!(slope > 0.0)) return {ForwardStatus::kNotInvertible, z_r, 1};
  return {ForwardStatus::kOk, z_r, 1};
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
ForwardResult Model::ForwardBracketed(const double* in) const noexcept {
  const int nv = num_variables();
  std::array<double, kMaxVariables> x{}, J{};
  for (int k = 0; k < nv; ++k) x[k] = in[k];
  const double zc = in[kSlotZ];
  auto g = [&](double z, double* dg) noexcept {
    x[kSlotZ] = z;
    const double dz = Evaluate(x.data(), J.data());
    if (dg) *dg = 1.0 + J[kSlotZ];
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

}  // namespace libfit::model

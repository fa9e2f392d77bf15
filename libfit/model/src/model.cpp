#include "libfit/model/model.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "libfit/model/paper.hpp"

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
  PrepareCompiled(block);
  blocks_.push_back(std::move(block));
  dirty_ = true;
  return static_cast<int>(blocks_.size()) - 1;
}

bool Model::UsedInputsFinite(const double* in) const noexcept {
  for (int k = 0; k < num_variables(); ++k)
    if ((used_slots_ >> k & 1u) && !std::isfinite(in[k])) return false;
  return true;
}

double Model::EvaluateMasked(const double* in, double* J_dz_in, bool compensable_only, bool generic) const noexcept {
  const int nv = num_variables();
  if (J_dz_in)
    for (int k = 0; k < nv; ++k) J_dz_in[k] = 0.0;
  const bool use_compiled = !generic && !dirty_;
  if (use_compiled && all_compiled_) {
    // Polynomials carry NaN/inf through; check the inputs only when the result is not finite.
    double dz = 0.0;
    for (size_t bi = 0; bi < blocks_.size(); ++bi)
      if (!compensable_only || blocks_[bi].compensable) dz += EvaluateCompiledBlock(compiled_[bi], in, J_dz_in);
    bool finite = std::isfinite(dz);
    if (J_dz_in)
      for (int k = 0; k < nv; ++k) finite = finite && std::isfinite(J_dz_in[k]);
    if (finite || UsedInputsFinite(in)) return dz;
    if (J_dz_in)
      for (int k = 0; k < nv; ++k) J_dz_in[k] = kNaN;
    return kNaN;
  }
  if (!UsedInputsFinite(in)) {
    if (J_dz_in)
      for (int k = 0; k < nv; ++k) J_dz_in[k] = kNaN;
    return kNaN;
  }
  double dz = 0.0;
  Values v, dv;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const Block& b = blocks_[bi];
    if (compensable_only && !b.compensable) continue;
    if (use_compiled && compiled_[bi].ok) {
      dz += EvaluateCompiledBlock(compiled_[bi], in, J_dz_in);
      continue;
    }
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

double Model::Evaluate(const double* in, double* J_dz_in) const noexcept {
  return EvaluateMasked(in, J_dz_in, false, false);
}

double Model::EvaluateGeneric(const double* in, double* J_dz_in) const noexcept {
  return EvaluateMasked(in, J_dz_in, false, true);
}

double Model::EvaluateCompensable(const double* in, double* J_dz_in) const noexcept {
  return EvaluateMasked(in, J_dz_in, true, false);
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
  if (quadratic_in_z_ && all_compiled_ && !dirty_) return ForwardCompiled(in);
  return quadratic_in_z_ ? ForwardQuadratic(in) : ForwardBracketed(in);
}

ForwardResult Model::ForwardGeneric(const double* in) const noexcept {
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
  return SolveQuadratic(a, b, c, in[kSlotZ]);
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

// ------------------------------------------------------------ compiled form
//
// A block whose factors are all polynomials in an affine (or wrapped affine)
// transform t_f of their variable is, with its coefficients, one polynomial
//   dz_b = sum_p T[p_1..p_n] prod_f t_f^(lo_f + p_f),
// where T = c x_1 M_1 ... x_n M_n (mode products with the monomial matrices
// M_f[k][p] of the 1-D bases). Evaluate contracts T from the last axis by
// Horner, carrying the partial derivatives (nested Horner).
namespace {

constexpr int kMaxCompiledTerms = 1024;  // bound on the contraction's intermediates (Compile)
constexpr int kMaxTensor = 256;          // bound on T (evaluation scratch per partial)
constexpr int kMaxCompiledAxis = 17;     // monomials per factor (Power up to u^16)
// Largest row sum |M_f[k][.]| accepted for a change of basis (Chebyshev,
// Lagrange; |t| <= 1 on the node range): bounds the rounding growth vs the
// generic recurrence/product forms to ~64 eps (Chebyshev up to T_5).
constexpr double kMaxMonomialGrowth = 64.0;

// Monomial coefficients (rows: basis functions, cols: powers 0..deg of t) of
// a 1-D basis, t = (wrap(v) - shift) * mul. False if the basis is not a
// (well-conditioned) polynomial.
bool MonomialForm(const Basis& b, bool* wrap, double* shift, double* mul, int* deg, std::vector<double>* m) {
  const int n = b.size();
  *wrap = false;
  *shift = 0.0;
  *mul = 1.0;
  auto grow_ok = [&](int cols) {
    for (int k = 0; k < n; ++k) {
      double s = 0.0;
      for (int p = 0; p < cols; ++p) s += std::abs((*m)[static_cast<size_t>(k * cols + p)]);
      if (!(s <= kMaxMonomialGrowth)) return false;
    }
    return true;
  };
  switch (b.kind()) {
    case BasisKind::kPower: {
      int hi = 0;
      for (double p : b.params()) hi = std::max(hi, static_cast<int>(p));
      *deg = hi;
      *mul = 1.0 / b.scale();
      m->assign(static_cast<size_t>(n * (hi + 1)), 0.0);
      for (int k = 0; k < n; ++k) (*m)[static_cast<size_t>(k * (hi + 1) + static_cast<int>(b.params()[k]))] = 1.0;
      return true;
    }
    case BasisKind::kChebyshev: {
      *deg = n - 1;
      *shift = 0.5 * (b.lo() + b.hi());
      *mul = 2.0 / (b.hi() - b.lo());
      m->assign(static_cast<size_t>(n * n), 0.0);
      (*m)[0] = 1.0;
      if (n > 1) (*m)[static_cast<size_t>(n + 1)] = 1.0;
      for (int k = 2; k < n; ++k)  // T_k = 2 t T_{k-1} - T_{k-2}
        for (int p = 0; p < n; ++p)
          (*m)[static_cast<size_t>(k * n + p)] = (p > 0 ? 2.0 * (*m)[static_cast<size_t>((k - 1) * n + p - 1)] : 0.0) -
                                                 (*m)[static_cast<size_t>((k - 2) * n + p)];
      return grow_ok(n);
    }
    case BasisKind::kLagrange:
    case BasisKind::kCubicSpline: {
      if (b.kind() == BasisKind::kCubicSpline && n != 2) return false;  // only the 2-node spline is one line
      const std::vector<double>& x = b.params();
      *deg = n - 1;
      *shift = n > 1 ? 0.5 * (x[0] + x[static_cast<size_t>(n - 1)]) : x[0];
      *mul = n > 1 ? 2.0 / (x[static_cast<size_t>(n - 1)] - x[0]) : 1.0;
      std::vector<double> tau(x.size());
      for (int k = 0; k < n; ++k) tau[static_cast<size_t>(k)] = (x[static_cast<size_t>(k)] - *shift) * *mul;
      m->assign(static_cast<size_t>(n * n), 0.0);
      for (int j = 0; j < n; ++j) {
        std::vector<double> poly(static_cast<size_t>(n), 0.0);
        poly[0] = 1.0;
        int d = 0;
        double w = 1.0;
        for (int q = 0; q < n; ++q) {
          if (q == j) continue;
          w *= tau[static_cast<size_t>(j)] - tau[static_cast<size_t>(q)];
          for (int p = d + 1; p >= 0; --p)  // poly *= (t - tau_q)
            poly[static_cast<size_t>(p)] = (p > 0 ? poly[static_cast<size_t>(p - 1)] : 0.0) -
                                           (p <= d ? tau[static_cast<size_t>(q)] * poly[static_cast<size_t>(p)] : 0.0);
          ++d;
        }
        for (int p = 0; p < n; ++p) (*m)[static_cast<size_t>(j * n + p)] = poly[static_cast<size_t>(p)] / w;
      }
      return grow_ok(n);
    }
    case BasisKind::kPaperSextic: {
      *wrap = true;
      *mul = std::numbers::pi / 180.0;
      *deg = 6;
      m->assign(static_cast<size_t>(4 * 7), 0.0);
      for (int j = 0; j < 4; ++j) {
        std::array<double, 4> d{};
        d[static_cast<size_t>(j)] = 1.0;
        const SexticCoeffs a = PaperSexticCoefficients(d);  // a[k] multiplies theta^(6-k), rad
        for (int p = 0; p < 7; ++p) (*m)[static_cast<size_t>(j * 7 + p)] = a[static_cast<size_t>(6 - p)];
      }
      return true;
    }
    default: return false;
  }
}

}  // namespace

void Model::PrepareCompiled(const Block& block) {
  CompiledBlock cb;
  const int nf = static_cast<int>(block.factors.size());
  cb.nf = nf;
  bool ok = true;
  // Axis order: the z factor first when there is exactly one (Forward
  // contracts the others and keeps z's polynomial), then block order.
  int z_count = 0;
  for (const Factor& fac : block.factors) z_count += fac.variable == kSlotZ ? 1 : 0;
  cb.z_first = z_count == 1;
  std::array<int, kMaxFactors> order{};
  int at = 0;
  if (cb.z_first)
    for (int f = 0; f < nf; ++f)
      if (block.factors[static_cast<size_t>(f)].variable == kSlotZ) order[static_cast<size_t>(at++)] = f;
  for (int f = 0; f < nf; ++f)
    if (!(cb.z_first && block.factors[static_cast<size_t>(f)].variable == kSlotZ)) order[static_cast<size_t>(at++)] = f;

  const size_t mono_start = mono_.size();
  long long size = 1, inter = 1;
  for (int a = 0; a < nf && ok; ++a) {
    const Factor& fac = block.factors[static_cast<size_t>(order[static_cast<size_t>(a)])];
    CompiledFactor& cf = cb.f[a];
    std::vector<double> m;
    int deg = 0;
    if (!MonomialForm(fac.basis, &cf.wrap, &cf.shift, &cf.mul, &deg, &m) || deg + 1 > kMaxCompiledAxis) {
      ok = false;
      break;
    }
    const int cols = deg + 1, rows = fac.basis.size();
    int lo = cols, hi = -1;  // trim all-zero leading/trailing powers
    for (int p = 0; p < cols; ++p)
      for (int k = 0; k < rows; ++k)
        if (m[static_cast<size_t>(k * cols + p)] != 0.0) {
          lo = std::min(lo, p);
          hi = std::max(hi, p);
        }
    if (hi < 0) lo = hi = 0;
    cf.variable = fac.variable;
    cf.source = order[static_cast<size_t>(a)];
    cf.lo = lo;
    cf.n = hi - lo + 1;
    cf.mono = static_cast<int>(mono_.size());
    for (int k = 0; k < rows; ++k)
      for (int p = lo; p <= hi; ++p) mono_.push_back(m[static_cast<size_t>(k * cols + p)]);
    size *= cf.n;
    inter *= std::max(cf.n, rows);
  }
  // Only when the dense tensor is not much larger than the coefficients (else generic is cheaper).
  if (ok && (inter > kMaxCompiledTerms || size > kMaxTensor || size > std::max<long long>(64, 4LL * block.size))) ok = false;
  // Forward uses z powers <= 2 only when QuadraticInZ(), i.e. IsQuadraticPolynomial() of the z factor.
  if (!ok) {
    mono_.resize(mono_start);
    cb = CompiledBlock{};
    all_compiled_ = false;
  } else {
    cb.ok = true;
    cb.tensor = static_cast<int>(tensor_.size());
    cb.size = static_cast<int>(size);
    tensor_.resize(tensor_.size() + static_cast<size_t>(size), 0.0);
  }
  compiled_.push_back(cb);
}

void Model::Compile() noexcept {
  std::array<double, kMaxCompiledTerms> buf0, buf1;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const CompiledBlock& cb = compiled_[bi];
    if (!cb.ok) continue;
    const Block& b = blocks_[bi];
    const int nf = cb.nf;
    // Current dims, in compiled axis order: start from c permuted to that order.
    std::array<int, kMaxFactors> dims{}, src_dims{}, src_stride{};
    for (int f = 0; f < nf; ++f) src_dims[static_cast<size_t>(f)] = b.factors[static_cast<size_t>(f)].basis.size();
    int st = 1;
    for (int f = nf - 1; f >= 0; --f) {
      src_stride[static_cast<size_t>(f)] = st;
      st *= src_dims[static_cast<size_t>(f)];
    }
    for (int a = 0; a < nf; ++a) dims[static_cast<size_t>(a)] = src_dims[static_cast<size_t>(cb.f[a].source)];
    // Permute the coefficients (row-major over compiled axes).
    {
      std::array<int, kMaxFactors> idx{};
      for (int t = 0; t < b.size; ++t) {
        int src = 0;
        for (int a = 0; a < nf; ++a) src += idx[static_cast<size_t>(a)] * src_stride[static_cast<size_t>(cb.f[a].source)];
        buf0[static_cast<size_t>(t)] = coeffs_[static_cast<size_t>(b.offset + src)];
        for (int a = nf - 1; a >= 0; --a) {
          if (++idx[static_cast<size_t>(a)] < dims[static_cast<size_t>(a)]) break;
          idx[static_cast<size_t>(a)] = 0;
        }
      }
    }
    double* x = buf0.data();
    double* y = buf1.data();
    for (int a = 0; a < nf; ++a) {  // mode product along axis a: k (rows) -> p (n)
      const CompiledFactor& cf = cb.f[a];
      const double* m = mono_.data() + cf.mono;
      int outer = 1, inner = 1;
      for (int q = 0; q < a; ++q) outer *= dims[static_cast<size_t>(q)];
      for (int q = a + 1; q < nf; ++q) inner *= dims[static_cast<size_t>(q)];
      const int rows = dims[static_cast<size_t>(a)], cols = cf.n;
      for (int o = 0; o < outer; ++o)
        for (int p = 0; p < cols; ++p)
          for (int i = 0; i < inner; ++i) {
            double s = 0.0;
            for (int k = 0; k < rows; ++k) s += x[(o * rows + k) * inner + i] * m[k * cols + p];
            y[(o * cols + p) * inner + i] = s;
          }
      dims[static_cast<size_t>(a)] = cols;
      std::swap(x, y);
    }
    for (int t = 0; t < cb.size; ++t) tensor_[static_cast<size_t>(cb.tensor + t)] = x[t];
  }
  dirty_ = false;
}

namespace {

// Contracts axes nf-1 .. first of the dense tensor T (dims n, last fastest)
// at t by Horner. Leaves R = prod_{a<first} n_a values in val and, when
// der != null, der[a][0..R) = d/dt_a for each contracted axis a.
// NL > 0: the innermost axis length as a constant (its Horner unrolls).
// GCC 12 reports val[] as maybe-uninitialised: each val[r], r < R, is written
// by the innermost pass before any outer pass reads it (false positive).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
template <int NF, bool kDer, int NL>
inline void NestedHornerT(const double* T, const int* n, const double* t, int first, double* val,
                          double (*der)[kMaxTensor]) noexcept {
  constexpr int nf = NF;
  int R = 1;
  for (int a = 0; a < nf - 1; ++a) R *= n[a];
  const int nl = NL > 0 ? NL : n[nf - 1];
  const double tl = t[nf - 1];
  if constexpr (kDer) {
    for (int r = 0; r < R; ++r) {
      const double* c = T + r * nl;
      double f = c[nl - 1], df = 0.0;
      for (int i = nl - 2; i >= 0; --i) {
        df = df * tl + f;
        f = f * tl + c[i];
      }
      val[r] = f;
      der[nf - 1][r] = df;
    }
  } else {
    for (int r = 0; r < R; ++r) {
      const double* c = T + r * nl;
      double f = c[nl - 1];
      for (int i = nl - 2; i >= 0; --i) f = f * tl + c[i];
      val[r] = f;
    }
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
template <int NF, bool kDer>
inline void NestedHornerNL(const double* T, const int* n, const double* t, int first, double* val,
                           double (*der)[kMaxTensor]) noexcept {
  switch (n[NF - 1]) {
    case 1: return NestedHornerT<NF, kDer, 1>(T, n, t, first, val, der);
    case 2: return NestedHornerT<NF, kDer, 2>(T, n, t, first, val, der);
    case 3: return NestedHornerT<NF, kDer, 3>(T, n, t, first, val, der);
    case 4: return NestedHornerT<NF, kDer, 4>(T, n, t, first, val, der);
    case 5: return NestedHornerT<NF, kDer, 5>(T, n, t, first, val, der);
    case 6: return NestedHornerT<NF, kDer, 6>(T, n, t, first, val, der);
    case 7: return NestedHornerT<NF, kDer, 7>(T, n, t, first, val, der);
    default: return NestedHornerT<NF, kDer, 0>(T, n, t, first, val, der);
  }
}

inline void NestedHorner(const double* T, int nf, const int* n, const double* t, int first, double* val,
                         double (*der)[kMaxTensor]) noexcept {
  if (der) {
    switch (nf) {
      case 1: return NestedHornerNL<1, true>(T, n, t, first, val, der);
      case 2: return NestedHornerNL<2, true>(T, n, t, first, val, der);
      case 3: return NestedHornerNL<3, true>(T, n, t, first, val, der);
      default: return NestedHornerNL<4, true>(T, n, t, first, val, der);
    }
  }
  switch (nf) {
    case 1: return NestedHornerNL<1, false>(T, n, t, first, val, nullptr);
    case 2: return NestedHornerNL<2, false>(T, n, t, first, val, nullptr);
    case 3: return NestedHornerNL<3, false>(T, n, t, first, val, nullptr);
    default: return NestedHornerNL<4, false>(T, n, t, first, val, nullptr);
  }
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

}  // namespace

double Model::EvaluateCompiledBlock(const CompiledBlock& cb, const double* in, double* J_dz_in) const noexcept {
  // Axes of length 1 (one power, t^lo) are plain factors: only the others
  // enter the nested Horner.
  const int nf = cb.nf;
  double t[kMaxFactors], tt[kMaxFactors];
  int nn[kMaxFactors], pos[kMaxFactors];
  int nt = 0;
  for (int a = 0; a < nf; ++a) {
    const CompiledFactor& cf = cb.f[a];
    const double v = cf.wrap ? WrapDeg(in[cf.variable]) : in[cf.variable];
    t[a] = (v - cf.shift) * cf.mul;
    pos[a] = -1;
    if (cf.n > 1) {
      pos[a] = nt;
      tt[nt] = t[a];
      nn[nt++] = cf.n;
    }
  }
  const double* T = tensor_.data() + cb.tensor;
  double val[kMaxTensor];
  if (!J_dz_in) {
    double h = T[0];
    if (nt > 0) {
      NestedHorner(T, nt, nn, tt, 0, val, nullptr);
      h = val[0];
    }
    for (int a = 0; a < nf; ++a)
      if (cb.f[a].lo > 0) {
        double p, dp;
        PowLo(t[a], cb.f[a].lo, &p, &dp);
        h *= p;
      }
    return h;
  }
  double der[kMaxFactors][kMaxTensor];
  double H = T[0];
  if (nt > 0) {
    NestedHorner(T, nt, nn, tt, 0, val, der);
    H = val[0];
  }
  // dz_b = P(t) H(t), P = prod t_a^lo_a.
  double p[kMaxFactors] = {}, dp[kMaxFactors] = {};
  double pre[kMaxFactors + 1], suf[kMaxFactors + 1];
  pre[0] = 1.0;
  for (int a = 0; a < nf; ++a) {
    PowLo(t[a], cb.f[a].lo, &p[a], &dp[a]);
    pre[a + 1] = pre[a] * p[a];
  }
  suf[nf] = 1.0;
  for (int a = nf - 1; a >= 0; --a) suf[a] = suf[a + 1] * p[a];
  for (int a = 0; a < nf; ++a) {
    const double dH = pos[a] >= 0 ? der[pos[a]][0] : 0.0;
    const double d = pre[a] * suf[a + 1] * (dp[a] * H + p[a] * dH);
    J_dz_in[cb.f[a].variable] += d * cb.f[a].mul;  // dt/dv = mul (wrap has unit slope)
  }
  return pre[nf] * H;
}

ForwardResult Model::ForwardCompiled(const double* in) const noexcept {
  // dz = a z^2 + b z + c summed over blocks; per block the z polynomial in
  // t = (z - shift) mul is expanded to powers of z.
  double a2 = 0.0, a1 = 0.0, a0 = 0.0;
  double val[kMaxTensor];
  for (const CompiledBlock& cb : compiled_) {
    const int nf = cb.nf;
    double tt[kMaxFactors];
    int nn[kMaxFactors];
    int nt = 0;
    double P = 1.0;
    // z (axis 0 when z_first) stays symbolic; it leads the Horner axes when n_z > 1.
    const bool z_axis = cb.z_first && cb.f[0].n > 1;
    if (z_axis) {
      tt[0] = 0.0;
      nn[0] = cb.f[0].n;
      nt = 1;
    }
    for (int a = cb.z_first ? 1 : 0; a < nf; ++a) {
      const CompiledFactor& cf = cb.f[a];
      const double v = cf.wrap ? WrapDeg(in[cf.variable]) : in[cf.variable];
      const double t = (v - cf.shift) * cf.mul;
      double p, dp;
      PowLo(t, cf.lo, &p, &dp);
      P *= p;
      if (cf.n > 1) {
        tt[nt] = t;
        nn[nt++] = cf.n;
      }
    }
    const double* T = tensor_.data() + cb.tensor;
    const int first = z_axis ? 1 : 0;
    if (nt > first) NestedHorner(T, nt, nn, tt, first, val, nullptr);
    else
      for (int i = 0; i < cb.size; ++i) val[i] = T[i];
    if (!cb.z_first) {
      a0 += P * val[0];
      continue;
    }
    // sum_i val[i] t^(lo + i), t = m (z - s), lo + i <= 2.
    const double m = cb.f[0].mul, s = cb.f[0].shift;
    for (int i = 0; i < cb.f[0].n; ++i) {
      const double q = P * val[i];
      switch (cb.f[0].lo + i) {
        case 0: a0 += q; break;
        case 1:
          a1 += q * m;
          a0 -= q * m * s;
          break;
        default: {
          const double m2 = m * m;
          a2 += q * m2;
          a1 -= 2.0 * q * m2 * s;
          a0 += q * m2 * s * s;
        }
      }
    }
  }
  return SolveQuadratic(a2, a1, a0, in[kSlotZ]);
}

Model::Model(const Model& o)
    : variables_(o.variables_),
      blocks_(o.blocks_),
      coeffs_(o.coeffs_),
      quadratic_in_z_(o.quadratic_in_z_),
      z_factor_(o.z_factor_),
      z_poly_offset_(o.z_poly_offset_),
      z_poly_(o.z_poly_),
      used_slots_(o.used_slots_),
      compiled_(o.compiled_),
      mono_(o.mono_),
      tensor_(o.tensor_),
      all_compiled_(o.all_compiled_),
      dirty_(o.dirty_) {
  if (dirty_) Compile();
}

Model::Model(Model&& o) noexcept
    : variables_(std::move(o.variables_)),
      blocks_(std::move(o.blocks_)),
      coeffs_(std::move(o.coeffs_)),
      quadratic_in_z_(o.quadratic_in_z_),
      z_factor_(std::move(o.z_factor_)),
      z_poly_offset_(std::move(o.z_poly_offset_)),
      z_poly_(std::move(o.z_poly_)),
      used_slots_(o.used_slots_),
      compiled_(std::move(o.compiled_)),
      mono_(std::move(o.mono_)),
      tensor_(std::move(o.tensor_)),
      all_compiled_(o.all_compiled_),
      dirty_(o.dirty_) {
  if (dirty_) Compile();
  o.ClearMovedFrom();
}

// Leaves a moved-from model empty (moved-from vectors are only valid-but-unspecified).
void Model::ClearMovedFrom() noexcept {
  blocks_.clear();
  coeffs_.clear();
  z_factor_.clear();
  z_poly_offset_.clear();
  z_poly_.clear();
  used_slots_ = 0;
  quadratic_in_z_ = true;
  compiled_.clear();
  mono_.clear();
  tensor_.clear();
  all_compiled_ = true;
  dirty_ = true;
}

Model& Model::operator=(const Model& o) {
  if (this != &o) {
    Model tmp(o);
    *this = std::move(tmp);
  }
  return *this;
}

Model& Model::operator=(Model&& o) noexcept {
  if (this == &o) return *this;
  variables_ = std::move(o.variables_);
  blocks_ = std::move(o.blocks_);
  coeffs_ = std::move(o.coeffs_);
  quadratic_in_z_ = o.quadratic_in_z_;
  z_factor_ = std::move(o.z_factor_);
  z_poly_offset_ = std::move(o.z_poly_offset_);
  z_poly_ = std::move(o.z_poly_);
  used_slots_ = o.used_slots_;
  compiled_ = std::move(o.compiled_);
  mono_ = std::move(o.mono_);
  tensor_ = std::move(o.tensor_);
  all_compiled_ = o.all_compiled_;
  dirty_ = o.dirty_;
  if (dirty_) Compile();
  o.ClearMovedFrom();
  return *this;
}

}  // namespace libfit::model

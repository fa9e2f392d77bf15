#include "libfit/model/model.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <utility>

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
  if (block.scales >= 0) {
    if (block.scales >= static_cast<int>(blocks_.size()) || blocks_[static_cast<std::size_t>(block.scales)].scales >= 0 ||
        nf != static_cast<int>(blocks_[static_cast<std::size_t>(block.scales)].factors.size()) + 1 ||
        size != static_cast<long long>(block.factors[0].basis.size()) * blocks_[static_cast<std::size_t>(block.scales)].size)
      throw std::invalid_argument("model block '" + block.name +
                                  "': a scaling block needs an earlier unscaled block and its factors after its own first one");
  }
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
  return internal::SlotsFinite(used_slots_, in, num_variables());
}

double Model::EvaluateMasked(const double* in, double* J_dz_in, bool compensable_only, bool generic) const noexcept {
  if (!generic && !dirty_ && all_fixed_) return EvaluateFixed(in, J_dz_in, compensable_only);
  const int nv = num_variables();
  if (J_dz_in) internal::ZeroSmall(J_dz_in, nv);
  const bool use_compiled = !generic && !dirty_;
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
      dz += EvaluateCompiledBlock(compiled_[bi], blocks_[bi], in, J_dz_in);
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
  // Monomial form of every factor; a factor without one becomes the dot axis
  // (at most one per block, else the block stays generic).
  struct Form {
    bool poly = false, wrap = false;
    double shift = 0.0, mul = 1.0;
    int deg = 0;
    std::vector<double> m;
  };
  std::array<Form, kMaxFactors> form;
  int dot_factor = -1;
  for (int f = 0; f < nf && ok; ++f) {
    Form& fm = form[static_cast<size_t>(f)];
    const Basis& basis = block.factors[static_cast<size_t>(f)].basis;
    fm.poly = MonomialForm(basis, &fm.wrap, &fm.shift, &fm.mul, &fm.deg, &fm.m) && fm.deg + 1 <= kMaxCompiledAxis;
    if (fm.poly) continue;
    if (dot_factor >= 0) ok = false;
    dot_factor = f;
    const int n = basis.size();  // identity: the values themselves
    fm = Form{};
    fm.deg = n - 1;
    fm.m.assign(static_cast<size_t>(n * n), 0.0);
    for (int k = 0; k < n; ++k) fm.m[static_cast<size_t>(k * n + k)] = 1.0;
  }
  // Axis order: the polynomial z factor first when there is exactly one
  // (Forward contracts the others and keeps z's polynomial), then block
  // order, the dot factor last.
  int z_count = 0;
  for (const Factor& fac : block.factors) z_count += fac.variable == kSlotZ ? 1 : 0;
  std::array<int, kMaxFactors> order{};
  int at = 0;
  for (int f = 0; f < nf; ++f)
    if (z_count == 1 && f != dot_factor && block.factors[static_cast<size_t>(f)].variable == kSlotZ) order[static_cast<size_t>(at++)] = f;
  cb.z_first = at == 1;
  for (int f = 0; f < nf; ++f)
    if (f != dot_factor && !(cb.z_first && f == order[0])) order[static_cast<size_t>(at++)] = f;
  if (dot_factor >= 0) order[static_cast<size_t>(at++)] = dot_factor;

  const size_t mono_start = mono_.size();
  long long size = 1, inter = 1;
  for (int a = 0; a < nf && ok; ++a) {
    const int src = order[static_cast<size_t>(a)];
    const Factor& fac = block.factors[static_cast<size_t>(src)];
    const Form& fm = form[static_cast<size_t>(src)];
    CompiledFactor& cf = cb.f[a];
    const int cols = fm.deg + 1, rows = fac.basis.size();
    int lo = cols, hi = -1;  // trim all-zero leading/trailing powers (not for the dot axis)
    if (src == dot_factor) {
      lo = 0;
      hi = cols - 1;
    } else {
      for (int p = 0; p < cols; ++p)
        for (int k = 0; k < rows; ++k)
          if (fm.m[static_cast<size_t>(k * cols + p)] != 0.0) {
            lo = std::min(lo, p);
            hi = std::max(hi, p);
          }
      if (hi < 0) lo = hi = 0;
      // A multi-power axis keeps its leading zero powers (lo = 0): then only
      // single-power (plain) axes carry a t^lo factor.
      if (hi > lo) lo = 0;
    }
    cf.variable = fac.variable;
    cf.source = src;
    cf.dot = src == dot_factor;
    cf.wrap = fm.wrap;
    cf.shift = fm.shift;
    cf.mul = fm.mul;
    cf.lo = lo;
    cf.n = hi - lo + 1;
    cf.mono = static_cast<int>(mono_.size());
    for (int k = 0; k < rows; ++k)
      for (int p = lo; p <= hi; ++p) mono_.push_back(fm.m[static_cast<size_t>(k * cols + p)]);
    size *= cf.n;
    inter *= std::max(cf.n, rows);
    if (cf.n > 1 || cf.dot) cb.cax[cb.ncax++] = a;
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
    SelectFixedKernels(&cb);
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
  all_fixed_ = !compiled_.empty();
  forward_fixed_ = quadratic_in_z_;
  for (size_t bi = 0; bi < compiled_.size(); ++bi) {
    const CompiledBlock& cb = compiled_[bi];
    all_fixed_ = all_fixed_ && cb.ok && cb.fixed_der != nullptr;
    const bool has_z = z_factor_[bi] >= 0;
    const bool z_only_axis = cb.ncax == 1 && cb.z_first && cb.cax[0] == 0;
    forward_fixed_ = forward_fixed_ && (!has_z || cb.fixed_rows != nullptr || z_only_axis);
  }
  forward_fixed_ = forward_fixed_ && all_fixed_;
  dirty_ = false;
}

namespace {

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

constexpr int kFixedMaxN0 = 4;  // outer axis (z quadratic: 3, x cubic: 4)
constexpr int kFixedMaxN1 = 8;  // last axis (paper sextic: 7)
using FixedRowsFn = void (*)(const double*, double, const double*, double*) noexcept;

template <bool kDot, int... I>
constexpr std::array<FixedRowsFn, sizeof...(I)> FixedRowsTable(std::integer_sequence<int, I...>) {
  return {&FixedRowsT<I / kFixedMaxN1 + 1, I % kFixedMaxN1 + 1, kDot>...};
}
using FixedSeq = std::make_integer_sequence<int, kFixedMaxN0 * kFixedMaxN1>;
constexpr std::array<FixedRowsFn, kFixedMaxN0 * kFixedMaxN1> kFixedRows[2] = {FixedRowsTable<false>(FixedSeq{}),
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

// The whole block with both contraction lengths compile-time constants, so
// the Horner loops unroll and t, H and its partials stay in registers (the
// paper block is x^2 times a 3 x 7 tensor: z by theta). N0 == 1: a single
// contraction axis (the last).
template <int NF, int N0, int N1, bool kDot, bool kDer>
double Model::FixedBlock(const double* T, const CompiledBlock& cb, const Block& b, const double* in,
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
constexpr std::array<Model::FixedKernel, sizeof...(I)> Model::FixedBlockTable(std::integer_sequence<int, I...>) {
  return {&FixedBlock<I / (kFixedMaxN0 * kFixedMaxN1) + 1, I / kFixedMaxN1 % kFixedMaxN0 + 1, I % kFixedMaxN1 + 1, kDot,
                     kDer>...};
}

template <int NF, bool kDer>
double Model::FixedPlain(const double* T, const CompiledBlock& cb, const Block&, const double* in,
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

void Model::SelectFixedKernels(CompiledBlock* cb) noexcept {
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

inline void Model::CompiledInputs(const CompiledBlock& cb, const Block& b, const double* in, int from, double* t, double* p,
                           double* dp, double* w, double* dw) const noexcept {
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

// H(t) = the contraction of T over every contraction axis; dH[a] (when
// dH != null) = dH/dt_a per compiled axis a (0 for plain axes).
inline double Model::ContractBlock(const CompiledBlock& cb, const double* t, const double* w, const double* dw,
                            double* dH) const noexcept {
  const double* T = tensor_.data() + cb.tensor;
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

// dz_b = P(t) H(t), P = prod_a t_a^lo_a (axes of one power are plain
// factors), H the contraction over the others. NF: the factor count, so the
// per-axis loops unroll.
template <int NF>
double Model::EvaluateCompiledBlockNF(const CompiledBlock& cb, const Block& b, const double* in,
                                      double* J_dz_in) const noexcept {
  double t[kMaxFactors], p[kMaxFactors], dp[kMaxFactors];
  double w[kMaxBasisSize], dw[kMaxBasisSize];
  CompiledInputs(cb, b, in, 0, t, p, dp, w, J_dz_in ? dw : nullptr);
  if (!J_dz_in) {
    double h = ContractBlock(cb, t, w, nullptr, nullptr);
    for (int a = 0; a < NF; ++a) h *= p[a];
    return h;
  }
  double dH[kMaxFactors];
  const double H = ContractBlock(cb, t, w, dw, dH);
  double P = 1.0;
  for (int a = 0; a < NF; ++a) P *= p[a];
  for (int a = 0; a < NF; ++a) {
    double others = 1.0;  // prod_{c != a} p_c
    for (int c = 0; c < NF; ++c)
      if (c != a) others *= p[c];
    const double d = others * (dp[a] * H + p[a] * dH[a]);
    J_dz_in[cb.f[a].variable] += d * cb.f[a].mul;  // dt/dv = mul (wrap has unit slope; dot axes: mul = 1)
  }
  return P * H;
}

double Model::EvaluateCompiledBlock(const CompiledBlock& cb, const Block& b, const double* in,
                                    double* J_dz_in) const noexcept {
  if (cb.fixed_der != nullptr)
    return J_dz_in ? cb.fixed_der(tensor_.data() + cb.tensor, cb, b, in, J_dz_in)
                   : cb.fixed_val(tensor_.data() + cb.tensor, cb, b, in, nullptr);
  switch (cb.nf) {
    case 1: return EvaluateCompiledBlockNF<1>(cb, b, in, J_dz_in);
    case 2: return EvaluateCompiledBlockNF<2>(cb, b, in, J_dz_in);
    case 3: return EvaluateCompiledBlockNF<3>(cb, b, in, J_dz_in);
    default: return EvaluateCompiledBlockNF<4>(cb, b, in, J_dz_in);
  }
}

// Forward through the fixed kernels: a z-free block adds its value to c; a
// block with z as the outer contraction axis (lo = 0, n_z <= 3) gives its z
// rows, P times the last axis contracted, expanded from t = m (z - s) to z.
namespace {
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

ForwardResult Model::ForwardFixed(const double* in, double sign) const noexcept {
  double a[3] = {0.0, 0.0, 0.0};  // dz = a[2] z^2 + a[1] z + a[0]
  const double* T = tensor_.data();
  for (size_t bi = 0; bi < compiled_.size(); ++bi) {
    const CompiledBlock& cb = compiled_[bi];
    if (z_factor_[bi] < 0) {
      a[0] += cb.fixed_val(T + cb.tensor, cb, blocks_[bi], in, nullptr);
      continue;
    }
    // z the outer of two contraction axes (fixed_rows), or the only one (rows = T).
    const bool two = cb.fixed_rows != nullptr;
    double rows[kFixedMaxN0];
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
    const int nf = cb.nf;
    double t[kMaxFactors] = {}, p[kMaxFactors], dp[kMaxFactors], w[kMaxBasisSize];
    const int from = cb.z_first ? 1 : 0;  // z stays symbolic
    CompiledInputs(cb, blocks_[bi], in, from, t, p, dp, w, nullptr);
    double P = 1.0;
    for (int a = from; a < nf; ++a) P *= p[a];
    // z (axis 0 when z_first) leads the contraction axes when n_z > 1.
    const bool z_axis = cb.z_first && cb.f[0].n > 1;
    if (!z_axis) {
      val[0] = ContractBlock(cb, t, w, nullptr, nullptr);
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
      NestedHorner(tensor_.data() + cb.tensor, cb.ncax, nn, tt, 1, cb.f[cb.cax[cb.ncax - 1]].dot, w, nullptr, val,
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
      all_fixed_(o.all_fixed_),
      forward_fixed_(o.forward_fixed_),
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
      all_fixed_(o.all_fixed_),
      forward_fixed_(o.forward_fixed_),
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
  all_fixed_ = false;
  forward_fixed_ = false;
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
  all_fixed_ = o.all_fixed_;
  forward_fixed_ = o.forward_fixed_;
  dirty_ = o.dirty_;
  if (dirty_) Compile();
  o.ClearMovedFrom();
  return *this;
}

}  // namespace libfit::model

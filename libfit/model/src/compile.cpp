// Model::Compile(): each polynomial block contracted with its coefficients
// into a dense tensor over monomials (the compiled per-cycle form,
// detail/compiled.hpp); PrepareCompiled lays out its axes at AddBlock.
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <utility>

#include "libfit/model/model.hpp"
#include "libfit/model/paper.hpp"
#include "model_internal.hpp"

namespace libfit::model {
using detail::CompiledBlock;
using detail::CompiledFactor;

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
  if (ok && (inter > kMaxCompiledTerms || size > detail::kMaxTensor || size > std::max<long long>(64, 4LL * block.size))) ok = false;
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
    detail::SelectFixedKernels(&cb);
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

}  // namespace libfit::model

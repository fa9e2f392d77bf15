#include "libfit/model/basis.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "libfit/model/paper.hpp"

namespace libfit::model {

double WrapDegFar(double theta_deg) noexcept {
  double r = std::remainder(theta_deg, 360.0);  // NaN/inf stay NaN
  if (r >= 180.0) r -= 360.0;
  return r;
}
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Dense inverse by Gauss-Jordan with partial pivoting (configuration time only).
std::vector<double> Inverse(std::vector<double> a, int n) {
  std::vector<double> inv(static_cast<size_t>(n) * n, 0.0);
  for (int i = 0; i < n; ++i) inv[i * n + i] = 1.0;
  for (int c = 0; c < n; ++c) {
    int piv = c;
    for (int r = c + 1; r < n; ++r)
      if (std::abs(a[r * n + c]) > std::abs(a[piv * n + c])) piv = r;
    if (std::abs(a[piv * n + c]) < 1e-300) throw std::invalid_argument("basis: singular spline system");
    if (piv != c)
      for (int k = 0; k < n; ++k) {
        std::swap(a[c * n + k], a[piv * n + k]);
        std::swap(inv[c * n + k], inv[piv * n + k]);
      }
    const double d = a[c * n + c];
    for (int k = 0; k < n; ++k) {
      a[c * n + k] /= d;
      inv[c * n + k] /= d;
    }
    for (int r = 0; r < n; ++r) {
      if (r == c) continue;
      const double f = a[r * n + c];
      if (f == 0.0) continue;
      for (int k = 0; k < n; ++k) {
        a[r * n + k] -= f * a[c * n + k];
        inv[r * n + k] -= f * inv[c * n + k];
      }
    }
  }
  return inv;
}

void CheckSize(int n, const char* what) {
  if (n < 1 || n > kMaxBasisSize)
    throw std::invalid_argument(std::string("basis ") + what + ": size must be 1.." + std::to_string(kMaxBasisSize));
}

void CheckIncreasing(const std::vector<double>& v, const char* what) {
  for (double x : v)
    if (!std::isfinite(x)) throw std::invalid_argument(std::string("basis ") + what + ": non-finite node");
  for (size_t i = 1; i < v.size(); ++i)
    if (!(v[i] > v[i - 1])) throw std::invalid_argument(std::string("basis ") + what + ": nodes must increase strictly");
}

// Cubic spline piece on [x_k, x_k + h] in cardinal form: value and d/dx of
// the spline through y with second derivatives M, evaluated for the cardinal
// function j (y = e_j, M = column j of G).
struct SplineWeights {
  double a0, a1, m0, m1;      // value = a0 y_k + a1 y_k1 + m0 M_k + m1 M_k1
  double da0, da1, dm0, dm1;  // derivative weights
};

SplineWeights CubicPiece(double t, double h) noexcept {
  const double tau = t / h, om = 1.0 - tau;
  SplineWeights w;
  w.a0 = om;
  w.a1 = tau;
  w.m0 = h * h / 6.0 * (om * om * om - om);
  w.m1 = h * h / 6.0 * (tau * tau * tau - tau);
  w.da0 = -1.0 / h;
  w.da1 = 1.0 / h;
  w.dm0 = -h / 6.0 * (3.0 * om * om - 1.0);
  w.dm1 = h / 6.0 * (3.0 * tau * tau - 1.0);
  return w;
}

}  // namespace

const char* ToString(BasisKind kind) noexcept {
  switch (kind) {
    case BasisKind::kPower: return "power";
    case BasisKind::kChebyshev: return "chebyshev";
    case BasisKind::kLagrange: return "lagrange";
    case BasisKind::kPaperSextic: return "paper_sextic";
    case BasisKind::kPeriodicSpline: return "periodic_spline";
    case BasisKind::kFourier: return "fourier";
    case BasisKind::kCubicSpline: return "cubic_spline";
    case BasisKind::kIndicator: return "indicator";
    case BasisKind::kFourierAc: return "fourier_ac";
    case BasisKind::kCosine: return "cosine";
    case BasisKind::kHarmonics: return "harmonics";
  }
  return "unknown";
}

bool BasisKindFromString(const std::string& name, BasisKind* kind) noexcept {
  for (int k = 0; k <= static_cast<int>(BasisKind::kHarmonics); ++k) {
    const auto b = static_cast<BasisKind>(k);
    if (name == ToString(b)) {
      if (kind) *kind = b;
      return true;
    }
  }
  return false;
}

bool Basis::periodic() const noexcept {
  return kind_ == BasisKind::kPaperSextic || kind_ == BasisKind::kPeriodicSpline || kind_ == BasisKind::kFourier ||
         kind_ == BasisKind::kFourierAc || kind_ == BasisKind::kCosine || kind_ == BasisKind::kHarmonics;
}

Basis Basis::Power(std::vector<int> powers, double scale) {
  CheckSize(static_cast<int>(powers.size()), "power");
  if (!std::isfinite(scale) || scale == 0.0) throw std::invalid_argument("basis power: scale must be finite and non-zero");
  Basis b;
  b.kind_ = BasisKind::kPower;
  b.size_ = static_cast<int>(powers.size());
  b.scale_ = scale;
  for (int p : powers) {
    if (p < 0 || p > 16) throw std::invalid_argument("basis power: powers must be 0..16");
    b.params_.push_back(p);
  }
  return b;
}

Basis Basis::Chebyshev(int n, double lo, double hi) {
  CheckSize(n, "chebyshev");
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo)) throw std::invalid_argument("basis chebyshev: need lo < hi");
  Basis b;
  b.kind_ = BasisKind::kChebyshev;
  b.size_ = n;
  b.order_ = n;
  b.lo_ = lo;
  b.hi_ = hi;
  return b;
}

Basis Basis::Lagrange(std::vector<double> nodes) {
  CheckSize(static_cast<int>(nodes.size()), "lagrange");
  CheckIncreasing(nodes, "lagrange");
  Basis b;
  b.kind_ = BasisKind::kLagrange;
  b.size_ = static_cast<int>(nodes.size());
  b.params_ = std::move(nodes);
  // Barycentric weights w_j = 1 / prod_{m != j} (x_j - x_m).
  for (int j = 0; j < b.size_; ++j) {
    double d = 1.0;
    for (int m = 0; m < b.size_; ++m)
      if (m != j) d *= b.params_[j] - b.params_[m];
    b.aux_.push_back(1.0 / d);
  }
  return b;
}

Basis Basis::PaperSextic() {
  Basis b;
  b.kind_ = BasisKind::kPaperSextic;
  b.size_ = 4;
  // aux_[7 j + k] = a_{k+1} of the cardinal sextic L_j (d = e_j), rad.
  for (int j = 0; j < 4; ++j) {
    std::array<double, 4> d{};
    d[j] = 1.0;
    const SexticCoeffs a = PaperSexticCoefficients(d);
    b.aux_.insert(b.aux_.end(), a.begin(), a.end());
  }
  return b;
}

Basis Basis::PeriodicSpline(int n_nodes) {
  if (n_nodes < 3 || n_nodes > kMaxBasisSize)
    throw std::invalid_argument("basis periodic_spline: nodes must be 3.." + std::to_string(kMaxBasisSize));
  Basis b;
  b.kind_ = BasisKind::kPeriodicSpline;
  b.size_ = n_nodes;
  b.order_ = n_nodes;
  const int n = n_nodes;
  const double h = 360.0 / n;
  // Cyclic system M_{k-1} + 4 M_k + M_{k+1} = 6/h^2 (y_{k-1} - 2 y_k + y_{k+1}).
  std::vector<double> a(static_cast<size_t>(n) * n, 0.0), rhs(static_cast<size_t>(n) * n, 0.0);
  for (int k = 0; k < n; ++k) {
    const int km = (k + n - 1) % n, kp = (k + 1) % n;
    a[k * n + k] += 4.0;
    a[k * n + km] += 1.0;
    a[k * n + kp] += 1.0;
    rhs[k * n + km] += 6.0 / (h * h);
    rhs[k * n + kp] += 6.0 / (h * h);
    rhs[k * n + k] -= 12.0 / (h * h);
  }
  const std::vector<double> inv = Inverse(a, n);
  b.aux_.assign(static_cast<size_t>(n) * n, 0.0);  // G = A^-1 R: M = G y
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      double s = 0.0;
      for (int k = 0; k < n; ++k) s += inv[r * n + k] * rhs[k * n + c];
      b.aux_[r * n + c] = s;
    }
  return b;
}

Basis Basis::FourierAc(int n_harmonics) {
  if (n_harmonics < 1 || 2 * n_harmonics > kMaxBasisSize)
    throw std::invalid_argument("basis fourier_ac: harmonics must be 1.." + std::to_string(kMaxBasisSize / 2));
  Basis b;
  b.kind_ = BasisKind::kFourierAc;
  b.size_ = 2 * n_harmonics;
  b.order_ = n_harmonics;
  return b;
}

Basis Basis::Cosine(int harmonic, double phase_deg) {
  if (harmonic < 1 || harmonic > kMaxCosineHarmonic)
    throw std::invalid_argument("basis cosine: harmonic must be 1.." + std::to_string(kMaxCosineHarmonic));
  if (!std::isfinite(phase_deg) || phase_deg < -360.0 || phase_deg > 360.0)
    throw std::invalid_argument("basis cosine: phase_deg must be in [-360, 360]");
  Basis b;
  b.kind_ = BasisKind::kCosine;
  b.size_ = 1;
  b.order_ = harmonic;
  b.lo_ = phase_deg;
  return b;
}

Basis Basis::Harmonics(const std::vector<std::pair<int, double>>& harmonic_phase_deg) {
  CheckSize(static_cast<int>(harmonic_phase_deg.size()), "harmonics");
  Basis b;
  b.kind_ = BasisKind::kHarmonics;
  b.size_ = static_cast<int>(harmonic_phase_deg.size());
  for (const auto& [n, phase] : harmonic_phase_deg) {
    const Basis one = Cosine(n, phase);  // the same checks as a single cosine
    b.params_.push_back(one.order());
    b.params_.push_back(one.phase_deg());
    b.order_ = std::max(b.order_, n);
  }
  return b;
}

Basis Basis::Fourier(int n_harmonics) {
  if (n_harmonics < 0 || 2 * n_harmonics + 1 > kMaxBasisSize)
    throw std::invalid_argument("basis fourier: harmonics must be 0.." + std::to_string((kMaxBasisSize - 1) / 2));
  Basis b;
  b.kind_ = BasisKind::kFourier;
  b.size_ = 2 * n_harmonics + 1;
  b.order_ = n_harmonics;
  return b;
}

Basis Basis::CubicSpline(std::vector<double> nodes) {
  const int n = static_cast<int>(nodes.size());
  if (n < 2 || n > kMaxBasisSize) throw std::invalid_argument("basis cubic_spline: nodes must be 2.." + std::to_string(kMaxBasisSize));
  CheckIncreasing(nodes, "cubic_spline");
  Basis b;
  b.kind_ = BasisKind::kCubicSpline;
  b.size_ = n;
  b.params_ = std::move(nodes);
  const auto& x = b.params_;
  b.aux_.assign(static_cast<size_t>(n) * n, 0.0);  // G: M = G y, natural: M_0 = M_{n-1} = 0
  const int m = n - 2;
  if (m > 0) {
    std::vector<double> a(static_cast<size_t>(m) * m, 0.0), rhs(static_cast<size_t>(m) * n, 0.0);
    for (int r = 0; r < m; ++r) {
      const int k = r + 1;
      const double h0 = x[k] - x[k - 1], h1 = x[k + 1] - x[k];
      a[r * m + r] = 2.0 * (h0 + h1);
      if (r > 0) a[r * m + r - 1] = h0;
      if (r + 1 < m) a[r * m + r + 1] = h1;
      rhs[r * n + k - 1] += 6.0 / h0;
      rhs[r * n + k] -= 6.0 / h0 + 6.0 / h1;
      rhs[r * n + k + 1] += 6.0 / h1;
    }
    const std::vector<double> inv = Inverse(a, m);
    for (int r = 0; r < m; ++r)
      for (int c = 0; c < n; ++c) {
        double s = 0.0;
        for (int k = 0; k < m; ++k) s += inv[r * m + k] * rhs[k * n + c];
        b.aux_[(r + 1) * n + c] = s;
      }
  }
  return b;
}

Basis Basis::Indicator(std::vector<double> levels) {
  CheckSize(static_cast<int>(levels.size()), "indicator");
  for (double l : levels)
    if (!std::isfinite(l) || l != std::round(l)) throw std::invalid_argument("basis indicator: levels must be integers");
  std::vector<double> sorted = levels;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
    throw std::invalid_argument("basis indicator: duplicate level");
  Basis b;
  b.kind_ = BasisKind::kIndicator;
  b.size_ = static_cast<int>(levels.size());
  b.params_ = std::move(levels);
  return b;
}

bool Basis::IsQuadraticPolynomial() const noexcept {
  switch (kind_) {
    case BasisKind::kPower:
      return std::all_of(params_.begin(), params_.end(), [](double p) { return p <= 2.0; });
    case BasisKind::kChebyshev: return size_ <= 3;
    case BasisKind::kLagrange: return size_ <= 3;
    case BasisKind::kCubicSpline: return size_ == 2;  // M = 0: a line everywhere
    default: return false;
  }
}

bool Basis::QuadraticCoefficients(double* c) const noexcept {
  if (!IsQuadraticPolynomial()) return false;
  for (int k = 0; k < 3 * size_; ++k) c[k] = 0.0;
  switch (kind_) {
    case BasisKind::kPower:
      for (int k = 0; k < size_; ++k) {
        const int p = static_cast<int>(params_[k]);
        c[3 * k + p] = 1.0 / std::pow(scale_, p);
      }
      return true;
    case BasisKind::kChebyshev: {
      const double al = 2.0 / (hi_ - lo_), be = -(hi_ + lo_) / (hi_ - lo_);  // s = al v + be
      c[0] = 1.0;
      if (size_ > 1) {
        c[3] = be;
        c[4] = al;
      }
      if (size_ > 2) {  // T2 = 2 s^2 - 1
        c[6] = 2.0 * be * be - 1.0;
        c[7] = 4.0 * al * be;
        c[8] = 2.0 * al * al;
      }
      return true;
    }
    case BasisKind::kLagrange:
    case BasisKind::kCubicSpline: {
      const auto& x = params_;
      for (int j = 0; j < size_; ++j) {
        // L_j = prod_{m != j} (v - x_m) / w, w = prod_{m != j} (x_j - x_m).
        double w = 1.0;
        for (int m = 0; m < size_; ++m)
          if (m != j) w *= x[j] - x[m];
        if (size_ == 1) {
          c[0] = 1.0;
        } else if (size_ == 2) {
          const double xm = x[1 - j];
          c[3 * j + 0] = -xm / w;
          c[3 * j + 1] = 1.0 / w;
        } else {
          double xa = 0.0, xb = 0.0;
          int q = 0;
          for (int m = 0; m < 3; ++m)
            if (m != j) (q++ == 0 ? xa : xb) = x[m];
          c[3 * j + 0] = xa * xb / w;
          c[3 * j + 1] = -(xa + xb) / w;
          c[3 * j + 2] = 1.0 / w;
        }
      }
      return true;
    }
    default: return false;
  }
}

void Basis::Evaluate(double v, double* out, double* dout_dv) const noexcept {
  const int n = size_;
  if (!std::isfinite(v)) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    for (int k = 0; k < n; ++k) {
      out[k] = nan;
      if (dout_dv) dout_dv[k] = nan;
    }
    return;
  }
  switch (kind_) {
    case BasisKind::kPower: {
      const double u = v / scale_;
      for (int k = 0; k < n; ++k) {
        const int p = static_cast<int>(params_[k]);
        double up = 1.0, upm1 = 1.0;  // u^p, u^(p-1)
        for (int i = 0; i < p; ++i) {
          upm1 = up;
          up *= u;
        }
        out[k] = up;
        if (dout_dv) dout_dv[k] = p == 0 ? 0.0 : p * upm1 / scale_;
      }
      return;
    }
    case BasisKind::kChebyshev: {
      const double ds = 2.0 / (hi_ - lo_);
      const double s = (v - lo_) * ds - 1.0;
      double t0 = 1.0, t1 = s, d0 = 0.0, d1 = 1.0;
      out[0] = 1.0;
      if (dout_dv) dout_dv[0] = 0.0;
      if (n > 1) {
        out[1] = s;
        if (dout_dv) dout_dv[1] = ds;
      }
      for (int k = 2; k < n; ++k) {
        const double t2 = 2.0 * s * t1 - t0, d2 = 2.0 * t1 + 2.0 * s * d1 - d0;
        out[k] = t2;
        if (dout_dv) dout_dv[k] = d2 * ds;
        t0 = t1;
        t1 = t2;
        d0 = d1;
        d1 = d2;
      }
      return;
    }
    case BasisKind::kLagrange: {
      // L_j = w_j P_j S_j with prefix P_j = prod_{m<j}(v-x_m), suffix S_j = prod_{m>j}.
      const double* x = params_.data();
      std::array<double, kMaxBasisSize + 1> P, dP, S, dS;
      P[0] = 1.0;
      dP[0] = 0.0;
      for (int j = 0; j < n; ++j) {
        P[j + 1] = P[j] * (v - x[j]);
        dP[j + 1] = dP[j] * (v - x[j]) + P[j];
      }
      S[n] = 1.0;
      dS[n] = 0.0;
      for (int j = n - 1; j >= 0; --j) {
        S[j] = S[j + 1] * (v - x[j]);
        dS[j] = dS[j + 1] * (v - x[j]) + S[j + 1];
      }
      for (int j = 0; j < n; ++j) {
        out[j] = aux_[j] * P[j] * S[j + 1];
        if (dout_dv) dout_dv[j] = aux_[j] * (dP[j] * S[j + 1] + P[j] * dS[j + 1]);
      }
      return;
    }
    case BasisKind::kPaperSextic: {
      const double th = WrapDeg(v) * kDegToRad;
      for (int j = 0; j < 4; ++j) {
        const double* a = aux_.data() + 7 * j;
        double f = a[0], df = 0.0;
        for (int k = 1; k < 7; ++k) {
          df = df * th + f;
          f = f * th + a[k];
        }
        out[j] = f;
        if (dout_dv) dout_dv[j] = df * kDegToRad;
      }
      return;
    }
    case BasisKind::kPeriodicSpline: {
      const double h = 360.0 / n;
      const double u = WrapDeg(v) + 180.0;  // [0, 360)
      int k = static_cast<int>(u / h);
      if (k >= n) k = n - 1;
      if (k < 0) k = 0;
      const int k1 = (k + 1) % n;
      const SplineWeights w = CubicPiece(u - k * h, h);
      const double* g0 = aux_.data() + static_cast<size_t>(k) * n;
      const double* g1 = aux_.data() + static_cast<size_t>(k1) * n;
      for (int j = 0; j < n; ++j) {
        out[j] = w.m0 * g0[j] + w.m1 * g1[j];
        if (dout_dv) dout_dv[j] = w.dm0 * g0[j] + w.dm1 * g1[j];
      }
      out[k] += w.a0;
      out[k1] += w.a1;
      if (dout_dv) {
        dout_dv[k] += w.da0;
        dout_dv[k1] += w.da1;
      }
      return;
    }
    case BasisKind::kFourier:
    case BasisKind::kFourierAc: {
      const double th = WrapDeg(v) * kDegToRad;
      const double c1 = std::cos(th), s1 = std::sin(th);
      const int o = kind_ == BasisKind::kFourier ? 0 : -1;  // index shift: the AC basis has no constant
      if (o == 0) {
        out[0] = 1.0;
        if (dout_dv) dout_dv[0] = 0.0;
      }
      double ck = 1.0, sk = 0.0;
      for (int k = 1; k <= order_; ++k) {
        const double cn = ck * c1 - sk * s1, sn = sk * c1 + ck * s1;
        ck = cn;
        sk = sn;
        out[2 * k - 1 + o] = ck;
        out[2 * k + o] = sk;
        if (dout_dv) {
          dout_dv[2 * k - 1 + o] = -k * sk * kDegToRad;
          dout_dv[2 * k + o] = k * ck * kDegToRad;
        }
      }
      return;
    }
    case BasisKind::kCubicSpline: {
      const double* x = params_.data();
      if (v <= x[0] || v >= x[n - 1]) {
        // Linear extrapolation with the end slope (natural: S'' = 0 at the ends, so C2).
        const bool left = v <= x[0];
        const int k = left ? 0 : n - 2;
        const double h = x[k + 1] - x[k];
        const SplineWeights w = CubicPiece(left ? 0.0 : h, h);
        const double dv = v - (left ? x[0] : x[n - 1]);
        const double* g0 = aux_.data() + static_cast<size_t>(k) * n;
        const double* g1 = aux_.data() + static_cast<size_t>(k + 1) * n;
        for (int j = 0; j < n; ++j) {
          const double slope = w.dm0 * g0[j] + w.dm1 * g1[j] + (j == k ? w.da0 : 0.0) + (j == k + 1 ? w.da1 : 0.0);
          const double node = (j == (left ? 0 : n - 1)) ? 1.0 : 0.0;
          out[j] = node + slope * dv;
          if (dout_dv) dout_dv[j] = slope;
        }
        return;
      }
      // Interval k with x_k <= v < x_{k+1} (binary search).
      const int k = static_cast<int>(std::upper_bound(x, x + n, v) - x) - 1;
      const double h = x[k + 1] - x[k];
      const SplineWeights w = CubicPiece(v - x[k], h);
      const double* g0 = aux_.data() + static_cast<size_t>(k) * n;
      const double* g1 = aux_.data() + static_cast<size_t>(k + 1) * n;
      for (int j = 0; j < n; ++j) {
        out[j] = w.m0 * g0[j] + w.m1 * g1[j];
        if (dout_dv) dout_dv[j] = w.dm0 * g0[j] + w.dm1 * g1[j];
      }
      out[k] += w.a0;
      out[k + 1] += w.a1;
      if (dout_dv) {
        dout_dv[k] += w.da0;
        dout_dv[k + 1] += w.da1;
      }
      return;
    }
    case BasisKind::kCosine: {
      // The wrapped difference keeps n (theta - phase) small for any theta.
      const double a = order_ * WrapDeg(v - lo_) * kDegToRad;
      out[0] = std::cos(a);
      if (dout_dv) dout_dv[0] = -order_ * std::sin(a) * kDegToRad;
      return;
    }
    case BasisKind::kHarmonics:
      for (int k = 0; k < n; ++k) {
        const double h = params_[2 * k];
        const double a = h * WrapDeg(v - params_[2 * k + 1]) * kDegToRad;
        out[k] = std::cos(a);
        if (dout_dv) dout_dv[k] = -h * std::sin(a) * kDegToRad;
      }
      return;
    case BasisKind::kIndicator: {
      const double r = std::round(v);
      for (int k = 0; k < n; ++k) {
        out[k] = r == params_[k] ? 1.0 : 0.0;
        if (dout_dv) dout_dv[k] = 0.0;
      }
      return;
    }
  }
}

}  // namespace libfit::model

// One-dimensional basis families of the general deflection model.
//
// A Basis maps one input variable v (in the unit of its log column: mm, deg,
// kg, ...) to size() function values. All preparation (spline matrices) happens
// in the factory functions; Evaluate() is noexcept and never allocates, so the
// runtime module calls it every control cycle.
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

namespace libfit::model {

// Bounds on the per-cycle scratch used by Evaluate callers (stack arrays).
inline constexpr int kMaxBasisSize = 32;  // functions in one 1-D basis
// Highest harmonic of a Cosine basis: N/2 of N <= kMaxBasisSize directions
// (and the Fourier bases' own limit), so the load-time check of z' over a
// theta grid (runtime comp_file.cpp) still samples it.
inline constexpr int kMaxCosineHarmonic = kMaxBasisSize / 2;
inline constexpr int kMaxFactors = 4;     // 1-D factors in one term block

enum class BasisKind : int {
  kPower = 0,           // u^k for k in powers(), u = v / scale
  kChebyshev = 1,       // T_k(s), k = 0..n-1, s = 2 (v - lo) / (hi - lo) - 1
  kLagrange = 2,        // cardinal polynomials through nodes() (v units)
  kPaperSextic = 3,     // paper Eq. 6-7: 4 cardinal sextics in theta, v in deg
  kPeriodicSpline = 4,  // N cardinal periodic cubic splines, nodes equally spaced over 360 deg
  kFourier = 5,         // 1, cos(th), sin(th), cos(2 th), sin(2 th), ... up to k = n, v in deg
  kCubicSpline = 6,     // natural cubic spline cardinal basis at nodes(); linear outside
  kIndicator = 7,       // categorical channel: 1 where round(v) == level, per level
  kFourierAc = 8,       // cos(th), sin(th), ..., cos(n th), sin(n th): Fourier without the constant, v in deg
  kCosine = 9,          // cos(n (th - phase)): one harmonic at one phase, v and phase in deg
  kHarmonics = 10,      // cos(n_k (th - phase_k)), k = 0..size-1: chosen harmonics at chosen phases, deg
};

const char* ToString(BasisKind kind) noexcept;
bool BasisKindFromString(const std::string& name, BasisKind* kind) noexcept;

class Basis {
 public:
  Basis() = default;

  // Factories (configuration time; throw std::invalid_argument on bad input).
  static Basis Power(std::vector<int> powers, double scale);
  static Basis Chebyshev(int n, double lo, double hi);
  static Basis Lagrange(std::vector<double> nodes);
  static Basis PaperSextic();
  static Basis PeriodicSpline(int n_nodes);
  static Basis Fourier(int n_harmonics);
  // Without the constant: a periodic function of theta that a tracker can
  // tell from the stations' vertical offsets (e.g. the axial runout of theta).
  static Basis FourierAc(int n_harmonics);
  // One function, cos(n (theta - phase_deg)): the harmonic N/2 that N
  // equally spaced directions see (alternating in sign at them) without its
  // sine, which vanishes at every one of them and so is not in the data.
  static Basis Cosine(int harmonic, double phase_deg);
  // Several such functions, cos(n_k (theta - phase_k)) for the given
  // (n_k, phase_k deg) pairs (sin n theta is phase 90 / n): the harmonics a
  // base model's theta basis lacks at the measured directions (diag's
  // completion candidates), no more.
  static Basis Harmonics(const std::vector<std::pair<int, double>>& harmonic_phase_deg);
  static Basis CubicSpline(std::vector<double> nodes);
  static Basis Indicator(std::vector<double> levels);

  BasisKind kind() const noexcept { return kind_; }
  int size() const noexcept { return size_; }
  // Parameters as stored in the compensation file: powers (kPower), nodes
  // (kLagrange, kCubicSpline), levels (kIndicator), n_0, phase_0 deg, n_1,
  // phase_1, ... (kHarmonics), else empty.
  const std::vector<double>& params() const noexcept { return params_; }
  double scale() const noexcept { return scale_; }  // kPower
  double lo() const noexcept { return lo_; }        // kChebyshev
  double hi() const noexcept { return hi_; }        // kChebyshev
  int order() const noexcept { return order_; }     // kChebyshev n, kPeriodicSpline N, kFourier n, kCosine n, kHarmonics max n
  double phase_deg() const noexcept { return lo_; } // kCosine
  bool periodic() const noexcept;                   // theta bases: input wraps every 360 deg

  // out[0..size()) = B_k(v); dout_dv (may be null) = dB_k/dv per unit of v.
  void Evaluate(double v, double* out, double* dout_dv) const noexcept;

  // True when every function is a polynomial in v of degree <= 2 (this
  // enables the closed-form forward kinematics when v is z).
  bool IsQuadraticPolynomial() const noexcept;

  // When IsQuadraticPolynomial(): c[3 k + p] = coefficient of v^p in B_k(v)
  // (p = 0..2, 3 * size() entries, exact expansion, not sampled). Returns
  // false (c untouched) otherwise.
  bool QuadraticCoefficients(double* c) const noexcept;

 private:
  BasisKind kind_ = BasisKind::kPower;
  int size_ = 0;
  int order_ = 0;
  double scale_ = 1.0, lo_ = 0.0, hi_ = 1.0;
  std::vector<double> params_;
  // Precomputed: spline second-derivative maps (size x size, row-major),
  // Lagrange denominators.
  std::vector<double> aux_;
};

// Wraps an angle in degrees to [-180, 180), exactly. Inline: it runs in every
// control cycle. The usual one-turn cases need no library call: for v in
// [180, 540) v - 360 is exact (Sterbenz), likewise v + 360 on [-540, -180);
// otherwise std::remainder (exact) with +180 mapped to -180.
// WrapDegFar (basis.cpp) is the out-of-line std::remainder branch, so the
// inline part stays a few compares wherever it is expanded.
double WrapDegFar(double theta_deg) noexcept;
inline double WrapDeg(double theta_deg) noexcept {
  if (theta_deg >= -180.0 && theta_deg < 180.0) return theta_deg;
  if (theta_deg >= 180.0 && theta_deg < 540.0) return theta_deg - 360.0;
  if (theta_deg >= -540.0 && theta_deg < -180.0) return theta_deg + 360.0;
  return WrapDegFar(theta_deg);
}

}  // namespace libfit::model

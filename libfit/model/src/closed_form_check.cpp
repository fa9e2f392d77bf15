#include "libfit/model/closed_form_check.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <random>
#include <stdexcept>

namespace libfit::model {
namespace {

constexpr double kPi = std::numbers::pi;

double MaxAbs(const std::array<double, 4>& d) {
  double m = 0.0;
  for (double x : d) m = std::max(m, std::abs(x));
  return m > 0.0 ? m : 1.0;
}

// Printed symbols under Eq. 7's order from node values in the text's order:
// delta_i1 = f(+-pi) = d[3], delta_i2 = f(-pi/2) = d[0], delta_i3 = f(0) = d[1], delta_i4 = f(pi/2) = d[2].
std::array<double, 4> Eq7Symbols(const std::array<double, 4>& d) { return {d[3], d[0], d[1], d[2]}; }

const char* A1Name(A1Form a1) {
  switch (a1) {
    case A1Form::kImplemented: return "implemented (derived)";
    case A1Form::kEq6: return "printed, a1 per Eq. 6";
    case A1Form::kEq17: return "printed, a1 per Eq. 17";
  }
  return "?";
}

}  // namespace

const char* ToString(Condition c) noexcept {
  switch (c) {
    case Condition::kNodeValues: return "node_values";
    case Condition::kPeriodicValue: return "periodic_value";
    case Condition::kC1AtPi: return "c1_at_pi";
    case Condition::kZeroSlopeAtPi: return "zero_slope_at_pi";
  }
  return "unknown";
}

SexticCoeffs PrintedSexticCoefficients(const std::array<double, 4>& s, A1Form a1) {
  if (a1 == A1Form::kImplemented) return PaperSexticCoefficients(s);
  const double pi = kPi, pi2 = pi * pi, pi3 = pi2 * pi, pi4 = pi3 * pi, pi5 = pi4 * pi, pi6 = pi5 * pi;
  SexticCoeffs a;
  const double a1num = 4.0 * (-7.0 * s[0] + 8.0 * s[1] - 9.0 * s[2] + 8.0 * s[3]);
  a[0] = a1 == A1Form::kEq6 ? a1num / (9.0 * pi5) : a1num / (9.0 * pi6);
  a[1] = 16.0 * (s[2] - s[0]) / (9.0 * pi5);
  a[2] = (47.0 * s[3] - 64.0 * s[2] + 81.0 * s[1] - 64.0 * s[0]) / (9.0 * pi4);
  a[3] = 32.0 * (s[0] - s[2]) / (9.0 * pi3);
  a[4] = 2.0 * (-5.0 * s[3] + 16.0 * s[2] - 27.0 * s[1] + 16.0 * s[0]) / (9.0 * pi2);
  a[5] = 16.0 * (s[2] - s[0]) / (9.0 * pi);
  a[6] = s[1];
  return a;
}

std::array<double, 4> NodeThetasRad(NodeOrder order) noexcept {
  if (order == NodeOrder::kText) return {-kPi / 2, 0.0, kPi / 2, kPi};
  return {kPi, -kPi / 2, 0.0, kPi / 2};
}

SexticCoeffs SolveSexticConditions(const std::array<double, 4>& d) {
  using R = long double;
  const R pi = std::numbers::pi_v<long double>;
  R m[7][8] = {};
  const R nodes[4] = {-pi / 2, 0, pi / 2, pi};
  auto pw = [](R x, int p) {
    R r = 1;
    for (int i = 0; i < p; ++i) r *= x;
    return r;
  };
  for (int j = 0; j < 4; ++j) {  // f(theta_j) = d_j
    for (int k = 0; k < 7; ++k) m[j][k] = pw(nodes[j], 6 - k);
    m[j][7] = d[j];
  }
  for (int k = 0; k < 7; ++k) {
    const int p = 6 - k;
    m[4][k] = pw(-pi, p) - pw(pi, p);                                   // f(-pi) - f(pi) = 0
    m[5][k] = p == 0 ? 0 : p * (pw(-pi, p - 1) - pw(pi, p - 1));        // f'(-pi) - f'(pi) = 0
    m[6][k] = p == 0 ? 0 : p * pw(pi, p - 1);                           // f'(pi) = 0
  }
  for (int c = 0; c < 7; ++c) {
    int piv = c;
    for (int r = c + 1; r < 7; ++r)
      if (std::fabs(m[r][c]) > std::fabs(m[piv][c])) piv = r;
    if (m[piv][c] == 0) throw std::runtime_error("closed form: singular condition system");
    for (int k = 0; k < 8; ++k) std::swap(m[c][k], m[piv][k]);
    for (int r = c + 1; r < 7; ++r) {
      const R f = m[r][c] / m[c][c];
      for (int k = c; k < 8; ++k) m[r][k] -= f * m[c][k];
    }
  }
  R x[7];
  for (int r = 6; r >= 0; --r) {
    R s = m[r][7];
    for (int k = r + 1; k < 7; ++k) s -= m[r][k] * x[k];
    x[r] = s / m[r][r];
  }
  SexticCoeffs a;
  for (int k = 0; k < 7; ++k) a[k] = static_cast<double>(x[k]);
  return a;
}

std::array<double, kNumConditions> ConditionRelErrors(const SexticCoeffs& a, const std::array<double, 4>& sym,
                                                      NodeOrder order) noexcept {
  const double scale = MaxAbs(sym);
  const auto th = NodeThetasRad(order);
  std::array<double, kNumConditions> e{};
  for (int j = 0; j < 4; ++j) e[0] = std::max(e[0], std::abs(EvaluateSextic(a, th[j]) - sym[j]));
  if (order == NodeOrder::kEq7) e[0] = std::max(e[0], std::abs(EvaluateSextic(a, -kPi) - sym[0]));  // "theta = -pi, pi"
  double dm = 0.0, dp = 0.0;
  const double fm = EvaluateSextic(a, -kPi, &dm), fp = EvaluateSextic(a, kPi, &dp);
  e[1] = std::abs(fm - fp);
  e[2] = std::abs(dm - dp) * kPi;
  e[3] = std::max(std::abs(dm), std::abs(dp)) * kPi;
  for (double& x : e) x /= scale;
  return e;
}

std::string ImplementedCoefficientExpression(int k) {
  if (k < 1 || k > 7) throw std::invalid_argument("coefficient index must be 1..7");
  const int m = 7 - k;  // power of pi in the denominator
  long long n[4];
  for (int j = 0; j < 4; ++j) {
    std::array<double, 4> e{};
    e[j] = 1.0;
    const double v = PaperSexticCoefficients(e)[k - 1] * 9.0 * std::pow(kPi, m);
    n[j] = std::llround(v);
    if (std::abs(v - static_cast<double>(n[j])) > 1e-9 * std::max(1.0, std::abs(v)))
      return "a" + std::to_string(k) + " = (not of the form integer combination / (9 pi^" + std::to_string(m) + "))";
  }
  long long g = 0;
  for (long long x : n) g = std::gcd(g, std::llabs(x));
  if (g == 0) return "a" + std::to_string(k) + " = 0";
  const long long g9 = std::gcd(g, 9LL);
  const long long num = g / g9, den = 9 / g9;
  std::string terms;
  int count = 0;
  for (int j = 0; j < 4; ++j) {
    const long long c = n[j] / g;
    if (c == 0) continue;
    const long long ac = std::llabs(c);
    if (count == 0) terms += c < 0 ? "-" : "";
    else terms += c < 0 ? " - " : " + ";
    if (ac != 1) terms += std::to_string(ac) + " ";
    terms += "d_i" + std::to_string(j + 1);
    ++count;
  }
  std::string s = "a" + std::to_string(k) + " = ";
  if (num != 1) s += std::to_string(num);
  s += (num != 1 || count > 1) ? "(" + terms + ")" : terms;
  std::string denom;
  if (den != 1) denom += std::to_string(den);
  if (m > 0) denom += (denom.empty() ? "" : " ") + std::string("pi") + (m > 1 ? "^" + std::to_string(m) : "");
  if (!denom.empty()) s += (den != 1 && m > 0) ? "/(" + denom + ")" : "/" + denom;
  return s;
}

ClosedFormReport CheckClosedForm(int trials, std::uint64_t seed) {
  if (trials < 1) throw std::invalid_argument("closed form check: trials must be >= 1");
  ClosedFormReport rep;
  rep.trials = trials;
  rep.seed = seed;
  const std::pair<A1Form, NodeOrder> variants[] = {
      {A1Form::kImplemented, NodeOrder::kText}, {A1Form::kEq6, NodeOrder::kText}, {A1Form::kEq17, NodeOrder::kText},
      {A1Form::kEq6, NodeOrder::kEq7},          {A1Form::kEq17, NodeOrder::kEq7}};
  for (const auto& [a1, order] : variants) {
    VariantResult v;
    v.a1 = a1;
    v.order = order;
    v.name = std::string(A1Name(a1)) + (order == NodeOrder::kText ? ", text node order" : ", Eq. 7 node order");
    rep.variants.push_back(v);
  }
  const char* printed[8] = {"4(-7 d_i1 + 8 d_i2 - 9 d_i3 + 8 d_i4)/(9 pi^5)",
                            "4(-7 d_i1 + 8 d_i2 - 9 d_i3 + 8 d_i4)/(9 pi^6)",
                            "16(d_i3 - d_i1)/(9 pi^5)",
                            "(47 d_i4 - 64 d_i3 + 81 d_i2 - 64 d_i1)/(9 pi^4)",
                            "32(d_i1 - d_i3)/(9 pi^3)",
                            "2(-5 d_i4 + 16 d_i3 - 27 d_i2 + 16 d_i1)/(9 pi^2)",
                            "16(d_i3 - d_i1)/(9 pi)",
                            "d_i2"};
  const char* names[8] = {"a1 (Eq. 6)", "a1 (Eq. 17)", "a2", "a3", "a4", "a5", "a6", "a7"};
  for (int c = 0; c < 8; ++c) {
    CoefficientResult r;
    r.name = names[c];
    r.printed = printed[c];
    rep.coefficients.push_back(r);
  }

  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(-50.0, 50.0);
  for (int t = 0; t < trials; ++t) {
    std::array<double, 4> d;
    for (double& x : d) x = U(rng);
    const double scale = MaxAbs(d);
    for (auto& v : rep.variants) {
      const std::array<double, 4> sym = v.order == NodeOrder::kText ? d : Eq7Symbols(d);
      const auto e = ConditionRelErrors(PrintedSexticCoefficients(sym, v.a1), sym, v.order);
      for (int c = 0; c < kNumConditions; ++c) v.max_rel_error[c] = std::max(v.max_rel_error[c], e[c]);
    }
    const SexticCoeffs ref = SolveSexticConditions(d);
    const SexticCoeffs impl = PaperSexticCoefficients(d);
    const SexticCoeffs p6t = PrintedSexticCoefficients(d, A1Form::kEq6), p17t = PrintedSexticCoefficients(d, A1Form::kEq17);
    const SexticCoeffs p6e = PrintedSexticCoefficients(Eq7Symbols(d), A1Form::kEq6);
    const SexticCoeffs p17e = PrintedSexticCoefficients(Eq7Symbols(d), A1Form::kEq17);
    auto dev = [&](double x, int k) { return std::abs(x - ref[k]) * std::pow(kPi, 6 - k) / scale; };
    for (int k = 0; k < 7; ++k) rep.implemented_vs_reference = std::max(rep.implemented_vs_reference, dev(impl[k], k));
    auto& cs = rep.coefficients;
    cs[0].max_rel_dev_text = std::max(cs[0].max_rel_dev_text, dev(p6t[0], 0));
    cs[0].max_rel_dev_eq7 = std::max(cs[0].max_rel_dev_eq7, dev(p6e[0], 0));
    cs[1].max_rel_dev_text = std::max(cs[1].max_rel_dev_text, dev(p17t[0], 0));
    cs[1].max_rel_dev_eq7 = std::max(cs[1].max_rel_dev_eq7, dev(p17e[0], 0));
    for (int k = 1; k < 7; ++k) {
      cs[k + 1].max_rel_dev_text = std::max(cs[k + 1].max_rel_dev_text, dev(p17t[k], k));
      cs[k + 1].max_rel_dev_eq7 = std::max(cs[k + 1].max_rel_dev_eq7, dev(p17e[k], k));
    }
  }
  for (auto& v : rep.variants) {
    v.all_pass = true;
    for (int c = 0; c < kNumConditions; ++c) {
      v.pass[c] = v.max_rel_error[c] <= rep.tolerance;
      v.all_pass = v.all_pass && v.pass[c];
    }
  }
  for (auto& c : rep.coefficients) {
    c.matches_text = c.max_rel_dev_text <= rep.tolerance;
    c.matches_eq7 = c.max_rel_dev_eq7 <= rep.tolerance;
    if (!c.matches_text) rep.misprinted.push_back(c.name);
  }
  for (int k = 1; k <= 7; ++k) {
    // coefficients[0..1] are a1, coefficients[k] (k >= 2) is a_k
    const bool wrong = k == 1 ? (!rep.coefficients[0].matches_text || !rep.coefficients[1].matches_text)
                              : !rep.coefficients[k].matches_text;
    if (wrong) rep.corrected.push_back(ImplementedCoefficientExpression(k));
  }
  rep.implemented_pass = rep.variants[0].all_pass && rep.implemented_vs_reference <= rep.tolerance;
  return rep;
}

}  // namespace libfit::model

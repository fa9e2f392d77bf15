// Validation of the paper's printed closed form (Eq. 6-7 and Eq. 17) against
// the conditions the sextic f(theta) = sum a_k theta^(7-k) must meet. Shared by
// `deflect validate` and tests/model. Offline use (allocates, not real-time).
//
// Conditions (theta in rad, node values d_j):
//   node values     f(theta_j) = d_j at the four nodes
//   periodic value  f(-pi) = f(pi)
//   C1 at +-pi      f'(-pi) = f'(pi)      (no joint-velocity jump across the wrap)
//   zero slope      f'(+-pi) = 0          (the 7th condition: the first six leave
//                                          a6 free; the printed a2, a4, a6 pick this)
// Relative error of a condition: |residual| / max_j |d_j|, derivative
// residuals taken per unit of s = theta / pi (i.e. times pi).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "libfit/model/paper.hpp"

namespace libfit::model {

// Which node sits under delta_i1..delta_i4.
enum class NodeOrder : int {
  kText = 0,  // Section 3.1: -pi/2, 0, pi/2, pi
  kEq7 = 1,   // Eq. 7: +-pi, -pi/2, 0, pi/2
};

// Which a1 to use; a2..a7 are the print (identical in Eq. 6 and Eq. 17).
enum class A1Form : int {
  kImplemented = 0,  // PaperSexticCoefficients (derived; all seven coefficients)
  kEq6 = 1,          // 4(-7 d1 + 8 d2 - 9 d3 + 8 d4) / (9 pi^5)
  kEq17 = 2,         // 4(-7 d1 + 8 d2 - 9 d3 + 8 d4) / (9 pi^6)
};

enum class Condition : int { kNodeValues = 0, kPeriodicValue = 1, kC1AtPi = 2, kZeroSlopeAtPi = 3 };
inline constexpr int kNumConditions = 4;
const char* ToString(Condition c) noexcept;

inline constexpr double kClosedFormRelTol = 1e-12;

// Coefficients as printed, applied literally to the symbols delta_i1..delta_i4 = sym[0..3]
// (kImplemented: PaperSexticCoefficients(sym)).
SexticCoeffs PrintedSexticCoefficients(const std::array<double, 4>& sym, A1Form a1);

// Node values per node order: theta (rad) of symbol j; kEq7 puts symbol 0 at both -pi and pi.
std::array<double, 4> NodeThetasRad(NodeOrder order) noexcept;

// Reference: the seven conditions solved numerically as a 7x7 linear system
// (Gaussian elimination with partial pivoting, long double) for node values d
// in the text's order. Independent of PaperSexticCoefficients.
SexticCoeffs SolveSexticConditions(const std::array<double, 4>& d);

// Residuals of the conditions for coefficients a whose symbols are sym under order.
std::array<double, kNumConditions> ConditionRelErrors(const SexticCoeffs& a, const std::array<double, 4>& sym,
                                                      NodeOrder order) noexcept;

struct VariantResult {
  std::string name;          // e.g. "printed a1 (Eq. 17), text order"
  A1Form a1 = A1Form::kImplemented;
  NodeOrder order = NodeOrder::kText;
  std::array<double, kNumConditions> max_rel_error{};
  std::array<bool, kNumConditions> pass{};
  bool all_pass = false;
};

struct CoefficientResult {
  std::string name;      // "a1 (Eq. 6)", "a1 (Eq. 17)", "a2" .. "a7"
  std::string printed;   // the printed expression
  // max over trials of |printed - reference| * pi^(7-k) / max|d|, with the
  // printed symbols read in the text's order and in Eq. 7's order.
  double max_rel_dev_text = 0.0, max_rel_dev_eq7 = 0.0;
  bool matches_text = false, matches_eq7 = false;
};

struct ClosedFormReport {
  int trials = 0;
  std::uint64_t seed = 0;
  double tolerance = kClosedFormRelTol;
  std::vector<VariantResult> variants;           // variants[0] is the implemented form
  std::vector<CoefficientResult> coefficients;   // printed vs reference, text order
  // Implemented (derived) vs the numerical reference solve, max relative deviation.
  double implemented_vs_reference = 0.0;
  std::vector<std::string> misprinted;           // names from coefficients that fail in text order
  std::vector<std::string> corrected;            // "a1 = 4(8 d_i1 - 9 d_i2 + 8 d_i3 - 7 d_i4)/(9 pi^6)", from the code
  bool implemented_pass = false;                 // every condition and the reference match within tolerance
};

// Runs the check on `trials` random delta sets (uniform in [-50, 50] mm), seeded.
ClosedFormReport CheckClosedForm(int trials = 1000, std::uint64_t seed = 20051);

// Expression of coefficient k (1..7) of PaperSexticCoefficients, recovered from
// the code by probing unit deltas: "a<k> = n(c1 d_i1 + ... )/(9 pi^m)".
std::string ImplementedCoefficientExpression(int k);

}  // namespace libfit::model

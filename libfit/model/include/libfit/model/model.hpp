// The general static deflection model: a sum of term blocks, each block the
// tensor product of 1-D bases in model variables, linear in its coefficients.
//
//   dz(v) = sum_b sum_{k1..kn} c_b[k1..kn] * B_b1,k1(v_b1) * ... * B_bn,kn(v_bn)
//
// dz is the downward sag in mm at the motor z (docs/model.md): the
// compensated command z' solves z' - dz(z') = z_r (SolveMotorZ, the runtime's
// default); Forward() inverts the paper's Eq. 9, z' = z_r + dz(z_r). The paper's model (Eq. 5-8) is one block x^2 (x) Lagrange-z
// (x) paper sextic in theta, whose 12 coefficients are delta_ij (paper.hpp).
//
// Variables are slots of one input array in the units of the log columns:
// slot 0 z_mm, slot 1 x_mm, slot 2 theta_deg, then extra channels by name
// (T_mm, payload_kg, ...). Evaluation is noexcept and allocation-free.
#pragma once

#include <array>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "libfit/model/basis.hpp"
#include "libfit/model/detail/compiled.hpp"

namespace libfit::model {

inline constexpr int kSlotZ = 0;      // z_mm: z_r for dz, z' for Forward
inline constexpr int kSlotX = 1;      // x_mm
inline constexpr int kSlotTheta = 2;  // theta_deg
inline constexpr int kMaxVariables = 16;

// What a block's value is (Block::axis): the sag (every exported block), or a
// displacement of the reflector along the robot base frame's X or Y (mm).
inline constexpr int kAxisX = 0;
inline constexpr int kAxisY = 1;
inline constexpr int kAxisSag = 2;

struct Factor {
  int variable = 0;  // slot index
  Basis basis;
};

// A linear tie of one coefficient to coefficients fitted freely (Block::links):
// c[coefficient] = sum over its links of weight * c_block[source] (block: an
// earlier block's index, or -1 for this block); one link of weight 0 holds
// a coefficient at zero.
struct Link {
  int coefficient = 0;  // index within the linked block
  int block = -1;
  int source = 0;       // index within `block`
  double weight = 0.0;
};

struct Block {
  std::string name;              // e.g. "paper", "x^3 bending", "rail(T_mm)"
  std::vector<Factor> factors;   // 1..kMaxFactors; coefficients are row-major, last factor fastest
  bool compensable = true;       // false: nuisance, fitted but not exported
  int offset = 0;                // index of the block's first coefficient (set by Model)
  int size = 0;                  // product of factor sizes (set by Model)
  // Fit-time structure, not used by evaluation nor stored in compensation
  // files: >= 0 when this block scales block `scales` (e.g. the sag times a
  // payload): its first factor holds the scale functions s_j(v), its other
  // factors are that block's, and the fit ties its coefficients,
  // c[j n + i] = k_j c_scales[i] (n: that block's size, k_j free).
  int scales = -1;
  // Fit-time structure too: kAxisX / kAxisY make the block a horizontal
  // displacement of the reflector (the lateral part of an axis' tilt, ISO
  // 230-1), which the fit estimates so that it does not bend the trackers'
  // registration. Such a block is never compensable nor a scaling block, and
  // Evaluate, Forward, SolveMotorZ and the sag's DesignRow do not see it.
  int axis = kAxisSag;
  // Fit-time structure too: coefficients of this block that are linear
  // combinations of free ones (a rigid tilt: its lateral part and its lever
  // about the theta axis follow from one tilt function). Sources are neither
  // linked nor in a scaling block; a scaling block has no links and scales
  // no block with links. Evaluation uses the coefficients as they are.
  std::vector<Link> links = {};
};

enum class ForwardStatus : int {
  kOk = 0,
  kNonFinite = 1,       // input or result not finite
  kNotInvertible = 2,   // dz'/dz_r <= 0 met, or no root in the bracket
  kNotConverged = 3,    // general solve: bracket wider than the tolerance after kMaxForwardIterations
};
const char* ToString(ForwardStatus status) noexcept;

struct ForwardResult {
  ForwardStatus status = ForwardStatus::kOk;
  double z_r_mm = 0.0;
  int iterations = 0;
};

class Model {
 public:
  Model() = default;
  // Copies and moves recompile the destination (Compile()): it has no
  // outstanding coefficients() references. Write through a reference taken
  // before an assignment to the model only after calling coefficients() again.
  Model(const Model& other);
  Model(Model&& other) noexcept;
  Model& operator=(const Model& other);
  Model& operator=(Model&& other) noexcept;
  ~Model() = default;
  // Default: the slots z_mm, x_mm, theta_deg and no blocks.
  // variables: names of the slots; the first three must be z_mm, x_mm, theta_deg.
  explicit Model(std::vector<std::string> variables);

  // Configuration time: adds a block (throws std::invalid_argument on a bad
  // factor) and appends its coefficients, initialised to zero. Returns its index.
  int AddBlock(Block block);
  // Adds a variable slot if not present; returns its index.
  int AddVariable(const std::string& name);
  int FindVariable(const std::string& name) const noexcept;  // -1 if absent

  const std::vector<std::string>& variables() const noexcept { return variables_; }
  const std::vector<Block>& blocks() const noexcept { return blocks_; }
  // The mutable overload marks the compiled form stale (Evaluate/Forward use
  // the generic path until Compile()).
  std::vector<double>& coefficients() noexcept {
    dirty_ = true;
    return coeffs_;
  }
  const std::vector<double>& coefficients() const noexcept { return coeffs_; }
  int num_coefficients() const noexcept { return static_cast<int>(coeffs_.size()); }
  int num_variables() const noexcept { return static_cast<int>(variables_.size()); }

  // dz in mm at the input in[0..num_variables()). J_dz_in (may be null,
  // num_variables() entries) receives d(dz)/d(in[k]) per unit of slot k
  // (mm/mm, mm/deg, ...). Non-finite input gives a non-finite result.
  double Evaluate(const double* in, double* J_dz_in = nullptr) const noexcept {
    // Inline dispatch: the per-cycle path reaches the fixed kernels directly.
    return all_fixed_ && !dirty_ ? EvaluateFixed(in, J_dz_in, false) : EvaluateMasked(in, J_dz_in, false, false);
  }

  // The design row: row[k] = d(dz)/d(c_k), so dz = row . c (num_coefficients()).
  // Blocks not in mask (mask may be null = all) get zeros; so do blocks of
  // another axis: axis kAxisX / kAxisY gives the horizontal displacement's row.
  void DesignRow(const double* in, double* row, const bool* block_mask = nullptr, int axis = kAxisSag) const noexcept;
  // Some block is a horizontal displacement (Block::axis).
  bool HasHorizontal() const noexcept { return has_horizontal_; }

  // Same as Evaluate over the blocks with compensable == true only.
  double EvaluateCompensable(const double* in, double* J_dz_in = nullptr) const noexcept;

  // Forward kinematics (paper Section 3.2): given in[kSlotZ] = z' (commanded),
  // solve z' = z_r + dz(z_r, ...) for z_r, dz over all blocks (as Evaluate).
  // When dz is quadratic in z (QuadraticInZ()), the numerically stable root
  // z_r = -2C / (B + sqrt(B^2 - 4AC)) of Eq. 10 is used (no A ~ 0 branch
  // needed; 1 iteration). Otherwise a safeguarded Newton iteration inside a
  // bracket (start z' -+ (|dz(z')| + 1 mm), doubled at most 8 times): a step
  // is Newton only if it stays inside the bracket and the previous step
  // halved it, else bisection, so the bracket halves at least every second
  // step and kMaxForwardIterations bounds the work (see docs/model.md).
  // kNotInvertible when dz'/dz_r = 1 + d(dz)/dz <= 0 at the root or no root
  // is bracketed; kNonFinite for non-finite input (slots the model reads).
  static constexpr int kMaxForwardIterations = 100;
  static constexpr double kForwardTolMm = 1e-11;
  ForwardResult Forward(const double* in) const noexcept;

  // The exact inverse when dz is the sag at the motor z (how the contract
  // fits it): given in[kSlotZ] = z_r, the motor command z' with
  // z' - dz(z', ...) = z_r (the fork, sagging dz(z'), lands at z_r).
  // Returns z' in ForwardResult::z_r_mm; same solvers and statuses as
  // Forward, with slope 1 - d(dz)/dz (kNotInvertible when <= 0).
  ForwardResult SolveMotorZ(const double* in) const noexcept;

  // True when every block has at most one z factor and it IsQuadraticPolynomial.
  bool QuadraticInZ() const noexcept { return quadratic_in_z_; }

  // Configuration time: contracts each block with its coefficients into a
  // dense tensor over the monomials of its polynomial factors (Power,
  // Chebyshev <= 8, Lagrange, PaperSextic, 2-node CubicSpline), at most one
  // other factor (Fourier, splines, indicator) kept as its basis values (a
  // "dot" axis), evaluated by nested Horner (value and Jacobian in one pass).
  // Blocks with <= 2 contraction axes (the paper block: x^2 times 3 x 7 in
  // z, theta) get fixed-shape kernels (Estrin along the last axis; Horner
  // for the Jacobian when the target has FMA). Allocation-free; call after the last
  // coefficient change (copies do it themselves). Results agree with the
  // generic path to rounding (tests/model/compiled_test.cpp).
  void Compile() noexcept;
  // True when Compile() ran after the last mutation (some blocks may still
  // be generic: those that are not polynomial).
  bool IsCompiled() const noexcept { return !dirty_; }
  // Evaluate/Forward through the generic tensor-product path (reference for tests).
  double EvaluateGeneric(const double* in, double* J_dz_in = nullptr) const noexcept;
  ForwardResult ForwardGeneric(const double* in) const noexcept;

 private:
  void ClearMovedFrom() noexcept;
  void PrepareCompiled(const Block& block);
  double EvaluateCompiledBlock(const detail::CompiledBlock& cb, const Block& b, const double* in,
                               double* J_dz_in) const noexcept;
  template <int NF>
  double EvaluateCompiledBlockNF(const detail::CompiledBlock& cb, const Block& b, const double* in,
                                 double* J_dz_in) const noexcept;
  // Solvers of in[kSlotZ] = z + sign dz(z): sign +1 Forward, -1 SolveMotorZ.
  ForwardResult Solve(const double* in, double sign) const noexcept;
  ForwardResult ForwardCompiled(const double* in, double sign) const noexcept;
  // forward_fixed_: every block is z-free or has z as the outer axis of a fixed kernel.
  ForwardResult ForwardFixed(const double* in, double sign) const noexcept;
  double EvaluateMasked(const double* in, double* J_dz_in, bool compensable_only, bool generic) const noexcept;
  // Every block has a fixed kernel (all_fixed_): a short path, no generic frame.
  double EvaluateFixed(const double* in, double* J_dz_in, bool compensable_only) const noexcept;
  bool UsedInputsFinite(const double* in) const noexcept;
  ForwardResult ForwardQuadratic(const double* in, double sign) const noexcept;
  ForwardResult ForwardBracketed(const double* in, double sign) const noexcept;
  std::vector<std::string> variables_ = {"z_mm", "x_mm", "theta_deg"};
  std::vector<Block> blocks_;
  std::vector<double> coeffs_;
  bool quadratic_in_z_ = true;
  bool has_horizontal_ = false;
  // Per block: index of its z factor (-1: none) and the offset of that
  // factor's polynomial coefficients in z_poly_ (3 per function, Basis::QuadraticCoefficients).
  std::vector<int> z_factor_, z_poly_offset_;
  std::vector<double> z_poly_;
  unsigned used_slots_ = 0;  // bit k: some factor reads slot k
  std::vector<detail::CompiledBlock> compiled_;  // per block (detail/compiled.hpp)
  std::vector<double> mono_, tensor_;
  bool all_compiled_ = true;  // every block has a compiled form
  bool all_fixed_ = false;    // ... and a fixed kernel (set by Compile)
  bool forward_fixed_ = false;  // ForwardFixed applies (set by Compile)
  bool dirty_ = true;         // coefficients may differ from tensor_
};

}  // namespace libfit::model

#include "libfit/model/detail/model_inline.hpp"

// The model's configuration (variables, blocks), its evaluation (generic
// tensor-product path, compiled blocks), the design row, copies and moves.
// Forward solvers: forward.cpp; the compiled form: compile.cpp, kernels.cpp.
#include "libfit/model/model.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "model_internal.hpp"

namespace libfit::model {
using detail::CompiledBlock;
using detail::EvalFactors;
using detail::ForEachTerm;
using detail::kNaN;
using detail::Values;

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
        blocks_[static_cast<std::size_t>(block.scales)].axis != kAxisSag ||
        nf != static_cast<int>(blocks_[static_cast<std::size_t>(block.scales)].factors.size()) + 1 ||
        size != static_cast<long long>(block.factors[0].basis.size()) * blocks_[static_cast<std::size_t>(block.scales)].size)
      throw std::invalid_argument("model block '" + block.name +
                                  "': a scaling block needs an earlier unscaled sag block and its factors after its own first one");
  }
  if (block.scales >= 0 && (!block.links.empty() || !blocks_[static_cast<std::size_t>(block.scales)].links.empty()))
    throw std::invalid_argument("model block '" + block.name + "': a scaling block neither has links nor scales a block with links");
  for (const Link& l : block.links) {
    const bool self = l.block < 0;
    if (!self && l.block >= static_cast<int>(blocks_.size()))
      throw std::invalid_argument("model block '" + block.name + "': a link's block must be earlier or -1 (this block)");
    const Block* src = self ? nullptr : &blocks_[static_cast<std::size_t>(l.block)];
    const long long src_size = self ? size : src->size;
    if (l.coefficient < 0 || l.coefficient >= size || l.source < 0 || l.source >= src_size || !std::isfinite(l.weight))
      throw std::invalid_argument("model block '" + block.name + "': a link's coefficient, source or weight is out of range");
    bool source_linked = false;
    for (const Link& o : self ? block.links : src->links) source_linked = source_linked || o.coefficient == l.source;
    if (source_linked || (src && src->scales >= 0))
      throw std::invalid_argument("model block '" + block.name + "': a link's source must be a free coefficient");
  }
  if (z_factors > 1) quadratic = false;  // a product of z polynomials may exceed degree 2
  const bool horizontal = block.axis != kAxisSag;
  if (horizontal && (block.axis != kAxisX && block.axis != kAxisY))
    throw std::invalid_argument("model block '" + block.name + "': axis must be kAxisX, kAxisY or kAxisSag");
  if (horizontal && (block.compensable || block.scales >= 0))
    throw std::invalid_argument("model block '" + block.name + "': a horizontal block is neither compensable nor a scaling block");
  if (horizontal) {  // not part of dz: no slots, no z polynomial
    z_factors = 0;
    quadratic = true;
  }
  block.offset = num_coefficients();
  block.size = static_cast<int>(size);
  if (!horizontal)
    for (const Factor& fac : block.factors) used_slots_ |= 1u << fac.variable;
  has_horizontal_ = has_horizontal_ || horizontal;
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
  return detail::SlotsFinite(used_slots_, in, num_variables());
}

double Model::EvaluateMasked(const double* in, double* J_dz_in, bool compensable_only, bool generic) const noexcept {
  if (!generic && !dirty_ && all_fixed_) return EvaluateFixed(in, J_dz_in, compensable_only);
  const int nv = num_variables();
  if (J_dz_in) detail::ZeroSmall(J_dz_in, nv);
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
    if ((compensable_only && !b.compensable) || b.axis != kAxisSag) continue;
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

void Model::DesignRow(const double* in, double* row, const bool* block_mask, int axis) const noexcept {
  Values v;
  for (size_t bi = 0; bi < blocks_.size(); ++bi) {
    const Block& b = blocks_[bi];
    double* r = row + b.offset;
    if ((block_mask && !block_mask[bi]) || b.axis != axis) {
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

// dz_b = P(t) H(t), P = prod_a t_a^lo_a (axes of one power are plain
// factors), H the contraction over the others. NF: the factor count, so the
// per-axis loops unroll.
template <int NF>
double Model::EvaluateCompiledBlockNF(const CompiledBlock& cb, const Block& b, const double* in,
                                      double* J_dz_in) const noexcept {
  double t[kMaxFactors], p[kMaxFactors], dp[kMaxFactors];
  double w[kMaxBasisSize], dw[kMaxBasisSize];
  detail::CompiledInputs(cb, b, in, 0, t, p, dp, w, J_dz_in ? dw : nullptr);
  if (!J_dz_in) {
    double h = detail::ContractBlock(tensor_.data(), cb, t, w, nullptr, nullptr);
    for (int a = 0; a < NF; ++a) h *= p[a];
    return h;
  }
  double dH[kMaxFactors];
  const double H = detail::ContractBlock(tensor_.data(), cb, t, w, dw, dH);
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

Model::Model(const Model& o)
    : variables_(o.variables_),
      blocks_(o.blocks_),
      coeffs_(o.coeffs_),
      quadratic_in_z_(o.quadratic_in_z_),
      has_horizontal_(o.has_horizontal_),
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
      has_horizontal_(o.has_horizontal_),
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
  has_horizontal_ = false;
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
  has_horizontal_ = o.has_horizontal_;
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

#include "libfit/runtime/comp_file.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <new>
#include <set>
#include <stdexcept>
#include <system_error>

#include "comp_file_internal.hpp"
#include "envelope_grid.hpp"
#include "libfit/runtime/sha256.hpp"

namespace libfit::runtime {

using model::Basis;
using model::BasisKind;
using model::Block;
using model::Factor;
using model::Model;

const char* ToString(LoadStatus status) noexcept {
  switch (status) {
    case LoadStatus::kOk: return "ok";
    case LoadStatus::kIoError: return "io-error";
    case LoadStatus::kParseError: return "parse-error";
    case LoadStatus::kUnknownFormat: return "unknown-format";
    case LoadStatus::kNotCanonical: return "not-canonical";
    case LoadStatus::kChecksumMismatch: return "checksum-mismatch";
    case LoadStatus::kMissingKey: return "missing-key";
    case LoadStatus::kWrongType: return "wrong-type";
    case LoadStatus::kInvalidValue: return "invalid-value";
    case LoadStatus::kNonMonotonic: return "non-monotonic";
  }
  return "unknown";
}

std::string LoadError::Format() const {
  std::string s = file.empty() ? std::string() : file + ":";
  if (line > 0) {
    s += std::to_string(line);
    if (column > 0) {
      s += ':';
      s += std::to_string(column);
    }
    s += ":";
  }
  return s.empty() ? message : s + " " + message;
}

namespace {

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

Model PruneModel(const Model& in) {
  const auto& vars = in.variables();
  std::vector<bool> used(vars.size(), false);
  for (std::size_t k = 0; k < 3 && k < vars.size(); ++k) used[k] = true;
  for (const auto& b : in.blocks()) {
    if (!b.compensable) continue;
    for (const auto& f : b.factors) used.at(static_cast<std::size_t>(f.variable)) = true;
  }
  std::vector<std::string> names;
  std::vector<int> remap(vars.size(), -1);
  for (std::size_t k = 0; k < vars.size(); ++k) {
    if (!used[k]) continue;
    remap[k] = static_cast<int>(names.size());
    names.push_back(vars[k]);
  }
  Model out(names);
  for (const auto& b : in.blocks()) {
    if (!b.compensable) continue;
    Block nb;
    nb.name = b.name;
    nb.compensable = true;
    for (const auto& f : b.factors) nb.factors.push_back(Factor{remap[static_cast<std::size_t>(f.variable)], f.basis});
    const int idx = out.AddBlock(std::move(nb));
    const Block& added = out.blocks()[static_cast<std::size_t>(idx)];
    for (int k = 0; k < b.size; ++k)
      out.coefficients()[static_cast<std::size_t>(added.offset + k)] = in.coefficients()[static_cast<std::size_t>(b.offset + k)];
  }
  return out;
}

namespace {

// ------------------------------------------------------------ validation

bool Finite(double v) noexcept { return std::isfinite(v); }

LoadStatus Invalid(LoadError* e, LoadStatus st, std::string msg) {
  e->status = st;
  e->line = e->column = 0;
  e->message = std::move(msg);
  return st;
}

}  // namespace

// slope = 1 + sign d(dz)/dz: sign +1 for z' = z_r + dz(z_r) (Eq. 9), -1 for
// the exact motor-z inverse z' - dz(z') = z_r.
LoadStatus internal::CheckMonotone(const Model& m, const std::vector<ChannelRange>& env, double sign, LoadError* e) {
  internal::GridSizes sizes;
  sizes.z = 1;  // z is swept per line below
  sizes.x = 9;
  sizes.theta_full = 36;
  sizes.channel = 3;
  std::vector<internal::GridAxis> axes;
  std::string msg;
  if (!internal::BuildGrid(m, env, sizes, &axes, &msg)) return Invalid(e, LoadStatus::kInvalidValue, msg);
  if (internal::GridPoints(axes) > 20000) {
    sizes.channel = 2;
    internal::BuildGrid(m, env, sizes, &axes, &msg);
  }
  const ChannelRange* zr = internal::FindRange(env, "z_mm");
  const int nz = zr->max > zr->min ? kMonotoneGridZ : 1;
  const double h = nz > 1 ? (zr->max - zr->min) / (nz - 1) : 0.0;
  std::vector<double> in(static_cast<std::size_t>(m.num_variables()));
  std::vector<double> J(in.size());
  std::vector<double> slope(static_cast<std::size_t>(nz));
  double worst = std::numeric_limits<double>::infinity();
  std::vector<double> worst_in(in.size());
  internal::ForEachGridPoint(axes, [&](const double* p) {
    for (std::size_t k = 0; k < in.size(); ++k) in[k] = p[k];
    for (int i = 0; i < nz; ++i) {
      in[0] = nz > 1 ? zr->min + (zr->max - zr->min) * i / (nz - 1) : zr->min;
      m.Evaluate(in.data(), J.data());
      slope[static_cast<std::size_t>(i)] = 1.0 + sign * J[0];
    }
    double lip = 0.0;  // max |second difference| / h: estimated bound on |d slope / dz|
    for (int i = 0; i + 1 < nz; ++i)
      lip = std::max(lip, std::abs(slope[static_cast<std::size_t>(i + 1)] - slope[static_cast<std::size_t>(i)]) / h);
    for (int i = 0; i < nz; ++i) {
      double b = slope[static_cast<std::size_t>(i)];
      if (i + 1 < nz) {
        // Lowest value between z_i and z_i+1 of a function with |s'| <= lip is
        // >= mean - lip h / 2; twice the margin for the estimated lip.
        b = std::min(b, 0.5 * (slope[static_cast<std::size_t>(i)] + slope[static_cast<std::size_t>(i + 1)]) - lip * h);
      }
      if (!(b >= worst)) {
        worst = b;
        for (std::size_t k = 0; k < in.size(); ++k) worst_in[k] = p[k];
        worst_in[0] = nz > 1 ? zr->min + (zr->max - zr->min) * i / (nz - 1) : zr->min;
      }
    }
  });
  if (!(worst >= kMinZSlope)) {
    std::string at;
    for (std::size_t k = 0; k < worst_in.size(); ++k) {
      at += (k ? ", " : "") + m.variables()[k] + "=" + Num(worst_in[k]);
    }
    return Invalid(e, LoadStatus::kNonMonotonic,
                   std::string(sign > 0.0 ? "coefficients make z' non-monotonic in z_r inside the envelope: dz'/dz_r bound "
                                          : "coefficients make z' - dz(z') non-monotonic inside the envelope (exact "
                                            "motor-z inverse): slope bound ") +
                       Num(worst) + " < " + Num(kMinZSlope) + " near " + at);
  }
  return LoadStatus::kOk;
}

LoadStatus internal::ValidateContent(const Model& m, const CompFile& f, LoadError* e) {
  if (!Finite(f.x_max_mm) || !(f.x_max_mm > 0.0))
    return Invalid(e, LoadStatus::kInvalidValue, "x_max_mm must be a finite number > 0, got " + Num(f.x_max_mm));
  if (!Finite(f.z_max_mm) || !(f.z_max_mm > 0.0))
    return Invalid(e, LoadStatus::kInvalidValue, "z_max_mm must be a finite number > 0, got " + Num(f.z_max_mm));
  const auto& vars = m.variables();
  if (vars.size() < 3 || vars[0] != "z_mm" || vars[1] != "x_mm" || vars[2] != "theta_deg")
    return Invalid(e, LoadStatus::kInvalidValue, "model variables must start with z_mm, x_mm, theta_deg");
  if (m.num_variables() > model::kMaxVariables)
    return Invalid(e, LoadStatus::kInvalidValue,
                   "model has " + std::to_string(m.num_variables()) + " variables, at most " +
                       std::to_string(model::kMaxVariables) + " supported");
  std::set<std::string> seen;
  for (const auto& v : vars)
    if (!seen.insert(v).second) return Invalid(e, LoadStatus::kInvalidValue, "duplicate model variable \"" + v + "\"");
  for (int k = 0; k < m.num_coefficients(); ++k)
    if (!Finite(m.coefficients()[static_cast<std::size_t>(k)]))
      return Invalid(e, LoadStatus::kInvalidValue, "coefficient " + std::to_string(k) + " is not finite");
  seen.clear();
  for (const auto& r : f.envelope) {
    if (r.name.empty()) return Invalid(e, LoadStatus::kInvalidValue, "envelope channel with an empty name");
    if (!seen.insert(r.name).second)
      return Invalid(e, LoadStatus::kInvalidValue, "duplicate envelope channel \"" + r.name + "\"");
    if (!Finite(r.min) || !Finite(r.max) || !(r.min <= r.max))
      return Invalid(e, LoadStatus::kInvalidValue,
                     "envelope \"" + r.name + "\": need finite min <= max, got [" + Num(r.min) + ", " + Num(r.max) + "]");
  }
  for (const auto& v : vars)
    if (internal::FindRange(f.envelope, v) == nullptr)
      return Invalid(e, LoadStatus::kInvalidValue, "envelope lacks model variable \"" + v + "\"");
  return internal::CheckMonotone(m, f.envelope, 1.0, e);
}

std::string CompFileChecksum(const Json& root_without_checksum) {
  return Sha256Hex(WriteJson(root_without_checksum, JsonStyle::kCompact));
}

bool ValidateCompFile(const CompFile& file, std::string* error) {
  LoadError e;
  Model pruned;
  try {
    pruned = PruneModel(file.model);
  } catch (const std::exception& ex) {
    if (error != nullptr) *error = std::string("invalid model: ") + ex.what();
    return false;
  }
  if (internal::ValidateContent(pruned, file, &e) != LoadStatus::kOk) {
    if (error != nullptr) *error = e.message;
    return false;
  }
  return true;
}

// ------------------------------------------------------------ loader


LoadStatus LoadCompFile(std::string_view text, CompFile* out, LoadError* error) {
  LoadError local;
  LoadError* e = error != nullptr ? error : &local;
  try {
    return internal::LoadText(text, out, e);
  } catch (const std::bad_alloc&) {
    e->status = LoadStatus::kInvalidValue;
    e->line = e->column = 0;
    e->message = "out of memory while reading";
    return e->status;
  } catch (const std::exception& ex) {
    e->status = LoadStatus::kInvalidValue;
    e->line = e->column = 0;
    e->message = std::string("invalid content: ") + ex.what();
    return e->status;
  }
}

LoadStatus LoadCompFile(std::string_view text, CompFile* out, std::string* error) {
  LoadError e;
  const LoadStatus st = LoadCompFile(text, out, &e);
  if (st != LoadStatus::kOk && error != nullptr) *error = e.Format();
  return st;
}

LoadStatus LoadCompFilePath(const std::string& path, CompFile* out, LoadError* error) {
  LoadError local;
  LoadError* e = error != nullptr ? error : &local;
  std::string text;
  try {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) {
      *e = LoadError{LoadStatus::kIoError, 0, 0, "is a directory, not a compensation file", path};
      return e->status;
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) {
      *e = LoadError{LoadStatus::kIoError, 0, 0, "cannot open file", path};
      return e->status;
    }
    // Chunks up to the size limit: a pipe or /dev/zero must not fill memory.
    constexpr std::size_t kChunk = 1 << 16;
    while (in) {
      const std::size_t have = text.size();
      if (have > kMaxCompFileBytes) {
        *e = LoadError{LoadStatus::kIoError, 0, 0,
                       "larger than " + std::to_string(kMaxCompFileBytes >> 20) + " MiB: not a compensation file", path};
        return e->status;
      }
      text.resize(have + kChunk);
      in.read(text.data() + have, static_cast<std::streamsize>(kChunk));
      text.resize(have + static_cast<std::size_t>(in.gcount()));
    }
    if (in.bad()) {
      *e = LoadError{LoadStatus::kIoError, 0, 0, "read error", path};
      return e->status;
    }
  } catch (const std::bad_alloc&) {
    *e = LoadError{LoadStatus::kIoError, 0, 0, "out of memory while reading", path};
    return e->status;
  } catch (...) {
    *e = LoadError{LoadStatus::kIoError, 0, 0, "read error", path};
    return e->status;
  }
  const LoadStatus st = LoadCompFile(text, out, e);
  e->file = path;
  return st;
}

}  // namespace libfit::runtime

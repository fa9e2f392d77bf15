// The compensation file's loader: strict JSON, canonical layout, checksum,
// then every section read with its location (line, column) on failure.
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

namespace {

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

bool Finite(double v) noexcept { return std::isfinite(v); }

const char* TypeName(Json::Type t) noexcept {
  switch (t) {
    case Json::Type::kNull: return "null";
    case Json::Type::kBool: return "a boolean";
    case Json::Type::kNumber: return "a number";
    case Json::Type::kString: return "a string";
    case Json::Type::kArray: return "an array";
    case Json::Type::kObject: return "an object";
  }
  return "?";
}

class Reader {
 public:
  Reader(std::string_view text, LoadError* e) : text_(text), e_(e) {}

  bool Fail(LoadStatus st, const Json* at, std::string msg) {
    e_->status = st;
    if (at != nullptr) {
      LineColumn(text_, at->offset(), &e_->line, &e_->column);
    } else {
      e_->line = e_->column = 0;
    }
    e_->message = std::move(msg);
    return false;
  }

  // Member of obj (at path) with the given type; null + error when missing/wrong.
  const Json* Get(const Json& obj, const std::string& path, const char* key, Json::Type type) {
    const Json* v = obj.Find(key);
    const std::string full = path.empty() ? std::string(key) : path + "." + key;
    if (v == nullptr) {
      Fail(LoadStatus::kMissingKey, &obj, "missing key \"" + full + "\"");
      return nullptr;
    }
    if (v->type() != type) {
      Fail(LoadStatus::kWrongType, v,
           "\"" + full + "\" must be " + TypeName(type) + ", found " + TypeName(v->type()));
      return nullptr;
    }
    return v;
  }

  bool Number(const Json& obj, const std::string& path, const char* key, double* out) {
    const Json* v = Get(obj, path, key, Json::Type::kNumber);
    if (v == nullptr) return false;
    *out = v->number();
    return true;
  }
  // A top-level stroke: a finite number > 0 (same message as ValidateContent,
  // with the value's position).
  bool Stroke(const Json& root, const char* key, double* out) {
    if (!Number(root, "", key, out)) return false;
    if (!Finite(*out) || !(*out > 0.0))
      return Fail(LoadStatus::kInvalidValue, root.Find(key),
                  std::string(key) + " must be a finite number > 0, got " + Num(*out));
    return true;
  }
  bool Integer(const Json& obj, const std::string& path, const char* key, long* out) {
    const Json* v = Get(obj, path, key, Json::Type::kNumber);
    if (v == nullptr) return false;
    const double d = v->number();
    if (!(std::abs(d) <= 9.0e15) || d != std::floor(d)) {
      const std::string full = path.empty() ? std::string(key) : path + "." + key;
      return Fail(LoadStatus::kInvalidValue, v, "\"" + full + "\" must be an integer, found " + Num(d));
    }
    *out = static_cast<long>(d);
    return true;
  }
  bool String(const Json& obj, const std::string& path, const char* key, std::string* out) {
    const Json* v = Get(obj, path, key, Json::Type::kString);
    if (v == nullptr) return false;
    *out = v->string();
    return true;
  }
  bool NumberArray(const Json& obj, const std::string& path, const char* key, std::vector<double>* out) {
    const Json* v = Get(obj, path, key, Json::Type::kArray);
    if (v == nullptr) return false;
    out->clear();
    const std::string full = path.empty() ? std::string(key) : path + "." + key;
    for (std::size_t i = 0; i < v->array().size(); ++i) {
      const Json& el = v->array()[i];
      if (!el.is_number())
        return Fail(LoadStatus::kWrongType, &el,
                    "\"" + full + "[" + std::to_string(i) + "]\" must be a number, found " + TypeName(el.type()));
      out->push_back(el.number());
    }
    return true;
  }
  // Rejects members not in allowed.
  bool OnlyKeys(const Json& obj, const std::string& path, std::initializer_list<const char*> allowed) {
    for (const auto& m : obj.members()) {
      bool ok = false;
      for (const char* a : allowed) ok |= (m.first == a);
      if (!ok)
        return Fail(LoadStatus::kInvalidValue, &m.second,
                    "unknown key \"" + (path.empty() ? m.first : path + "." + m.first) + "\"");
    }
    return true;
  }

  bool ReadBasis(const Json& jf, const std::string& path, Basis* out) {
    std::string kind_name;
    if (!String(jf, path, "basis", &kind_name)) return false;
    BasisKind kind;
    if (!model::BasisKindFromString(kind_name, &kind))
      return Fail(LoadStatus::kInvalidValue, jf.Find("basis"), "\"" + path + ".basis\": unknown basis \"" + kind_name + "\"");
    std::vector<double> v;
    long n = 0;
    double a = 0.0, b = 0.0;
    try {
      switch (kind) {
        case BasisKind::kPower: {
          if (!OnlyKeys(jf, path, {"variable", "basis", "powers", "scale"})) return false;
          if (!NumberArray(jf, path, "powers", &v) || !Number(jf, path, "scale", &a)) return false;
          std::vector<int> powers;
          for (double p : v) {
            if (p != std::floor(p) || p < 0.0 || p > 64.0)
              return Fail(LoadStatus::kInvalidValue, jf.Find("powers"),
                          "\"" + path + ".powers\" must hold integers in [0, 64], found " + Num(p));
            powers.push_back(static_cast<int>(p));
          }
          *out = Basis::Power(powers, a);
          break;
        }
        case BasisKind::kChebyshev:
          if (!OnlyKeys(jf, path, {"variable", "basis", "order", "lo", "hi"})) return false;
          if (!Integer(jf, path, "order", &n) || !Number(jf, path, "lo", &a) || !Number(jf, path, "hi", &b)) return false;
          *out = Basis::Chebyshev(static_cast<int>(n), a, b);
          break;
        case BasisKind::kLagrange:
        case BasisKind::kCubicSpline:
          if (!OnlyKeys(jf, path, {"variable", "basis", "nodes"})) return false;
          if (!NumberArray(jf, path, "nodes", &v)) return false;
          *out = kind == BasisKind::kLagrange ? Basis::Lagrange(v) : Basis::CubicSpline(v);
          break;
        case BasisKind::kPaperSextic:
          if (!OnlyKeys(jf, path, {"variable", "basis"})) return false;
          *out = Basis::PaperSextic();
          break;
        case BasisKind::kPeriodicSpline:
        case BasisKind::kFourier:
        case BasisKind::kFourierAc:
          if (!OnlyKeys(jf, path, {"variable", "basis", "order"})) return false;
          if (!Integer(jf, path, "order", &n)) return false;
          if (n < 0 || n > 1000)
            return Fail(LoadStatus::kInvalidValue, jf.Find("order"), "\"" + path + ".order\" out of range: " + Num(static_cast<double>(n)));
          *out = kind == BasisKind::kFourier     ? Basis::Fourier(static_cast<int>(n))
                 : kind == BasisKind::kFourierAc ? Basis::FourierAc(static_cast<int>(n))
                                                 : Basis::PeriodicSpline(static_cast<int>(n));
          break;
        case BasisKind::kCosine:
          if (!OnlyKeys(jf, path, {"variable", "basis", "order", "phase_deg"})) return false;
          if (!Integer(jf, path, "order", &n) || !Number(jf, path, "phase_deg", &a)) return false;
          if (n < 1 || n > model::kMaxCosineHarmonic)
            return Fail(LoadStatus::kInvalidValue, jf.Find("order"), "\"" + path + ".order\" out of range: " + Num(static_cast<double>(n)) +
                        " (1.." + std::to_string(model::kMaxCosineHarmonic) + ")");
          if (!(a >= -360.0 && a <= 360.0))
            return Fail(LoadStatus::kInvalidValue, jf.Find("phase_deg"), "\"" + path + ".phase_deg\" out of range: " + Num(a) + " (-360..360)");
          *out = Basis::Cosine(static_cast<int>(n), a);
          break;
        case BasisKind::kHarmonics: {
          if (!OnlyKeys(jf, path, {"variable", "basis", "harmonics", "phases_deg"})) return false;
          std::vector<double> ph;
          if (!NumberArray(jf, path, "harmonics", &v) || !NumberArray(jf, path, "phases_deg", &ph)) return false;
          if (v.empty() || v.size() != ph.size() || v.size() > static_cast<std::size_t>(model::kMaxBasisSize))
            return Fail(LoadStatus::kInvalidValue,
                        v.empty() || v.size() > static_cast<std::size_t>(model::kMaxBasisSize) ? jf.Find("harmonics")
                                                                                              : jf.Find("phases_deg"),
                        "\"" + path + ".harmonics\" and \"phases_deg\" must have the same length, 1.." +
                            std::to_string(model::kMaxBasisSize) + ", found " + std::to_string(v.size()) + " and " +
                            std::to_string(ph.size()));
          std::vector<std::pair<int, double>> hp;
          for (std::size_t k = 0; k < v.size(); ++k) {
            if (v[k] != std::floor(v[k]) || v[k] < 1.0 || v[k] > model::kMaxCosineHarmonic)
              return Fail(LoadStatus::kInvalidValue, &jf.Find("harmonics")->array()[k],
                          "\"" + path + ".harmonics[" + std::to_string(k) + "]\" must be an integer in 1.." + std::to_string(model::kMaxCosineHarmonic) +
                              ", found " + Num(v[k]));
            if (!(ph[k] >= -360.0 && ph[k] <= 360.0))
              return Fail(LoadStatus::kInvalidValue, &jf.Find("phases_deg")->array()[k],
                          "\"" + path + ".phases_deg[" + std::to_string(k) + "]\" out of range: " + Num(ph[k]) + " (-360..360)");
            hp.emplace_back(static_cast<int>(v[k]), ph[k]);
          }
          *out = Basis::Harmonics(hp);
          break;
        }
        case BasisKind::kIndicator:
          if (!OnlyKeys(jf, path, {"variable", "basis", "levels"})) return false;
          if (!NumberArray(jf, path, "levels", &v)) return false;
          *out = Basis::Indicator(v);
          break;
      }
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::exception& ex) {
      return Fail(LoadStatus::kInvalidValue, &jf, "\"" + path + "\": invalid basis: " + ex.what());
    }
    if (out->size() > model::kMaxBasisSize)
      return Fail(LoadStatus::kInvalidValue, &jf,
                  "\"" + path + "\": basis has " + std::to_string(out->size()) + " functions, at most " +
                      std::to_string(model::kMaxBasisSize) + " supported");
    return true;
  }

  bool ReadModel(const Json& root, CompFile* f) {
    const Json* jin = Get(root, "", "inputs", Json::Type::kArray);
    if (jin == nullptr) return false;
    std::vector<std::string> vars;
    for (std::size_t i = 0; i < jin->array().size(); ++i) {
      const Json& el = jin->array()[i];
      if (!el.is_string())
        return Fail(LoadStatus::kWrongType, &el, "\"inputs[" + std::to_string(i) + "]\" must be a string, found " + TypeName(el.type()));
      for (const auto& v : vars)
        if (v == el.string()) return Fail(LoadStatus::kInvalidValue, &el, "duplicate input \"" + v + "\"");
      vars.push_back(el.string());
    }
    if (vars.size() < 3 || vars[0] != "z_mm" || vars[1] != "x_mm" || vars[2] != "theta_deg")
      return Fail(LoadStatus::kInvalidValue, jin, "\"inputs\" must start with \"z_mm\", \"x_mm\", \"theta_deg\"");
    if (vars.size() > static_cast<std::size_t>(model::kMaxVariables))
      return Fail(LoadStatus::kInvalidValue, jin, "\"inputs\" has more than " + std::to_string(model::kMaxVariables) + " channels");
    const Json* jm = Get(root, "", "model", Json::Type::kObject);
    if (jm == nullptr) return false;
    if (!OnlyKeys(*jm, "model", {"blocks"})) return false;
    const Json* jblocks = Get(*jm, "model", "blocks", Json::Type::kArray);
    if (jblocks == nullptr) return false;
    Model m(vars);
    std::vector<bool> used(vars.size(), false);
    used[0] = used[1] = used[2] = true;
    for (std::size_t bi = 0; bi < jblocks->array().size(); ++bi) {
      const Json& jb = jblocks->array()[bi];
      const std::string bpath = "model.blocks[" + std::to_string(bi) + "]";
      if (!jb.is_object())
        return Fail(LoadStatus::kWrongType, &jb, "\"" + bpath + "\" must be an object, found " + TypeName(jb.type()));
      if (!OnlyKeys(jb, bpath, {"name", "factors", "coefficients_mm"})) return false;
      Block block;
      if (!String(jb, bpath, "name", &block.name)) return false;
      const Json* jf = Get(jb, bpath, "factors", Json::Type::kArray);
      if (jf == nullptr) return false;
      if (jf->array().empty() || jf->array().size() > static_cast<std::size_t>(model::kMaxFactors))
        return Fail(LoadStatus::kInvalidValue, jf,
                    "\"" + bpath + ".factors\" must hold 1.." + std::to_string(model::kMaxFactors) + " factors");
      for (std::size_t fi = 0; fi < jf->array().size(); ++fi) {
        const Json& jfa = jf->array()[fi];
        const std::string fpath = bpath + ".factors[" + std::to_string(fi) + "]";
        if (!jfa.is_object())
          return Fail(LoadStatus::kWrongType, &jfa, "\"" + fpath + "\" must be an object, found " + TypeName(jfa.type()));
        std::string var;
        if (!String(jfa, fpath, "variable", &var)) return false;
        const int slot = m.FindVariable(var);
        if (slot < 0)
          return Fail(LoadStatus::kInvalidValue, jfa.Find("variable"),
                      "\"" + fpath + ".variable\": \"" + var + "\" is not in \"inputs\"");
        used[static_cast<std::size_t>(slot)] = true;
        Factor factor;
        factor.variable = slot;
        if (!ReadBasis(jfa, fpath, &factor.basis)) return false;
        block.factors.push_back(std::move(factor));
      }
      std::vector<double> c;
      if (!NumberArray(jb, bpath, "coefficients_mm", &c)) return false;
      int idx;
      try {
        idx = m.AddBlock(std::move(block));
      } catch (const std::bad_alloc&) {
        throw;
      } catch (const std::exception& ex) {
        return Fail(LoadStatus::kInvalidValue, &jb, "\"" + bpath + "\": invalid block: " + ex.what());
      }
      const Block& added = m.blocks()[static_cast<std::size_t>(idx)];
      if (c.size() != static_cast<std::size_t>(added.size))
        return Fail(LoadStatus::kInvalidValue, jb.Find("coefficients_mm"),
                    "\"" + bpath + ".coefficients_mm\" has " + std::to_string(c.size()) + " values, the factors need " +
                        std::to_string(added.size));
      for (int k = 0; k < added.size; ++k)
        m.coefficients()[static_cast<std::size_t>(added.offset + k)] = c[static_cast<std::size_t>(k)];
    }
    for (std::size_t k = 3; k < vars.size(); ++k)
      if (!used[k]) return Fail(LoadStatus::kInvalidValue, jin, "input \"" + vars[k] + "\" is used by no model block");
    f->model = std::move(m);
    return true;
  }

  bool ReadEnvelope(const Json& root, CompFile* f) {
    const Json* je = Get(root, "", "envelope", Json::Type::kObject);
    if (je == nullptr) return false;
    f->envelope.clear();
    for (const auto& mem : je->members()) {
      const std::string path = "envelope." + mem.first;
      if (!mem.second.is_object())
        return Fail(LoadStatus::kWrongType, &mem.second, "\"" + path + "\" must be an object, found " + TypeName(mem.second.type()));
      if (!OnlyKeys(mem.second, path, {"min", "max"})) return false;
      if (mem.first.empty())
        return Fail(LoadStatus::kInvalidValue, &mem.second, "envelope channel with an empty name");
      ChannelRange r;
      r.name = mem.first;
      if (!Number(mem.second, path, "min", &r.min) || !Number(mem.second, path, "max", &r.max)) return false;
      if (!(r.min <= r.max))
        return Fail(LoadStatus::kInvalidValue, &mem.second, "\"" + path + "\": min " + Num(r.min) + " > max " + Num(r.max));
      f->envelope.push_back(std::move(r));
    }
    for (const char* v : {"z_mm", "x_mm", "theta_deg"})
      if (je->Find(v) == nullptr) return Fail(LoadStatus::kMissingKey, je, std::string("missing key \"envelope.") + v + "\"");
    for (const auto& v : f->model.variables())  // ReadModel ran first
      if (je->Find(v) == nullptr) return Fail(LoadStatus::kInvalidValue, je, "envelope lacks model variable \"" + v + "\"");
    return true;
  }

  bool ReadLegacy(const Json& root, CompFile* f) {
    const Json* jl = Get(root, "", "legacy", Json::Type::kObject);
    if (jl == nullptr) return false;
    std::string name;
    if (!String(*jl, "legacy", "model", &name)) return false;
    if (name != "paper") return Fail(LoadStatus::kInvalidValue, jl->Find("model"), "\"legacy.model\" must be \"paper\"");
    double xm, zm;
    if (!Number(*jl, "legacy", "x_max_mm", &xm) || !Number(*jl, "legacy", "z_max_mm", &zm)) return false;
    if (xm != f->x_max_mm || zm != f->z_max_mm)
      return Fail(LoadStatus::kInvalidValue, jl, "\"legacy\" strokes differ from x_max_mm/z_max_mm");
    std::vector<double> v;
    if (!NumberArray(*jl, "legacy", "theta_nodes_deg", &v)) return false;
    if (v.size() != 4 || !std::equal(v.begin(), v.end(), model::kPaperThetaNodesDeg.begin()))
      return Fail(LoadStatus::kInvalidValue, jl->Find("theta_nodes_deg"), "\"legacy.theta_nodes_deg\" must be [-90, 0, 90, 180]");
    if (!NumberArray(*jl, "legacy", "z_nodes_mm", &v)) return false;
    if (v.size() != 3 || v[0] != 0.0 || v[1] != zm / 2.0 || v[2] != zm)
      return Fail(LoadStatus::kInvalidValue, jl->Find("z_nodes_mm"), "\"legacy.z_nodes_mm\" must be [0, z_max_mm/2, z_max_mm]");
    const Json* jd = Get(*jl, "legacy", "delta_mm", Json::Type::kArray);
    if (jd == nullptr) return false;
    if (jd->array().size() != 3) return Fail(LoadStatus::kInvalidValue, jd, "\"legacy.delta_mm\" must hold 3 rows of 4 numbers");
    for (std::size_t i = 0; i < 3; ++i) {
      const Json& row = jd->array()[i];
      if (!row.is_array() || row.array().size() != 4)
        return Fail(LoadStatus::kInvalidValue, &row, "\"legacy.delta_mm\" must hold 3 rows of 4 numbers");
      for (std::size_t j = 0; j < 4; ++j) {
        if (!row.array()[j].is_number())
          return Fail(LoadStatus::kWrongType, &row.array()[j],
                      "\"legacy.delta_mm[" + std::to_string(i) + "][" + std::to_string(j) + "]\" must be a number, found " +
                          TypeName(row.array()[j].type()));
        f->legacy.delta_mm[i][j] = row.array()[j].number();
      }
    }
    if (!Number(*jl, "legacy", "projection_rms_mm", &f->legacy.projection_rms_mm) ||
        !Number(*jl, "legacy", "projection_max_abs_mm", &f->legacy.projection_max_abs_mm) ||
        !Integer(*jl, "legacy", "projection_grid_points", &f->legacy.grid_points))
      return false;
    return true;
  }

  bool ReadProvenance(Json& root, CompFile* f) {
    const Json* jp = Get(root, "", "provenance", Json::Type::kObject);
    if (jp == nullptr) return false;
    Provenance& p = f->provenance;
    if (!String(*jp, "provenance", "robot_id", &p.robot_id) || !String(*jp, "provenance", "created_utc", &p.created_utc) ||
        !String(*jp, "provenance", "toolkit_version", &p.toolkit_version))
      return false;
    const Json* ji = Get(*jp, "provenance", "inputs", Json::Type::kArray);
    if (ji == nullptr) return false;
    p.inputs.clear();
    for (std::size_t i = 0; i < ji->array().size(); ++i) {
      const Json& e = ji->array()[i];
      const std::string path = "provenance.inputs[" + std::to_string(i) + "]";
      if (!e.is_object())
        return Fail(LoadStatus::kWrongType, &e, "\"" + path + "\" must be an object, found " + TypeName(e.type()));
      InputFile in;
      if (!String(e, path, "path", &in.path) || !String(e, path, "sha256", &in.sha256) || !Integer(e, path, "rows", &in.rows))
        return false;
      p.inputs.push_back(std::move(in));
    }
    const Json* jmeta = Get(*jp, "provenance", "log_metadata", Json::Type::kObject);
    if (jmeta == nullptr) return false;
    p.metadata.clear();
    for (const auto& m : jmeta->members()) {
      if (!m.second.is_string())
        return Fail(LoadStatus::kWrongType, &m.second,
                    "\"provenance.log_metadata." + m.first + "\" must be a string, found " + TypeName(m.second.type()));
      p.metadata[m.first] = m.second.string();
    }
    const Json* js = Get(*jp, "provenance", "fit_summary", Json::Type::kObject);
    if (js == nullptr) return false;
    p.fit_summary = std::move(*const_cast<Json*>(js));  // root is the loader's own: moved, not copied
    return true;
  }

 private:
  std::string_view text_;
  LoadError* e_;
};

}  // namespace

LoadStatus internal::LoadText(std::string_view text, CompFile* out, LoadError* e) {
  *e = LoadError{};
  Json root;
  JsonError je;
  if (!ParseJson(text, &root, &je)) {
    e->status = LoadStatus::kParseError;
    e->line = je.line;
    e->column = je.column;
    e->message = (je.offset >= text.size() ? "truncated file: " : "invalid JSON: ") + je.message;
    return e->status;
  }
  Reader r(text, e);
  if (!root.is_object()) {
    r.Fail(LoadStatus::kUnknownFormat, &root, "not a deflect compensation file: the top level is not an object");
    return e->status;
  }
  const Json* fmt = root.Find("format");
  if (fmt == nullptr) {
    r.Fail(LoadStatus::kUnknownFormat, &root, "not a deflect compensation file: no \"format\" key");
    return e->status;
  }
  if (!fmt->is_string() || fmt->string() != kCompFormat) {
    r.Fail(LoadStatus::kUnknownFormat, fmt,
           "unknown format " + (fmt->is_string() ? "\"" + fmt->string() + "\"" : std::string(TypeName(fmt->type()))) +
               ", this build reads \"" + std::string(kCompFormat) + "\"");
    return e->status;
  }
  // Canonical layout: the file must be exactly what the writer produces.
  const std::string canon = WriteJson(root, JsonStyle::kPretty);
  if (canon != text) {
    std::size_t i = 0;
    while (i < canon.size() && i < text.size() && canon[i] == text[i]) ++i;
    e->status = LoadStatus::kNotCanonical;
    LineColumn(text, i, &e->line, &e->column);
    e->message = "file is not in canonical form (edited after export?); re-export it with deflect";
    return e->status;
  }
  const Json* sum = r.Get(root, "", kCompChecksumKey, Json::Type::kString);
  if (sum == nullptr) return e->status;
  {
    // The checksum covers the document without its own member: take it out
    // (no copy of the document: a large file stays one DOM in memory).
    const std::string said = sum->string();
    const std::size_t sum_offset = sum->offset();
    root.Erase(kCompChecksumKey);
    const std::string actual = CompFileChecksum(root);
    if (actual != said) {
      e->status = LoadStatus::kChecksumMismatch;
      LineColumn(text, sum_offset, &e->line, &e->column);
      e->message = "checksum mismatch: the file says " + said + ", its content hashes to " + actual;
      return e->status;
    }
  }
  CompFile f;
  if (!r.Stroke(root, "x_max_mm", &f.x_max_mm) || !r.Stroke(root, "z_max_mm", &f.z_max_mm)) return e->status;
  if (!r.ReadModel(root, &f) || !r.ReadEnvelope(root, &f) || !r.ReadLegacy(root, &f) || !r.ReadProvenance(root, &f))
    return e->status;
  if (internal::ValidateContent(f.model, f, e) != LoadStatus::kOk) return e->status;
  {
    std::string why;
    if (!internal::LegacyAgrees(f.model, f.envelope, f.x_max_mm, f.z_max_mm, f.legacy, &why)) {
      const Json* jl = root.Find("legacy");
      r.Fail(LoadStatus::kInvalidValue, jl != nullptr && jl->Find("delta_mm") != nullptr ? jl->Find("delta_mm") : jl, why);
      return e->status;
    }
  }
  *out = std::move(f);
  return LoadStatus::kOk;
}

}  // namespace libfit::runtime

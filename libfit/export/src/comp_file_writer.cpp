#include "libfit/export/comp_file_writer.hpp"

#include <stdexcept>
#include <string>
#include <utility>

#include "libfit/export/legacy.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/runtime/json.hpp"

namespace libfit::exporter {

using model::Basis;
using model::BasisKind;
using model::Model;
using runtime::CompFile;
using runtime::Json;
using runtime::JsonStyle;
using runtime::LegacyTable;
using runtime::Provenance;
using runtime::WriteJson;

namespace {

Json BasisToJson(const Basis& b) {
  Json j = Json::Object();
  j.Set("basis", std::string(model::ToString(b.kind())));
  switch (b.kind()) {
    case BasisKind::kPower:
      j.Set("powers", Json::NumberArray(b.params().begin(), b.params().end()));
      j.Set("scale", b.scale());
      break;
    case BasisKind::kChebyshev:
      j.Set("order", b.order());
      j.Set("lo", b.lo());
      j.Set("hi", b.hi());
      break;
    case BasisKind::kLagrange:
    case BasisKind::kCubicSpline:
      j.Set("nodes", Json::NumberArray(b.params().begin(), b.params().end()));
      break;
    case BasisKind::kPaperSextic: break;
    case BasisKind::kPeriodicSpline:
    case BasisKind::kFourier:
    case BasisKind::kFourierAc: j.Set("order", b.order()); break;
    case BasisKind::kCosine:
      j.Set("order", b.order());
      j.Set("phase_deg", b.phase_deg());
      break;
    case BasisKind::kHarmonics: {
      std::vector<double> n, phase;
      for (std::size_t k = 0; k + 1 < b.params().size(); k += 2) {
        n.push_back(b.params()[k]);
        phase.push_back(b.params()[k + 1]);
      }
      j.Set("harmonics", Json::NumberArray(n.begin(), n.end()));
      j.Set("phases_deg", Json::NumberArray(phase.begin(), phase.end()));
      break;
    }
    case BasisKind::kIndicator:
      j.Set("levels", Json::NumberArray(b.params().begin(), b.params().end()));
      break;
  }
  return j;
}

Json ModelToJson(const Model& m) {
  Json blocks = Json::Array();
  for (const auto& b : m.blocks()) {
    Json jb = Json::Object();
    jb.Set("name", b.name);
    Json factors = Json::Array();
    for (const auto& f : b.factors) {
      Json jf = Json::Object();
      jf.Set("variable", m.variables()[static_cast<std::size_t>(f.variable)]);
      Json jbasis = BasisToJson(f.basis);
      for (auto& kv : jbasis.members()) jf.Set(kv.first, std::move(kv.second));
      factors.Push(std::move(jf));
    }
    jb.Set("factors", std::move(factors));
    const auto first = m.coefficients().begin() + b.offset;
    jb.Set("coefficients_mm", Json::NumberArray(first, first + b.size));
    blocks.Push(std::move(jb));
  }
  Json j = Json::Object();
  j.Set("blocks", std::move(blocks));
  return j;
}

Json LegacyToJson(const LegacyTable& t, double x_max_mm, double z_max_mm) {
  Json j = Json::Object();
  j.Set("model", "paper");
  j.Set("x_max_mm", x_max_mm);
  j.Set("z_max_mm", z_max_mm);
  j.Set("theta_nodes_deg", Json::NumberArray(model::kPaperThetaNodesDeg.begin(), model::kPaperThetaNodesDeg.end()));
  const double zn[3] = {0.0, z_max_mm / 2.0, z_max_mm};
  j.Set("z_nodes_mm", Json::NumberArray(zn, zn + 3));
  Json rows = Json::Array();
  for (const auto& row : t.delta_mm) rows.Push(Json::NumberArray(row.begin(), row.end()));
  j.Set("delta_mm", std::move(rows));
  j.Set("projection_rms_mm", t.projection_rms_mm);
  j.Set("projection_max_abs_mm", t.projection_max_abs_mm);
  j.Set("projection_grid_points", t.grid_points);
  return j;
}

Json ProvenanceToJson(const Provenance& p) {
  Json j = Json::Object();
  j.Set("robot_id", p.robot_id);
  j.Set("created_utc", p.created_utc);
  j.Set("toolkit_version", p.toolkit_version);
  Json inputs = Json::Array();
  for (const auto& f : p.inputs) {
    Json jf = Json::Object();
    jf.Set("path", f.path);
    jf.Set("sha256", f.sha256);
    jf.Set("rows", f.rows);
    inputs.Push(std::move(jf));
  }
  j.Set("inputs", std::move(inputs));
  Json meta = Json::Object();
  for (const auto& kv : p.metadata) meta.members().emplace_back(kv.first, kv.second);  // map keys: unique
  j.Set("log_metadata", std::move(meta));
  j.Set("fit_summary", p.fit_summary.is_null() ? Json::Object() : p.fit_summary);
  return j;
}

}  // namespace

std::string SerializeCompFile(const CompFile& file) {
  std::string error;
  if (!runtime::ValidateCompFile(file, &error))
    throw std::invalid_argument("invalid compensation file content: " + error);
  const Model m = runtime::PruneModel(file.model);
  const LegacyTable legacy = ProjectToPaper(m, file.envelope, file.x_max_mm, file.z_max_mm);

  Json root = Json::Object();
  root.Set("format", std::string(runtime::kCompFormat));
  Json inputs = Json::Array();
  for (const auto& v : m.variables()) inputs.Push(v);
  root.Set("inputs", std::move(inputs));
  root.Set("x_max_mm", file.x_max_mm);
  root.Set("z_max_mm", file.z_max_mm);
  Json env = Json::Object();
  for (const auto& r : file.envelope) {
    Json jr = Json::Object();
    jr.Set("min", r.min);
    jr.Set("max", r.max);
    env.Set(r.name, std::move(jr));
  }
  root.Set("envelope", std::move(env));
  root.Set("model", ModelToJson(m));
  root.Set("legacy", LegacyToJson(legacy, file.x_max_mm, file.z_max_mm));
  root.Set("provenance", ProvenanceToJson(file.provenance));
  const std::string sum = runtime::CompFileChecksum(root);
  root.Set(runtime::kCompChecksumKey, sum);
  return WriteJson(root, JsonStyle::kPretty);
}

}  // namespace libfit::exporter

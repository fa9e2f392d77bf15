// libFuzzer target: the compensation-file loader (libfit::runtime::LoadCompFile
// and Compensator::Load) on arbitrary bytes. Most mutations break the
// checksum, so when the input is JSON the target also "reseals" it (drops
// checksum_sha256, writes the canonical layout with a fresh checksum) and
// loads that: this reaches the schema and value validation and, when a file
// loads, a few real-time calls, whose outputs must be finite or flagged.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include "libfit/runtime/comp_file.hpp"
#include "libfit/runtime/compensator.hpp"
#include "libfit/runtime/json.hpp"
#include "libfit/runtime/sha256.hpp"

namespace lr = libfit::runtime;

namespace {

void Check(bool ok) {
  if (!ok) std::abort();
}

void Exercise(std::string_view text) {
  lr::CompFile file;
  lr::LoadError error;
  const lr::LoadStatus st = lr::LoadCompFile(text, &file, &error);
  Check((st == lr::LoadStatus::kOk) == (error.status == lr::LoadStatus::kOk));
  if (st != lr::LoadStatus::kOk) {
    Check(!error.message.empty());
    Check(error.line >= 0 && error.column >= 0);
  }
  std::string message;
  lr::CompFile file2;
  Check(lr::LoadCompFile(text, &file2, &message) == st);

  lr::Compensator comp;
  lr::LoadError cerror;
  const lr::LoadStatus cst = comp.Load(text, lr::CompensatorOptions{}, &cerror);
  if (st != lr::LoadStatus::kOk) Check(cst != lr::LoadStatus::kOk);
  if (cst != lr::LoadStatus::kOk) {
    Check(!comp.loaded());
    return;
  }
  // Loaded: every call returns a status; valid outputs are finite.
  std::vector<double> channels(static_cast<std::size_t>(comp.num_channels()), 0.0);
  const double probes[] = {0.0, 1.0, 500.0, -1e9, 1e9, NAN, INFINITY};
  for (double z : probes) {
    for (double x : probes) {
      const lr::InverseResult r = comp.Inverse(z, x, 45.0, channels.data());
      if (static_cast<int>(r.status) >= 0) Check(std::isfinite(r.dz_mm) && std::isfinite(r.z_cmd_mm));
      const lr::ForwardResult f = comp.Forward(z, x, -30.0, channels.data());
      if (static_cast<int>(f.status) >= 0) Check(std::isfinite(f.z_mm));
    }
  }
}

// The input's JSON re-written canonically with a matching checksum.
bool Reseal(std::string_view text, std::string* out) {
  lr::Json doc;
  lr::JsonError jerror;
  if (!lr::ParseJson(text, &doc, &jerror) || !doc.is_object()) return false;
  doc.Erase("checksum_sha256");
  const std::string sum = lr::Sha256Hex(lr::WriteJson(doc, lr::JsonStyle::kCompact));
  doc.Set("checksum_sha256", lr::Json(sum));
  *out = lr::WriteJson(doc, lr::JsonStyle::kPretty);
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  Exercise(text);
  std::string sealed;
  if (Reseal(text, &sealed)) Exercise(sealed);
  return 0;
}

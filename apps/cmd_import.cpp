// deflect import EXPORT --out TRACKER.csv [--format auto|leica|points]
// A tracker instrument's own export -> the contract's tracker log (split
// logs: t_s,X_mm,Y_mm,Z_mm,valid + channels) with `# time_origin` metadata.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "command.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/log_writer.hpp"
#include "libfit/io/tracker_export.hpp"

namespace {

namespace io = libfit::io;

struct Args {
  std::string input, out, format = "auto";
  bool quiet = false;
};

int Run(const Args& a) {
  io::ExportOptions eo;
  if (!io::ExportFormatFromString(a.format, &eo.format))
    throw io::InputError("", 0, 0, "import: --format must be auto, leica or points, got '" + a.format + "'");
  io::OutputSet outputs;
  outputs.AddInput(a.input);  // never overwrite the instrument's file
  outputs.Reserve(a.out);
  io::ExportSummary s;
  io::Log log = io::ReadTrackerExport(a.input, eo, &s);
  log.metadata["source_file"] = std::filesystem::path(a.input).filename().string();
  log.metadata["source_sha256"] = log.sha256;
  io::WriteOptions wo;
  wo.tracker_channels = true;
  wo.time_decimals = 6;  // microsecond stamps survive
  wo.xyz_decimals = 6;   // [m] and [in] sources keep their digits
  wo.extra_decimals = 6;
  io::WriteTrackerLog(outputs.Add(a.out), log, 0.0, wo);
  outputs.Commit();
  if (!a.quiet) {
    std::cerr << "import: " << a.input << " (" << io::ToString(s.format) << ", " << s.encoding
              << (s.crlf ? ", CRLF" : "") << "): " << s.rows << " points";
    if (s.missing_measurements) std::cerr << ", " << s.missing_measurements << " without a measurement (valid = 0)";
    std::cerr << " -> " << a.out << "\n";
    for (const auto& c : s.columns) std::cerr << "  " << c << "\n";
    for (const char* k : {io::kTimeOriginKey, io::kLeveledKey})
      if (log.metadata.count(k)) std::cerr << "  " << k << ": " << log.metadata.at(k) << "\n";
  }
  return deflect::kExitOk;
}

}  // namespace

DEFLECT_COMMAND("import", "Convert a tracker's own export (Leica CSV, point list) to a tracker log",
                [](CLI::App& sub) {
                  auto a = std::make_shared<Args>();
                  sub.add_option("export", a->input, "The instrument's export file")->required()->check(CLI::ExistingFile);
                  sub.add_option("--out", a->out, "Tracker log to write (TRACKER.csv)")->required();
                  sub.add_option("--format", a->format, "auto (from the header), leica or points");
                  sub.add_flag("--quiet", a->quiet, "No summary on stderr");
                  return std::function<int()>([a] { return Run(*a); });
                });

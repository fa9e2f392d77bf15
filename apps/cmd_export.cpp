// deflect export COMP.json --format legacy-csv|c-header [--out FILE]: the
// compensation file's legacy section (the paper's 12 delta_ij, projected
// from the fitted model, with the projection error) for controllers that
// only implement the paper's formula.
#include <iostream>
#include <memory>
#include <string>

#include "command.hpp"
#include "libfit/export/legacy.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace {

namespace rt = libfit::runtime;

struct Args {
  std::string comp, format, out;
};

int Run(const Args& a) {
  libfit::io::OutputSet outputs;
  outputs.AddInput(a.comp);
  if (!a.out.empty()) outputs.Reserve(a.out);
  rt::CompFile f;
  rt::LoadError e;
  if (rt::LoadCompFilePath(a.comp, &f, &e) != rt::LoadStatus::kOk)
    throw libfit::io::InputError(a.comp, e.line, e.column, e.message);
  const std::string text = a.format == "c-header" ? libfit::exporter::LegacyCHeader(f) : libfit::exporter::LegacyCsv(f);
  (a.out.empty() ? outputs.Stdout() : outputs.Add(a.out)) << text;
  outputs.Commit();
  return deflect::kExitOk;
}

}  // namespace

DEFLECT_COMMAND("export", "Write a compensation file's legacy 12-delta table as CSV or a C header", [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("comp", a->comp, "Compensation file (COMP.json)")->required();
  sub.add_option("--format", a->format, "legacy-csv or c-header")
      ->required()
      ->check(CLI::IsMember({"legacy-csv", "c-header"}));
  sub.add_option("--out", a->out, "Output file (default stdout)");
  return std::function<int()>([a] { return Run(*a); });
});

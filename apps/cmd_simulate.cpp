// deflect simulate SCENARIO.json --out LOG.csv --truth TRUTH.json [--seed N]
//   [--truth-rows ROWS.csv] [--split TRACKER.csv CONTROLLER.csv]
// Synthetic laser-tracker logs with ground truth (docs/formats.md).
#include <cstdint>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "command.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/log_writer.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/sim/scenario.hpp"
#include "libfit/sim/simulator.hpp"

namespace {

struct Args {
  std::string scenario, out, truth, truth_rows;
  std::vector<std::string> split;
  std::uint64_t seed = 1;
  int time_decimals = libfit::io::WriteOptions{}.time_decimals;
};

int Run(const Args& a) {
  if (a.out.empty() && a.split.empty())
    throw libfit::io::InputError("", 0, 0, "simulate: give --out LOG.csv and/or --split TRACKER.csv CONTROLLER.csv");
  if (!a.split.empty() && a.split.size() != 2)
    throw libfit::io::InputError("", 0, 0, "simulate: --split takes two files: TRACKER.csv CONTROLLER.csv");
  // Every output checked now, written together at the end.
  libfit::io::OutputSet outputs;
  outputs.AddInput(a.scenario);
  for (const auto* p : {&a.out, &a.truth, &a.truth_rows})
    if (!p->empty()) outputs.Reserve(*p);
  for (const auto& p : a.split) outputs.Reserve(p);
  libfit::io::WriteOptions wo;
  wo.time_decimals = a.time_decimals;
  std::string why;
  if (!wo.IsValid(&why)) throw libfit::io::InputError("", 0, 0, "simulate: --time-decimals: " + why);
  const libfit::sim::Scenario s = libfit::sim::ReadScenarioFile(a.scenario);
  libfit::sim::SimOptions opt;
  opt.split = !a.split.empty();
  const libfit::sim::SimOutput r = libfit::sim::Simulate(s, a.seed, opt);

  auto open = [&](const std::string& path) -> std::ostream& { return outputs.Add(path); };
  if (!a.out.empty()) libfit::io::WriteLog(open(a.out), r.log, wo);
  if (opt.split) {
    libfit::io::WriteTrackerLog(open(a.split[0]), r.tracker_log, r.clock_offset_s, wo);
    libfit::io::WriteControllerLog(open(a.split[1]), r.controller_log, 0.0, wo);
  }
  nlohmann::json truth = r.truth;
  truth["files"] = {{"log", a.out}, {"truth_rows", a.truth_rows}};
  if (opt.split) truth["files"]["tracker"] = a.split[0], truth["files"]["controller"] = a.split[1];
  if (!a.truth.empty()) open(a.truth) << truth.dump(1) << "\n";
  if (!a.truth_rows.empty()) libfit::sim::WriteTruthRows(open(a.truth_rows), r.rows);
  outputs.Commit();
  const auto& c = r.truth["samples"];
  std::cerr << "simulate: " << r.log.size() << " rows, " << c["duration_s"].get<double>() << " s; settled "
            << c["settled"] << ", dynamic " << c["dynamic"] << ", relock " << c["relock"] << ", no measurement "
            << c["no_measurement"] << ", outliers " << c["outliers"] << "\n";
  return deflect::kExitOk;
}

}  // namespace

DEFLECT_COMMAND("simulate", "Simulate a laser-tracker calibration log with ground truth", [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("scenario", a->scenario, "Scenario JSON (see data/README.md)")->required()->check(CLI::ExistingFile);
  sub.add_option("--out", a->out, "Combined log CSV (docs/formats.md)");
  sub.add_option("--truth", a->truth, "Truth JSON: parameters, station poses, dz grid, sample counts");
  sub.add_option("--truth-rows", a->truth_rows, "Per-row truth CSV (class, sag, components)");
  sub.add_option("--seed", a->seed, "Random seed (deterministic output per seed)");
  sub.add_option("--split", a->split, "Also write TRACKER.csv CONTROLLER.csv with a clock offset")->expected(2);
  sub.add_option("--time-decimals", a->time_decimals, "Decimals of t_s (default 4; 3: stamps rounded to 1 ms)");
  return std::function<int()>([a] { return Run(*a); });
});

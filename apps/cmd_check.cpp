// deflect check COMP.json LOG.csv [--max-rms MM] [--max-abs MM] [--json OUT.json]
// deflect check COMP.json --tracker T.csv [--tracker T2.csv ...] --controller C.csv [...]
// Evaluates a compensation against a recorded log (docs/cli.md):
//  - a verification run recorded with compensation on (a nonzero comp_mm
//    column): the fork should sit at the target z_mm - comp_mm; the tracker
//    registration (and r0, e) is fitted to that, the vertical residual is what
//    the compensation left;
//  - a fresh log (no comp_mm): the model predicts the sag it would remove; the
//    registration is fitted with the model fixed and the residual is what
//    would remain after compensation.
// Exit 1 when a gate fails, 2 on bad input.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "libfit/fit/check.hpp"
#include "libfit/fit/fit.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/fit/report.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/prep/classify.hpp"
#include "libfit/prep/derived.hpp"
#include "libfit/prep/lag_channels.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/log_consistency.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/io/tracker_input.hpp"
#include "libfit/prep/station_merge.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace {

namespace fit = libfit::fit;
namespace io = libfit::io;
namespace prep = libfit::prep;

struct Args {
  std::string comp, log, json_out, controller;
  std::vector<std::string> trackers;
  double clock_offset_s = std::numeric_limits<double>::quiet_NaN();
  double clock_window_s = prep::StationMergeOptions{}.clock_window_s;
  double max_rms_mm = std::numeric_limits<double>::infinity();
  double max_abs_mm = std::numeric_limits<double>::infinity();
};

int Run(const Args& a) {
  if (!(a.max_rms_mm > 0.0) || !(a.max_abs_mm > 0.0)) throw io::InputError("", 0, 0, "check: gates must be > 0 mm");
  io::OutputSet outputs;
  outputs.AddInput(a.comp);
  outputs.AddInput(a.log);
  if (!a.json_out.empty()) outputs.Reserve(a.json_out);
  libfit::runtime::CompFile cf;
  libfit::runtime::LoadError le;
  if (libfit::runtime::LoadCompFilePath(a.comp, &cf, &le) != libfit::runtime::LoadStatus::kOk)
    throw io::InputError(a.comp, le.line, le.column, le.message);
  if (a.log.empty() == a.trackers.empty() || a.trackers.empty() != a.controller.empty())
    throw io::InputError("", 0, 0, "check: give LOG.csv, or --tracker T.csv ... --controller C.csv");
  if (a.trackers.size() > 1 && !std::isnan(a.clock_offset_s))
    throw io::InputError("", 0, 0, "check: --clock-offset with one --tracker only");
  if (!(a.clock_window_s > 0)) throw io::InputError("", 0, 0, "check: --clock-window must be > 0 s");
  std::vector<io::Log> logs;
  if (!a.log.empty()) {
    logs.push_back(io::ReadLog(a.log, io::ReadOptions{}));
  } else {
    std::vector<io::Log> ts;
    for (std::size_t k = 0; k < a.trackers.size(); ++k) ts.push_back(io::ReadTrackerInput(a.trackers[k], static_cast<int>(k)));
    io::ReadOptions rc;
    rc.kind = io::LogKind::kController;
    const io::Log c = io::ReadLog(a.controller, rc);
    prep::StationMergeOptions so;
    so.merge.offset_s = a.clock_offset_s;
    so.clock_window_s = a.clock_window_s;
    logs = prep::MergeStations(ts, c, so);
  }
  std::vector<const io::Log*> all;
  for (const auto& l : logs) all.push_back(&l);
  io::CheckSameRobot(all);
  for (const auto& l : logs) io::CheckLogRobot(l, cf.provenance.robot_id, a.comp);
  std::vector<std::vector<io::SampleClass>> classes;
  for (auto& l : logs) {
    prep::AddDerivedChannels(l);
    prep::AddLagChannelsFor(l, cf.model.variables());  // the lagged sensors the file reads, as deflect fit made them
    prep::ClassifySummary cs;
    classes.push_back(prep::ClassifySamples(l, prep::ClassifyOptionsFor(l), &cs));
    for (const std::string& w : cs.warnings) std::cerr << "deflect check: warning: " << w << "\n";
  }
  const std::string log_name = a.log.empty() ? a.controller : a.log;
  fit::FitProblem problem = fit::MakeFitProblem(logs, classes, fit::GroupingOptions{}, cf.x_max_mm, cf.z_max_mm);
  for (const auto& v : cf.model.variables())
    if (problem.FindChannel(v) < 0)
      throw io::InputError(log_name, 0, 0, "the compensation needs channel '" + v + "', which the log lacks");

  bool verification = false;
  for (const auto& g : problem.groups) verification = verification || g.comp_mm != 0.0;
  fit::SetSolverLogging(false);
  libfit::model::Model model = cf.model;
  if (verification) {
    // Target height z_r = z_mm - comp_mm; nothing left to predict.
    const int cz = problem.FindChannel("z_mm");
    for (int g = 0; g < problem.num_groups(); ++g) {
      auto& gr = problem.groups[static_cast<std::size_t>(g)];
      gr.z_mm -= gr.comp_mm;
      problem.channels[static_cast<std::size_t>(g) * problem.channel_names.size() + static_cast<std::size_t>(cz)] = gr.z_mm;
    }
    model = libfit::model::Model({"z_mm", "x_mm", "theta_deg"});
  }
  const fit::CheckResult cr = fit::CheckModel(problem, model);
  const fit::FitResult& r = cr.registration;
  if (!r.summary.usable) throw io::InputError(log_name, 0, 0, "registration failed: " + r.summary.message);
  std::vector<double> vert, unc;
  for (const auto& g : r.residuals)
    if (g.active) {
      vert.push_back(g.vertical_mm);
      unc.push_back(g.measured_sag_mm);
    }
  const fit::ResidualStats stats = fit::ComputeResidualStats(vert);
  const double rms = stats.rms_mm, mx = stats.max_abs_mm;
  const bool rms_ok = rms <= a.max_rms_mm, abs_ok = mx <= a.max_abs_mm;
  std::printf("check %s against %s (%s)\n", a.comp.c_str(), log_name.c_str(),
              verification ? "verification run, compensation on" : "fresh log, compensation predicted");
  std::printf("  groups %d, samples %zu, stations %zu, down-weighted %d\n", r.summary.groups, problem.counts.used,
              problem.stations.size(), r.summary.downweighted_groups);
  const fit::ResidualStats u = fit::ComputeResidualStats(unc);
  if (!verification)
    std::printf("  uncompensated vertical error: rms %.4f mm, max |.| %.4f mm\n", u.rms_mm, u.max_abs_mm);
  std::printf("  residual vertical error:      rms %.4f mm (+- %.4f), max |.| %.4f mm, p95 |.| %.4f mm\n", rms,
              cr.rms_se_mm, mx, stats.p95_abs_mm);
  if (std::isfinite(a.max_rms_mm)) std::printf("  gate rms <= %.4f mm: %s\n", a.max_rms_mm, rms_ok ? "pass" : "FAIL");
  if (std::isfinite(a.max_abs_mm)) std::printf("  gate max <= %.4f mm: %s\n", a.max_abs_mm, abs_ok ? "pass" : "FAIL");
  if (!a.json_out.empty()) {
    nlohmann::json residual_json = fit::StatsToJson(stats);
    residual_json["rms_se_mm"] = std::isfinite(cr.rms_se_mm) ? nlohmann::json(cr.rms_se_mm) : nlohmann::json();
    nlohmann::json j = {{"format", "deflect-check/1"}, {"mode", verification ? "verification" : "fresh"},
                        {"residual", residual_json}, {"uncompensated", fit::StatsToJson(u)},
                        {"gates", {{"max_rms_mm", std::isfinite(a.max_rms_mm) ? nlohmann::json(a.max_rms_mm) : nlohmann::json()},
                                   {"max_abs_mm", std::isfinite(a.max_abs_mm) ? nlohmann::json(a.max_abs_mm) : nlohmann::json()},
                                   {"pass", rms_ok && abs_ok}}}};
    outputs.Add(a.json_out) << j.dump(1) << "\n";
  }
  outputs.Commit();
  return rms_ok && abs_ok ? deflect::kExitOk : deflect::kExitGateFailed;
}

}  // namespace

DEFLECT_COMMAND("check", "Evaluate a compensation file against a recorded log (CI gate)", [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("comp", a->comp, "Compensation file (COMP.json)")->required();
  sub.add_option("log", a->log, "Recorded log: a verification run (comp_mm) or a fresh log");
  sub.add_option("--tracker", a->trackers, "Instead of LOG.csv: tracker log or the instrument's export, one per station (repeatable)")
      ->allow_extra_args(false)  // one file per --tracker: a positional after it stays a positional
      ->check(CLI::ExistingFile);
  sub.add_option("--controller", a->controller, "Controller log (with --tracker)")->check(CLI::ExistingFile);
  sub.add_option("--clock-offset", a->clock_offset_s, "Known tracker/controller clock offset (s)");
  sub.add_option("--clock-window", a->clock_window_s,
                 "Search +- this (s) around the offset the logs' time origins give (default 60)");
  sub.add_option("--max-rms", a->max_rms_mm, "Gate: residual rms (mm)");
  sub.add_option("--max-abs", a->max_abs_mm, "Gate: residual max |.| (mm)");
  sub.add_option("--json", a->json_out, "Also write the figures as JSON");
  return std::function<int()>([a] { return Run(*a); });
});

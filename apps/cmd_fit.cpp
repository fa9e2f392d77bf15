// deflect fit LOG.csv [LOG2.csv ...] --out COMP.json --report REPORT.json
//   [--tracker T.csv [--tracker T2.csv ...] --controller C.csv] [--model paper|auto] [--no-diagnose]
// Joint tracker registration + deflection fit (docs/cli.md, docs/formats.md).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "libfit/diag/diagnose.hpp"
#include "libfit/diag/verdict.hpp"
#include "libfit/export/comp_file_writer.hpp"
#include "libfit/fit/pipeline.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/fit/report.hpp"
#include "libfit/prep/classify.hpp"
#include "libfit/prep/derived.hpp"
#include "libfit/io/error.hpp"
#include "libfit/prep/lag_channels.hpp"
#include "libfit/io/log_consistency.hpp"
#include "libfit/prep/merge.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/progress.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/io/tracker_input.hpp"
#include "libfit/prep/station_merge.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "libfit/export/envelope.hpp"
#include <filesystem>

#include "libfit/plot/from_fit.hpp"  // --plots, --html

namespace {

namespace fit = libfit::fit;
namespace io = libfit::io;
namespace prep = libfit::prep;
using nlohmann::json;

struct Args {
  std::vector<std::string> logs, trackers;
  std::string controller, out, report, model = "paper", folds = "auto", loss = "huber";
  std::string plots_dir, html;  // --plots DIR, --html FILE
  std::string settle = "auto";  // --settle auto|S
  double x_max_mm = 0.0, z_max_mm = 0.0, clock_offset_s = std::numeric_limits<double>::quiet_NaN();
  double clock_window_s = prep::StationMergeOptions{}.clock_window_s;
  double level_sigma_arcsec = fit::FitOptions{}.level_sigma_arcsec;
  bool no_diagnose = false, quiet = false, require_explained = false, motion_inputs = false, verbose = false;
  double max_dz_sigma_mm = libfit::diag::VerdictOptions{}.coverage_limit_mm;
  double max_x_extrapolation = libfit::diag::VerdictOptions{}.max_x_extrapolation;
};

std::string NowUtc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

// --x-max/--z-max: a stroke is a finite length > 0.
const CLI::Validator kStrokeMm(
    [](std::string& s) -> std::string {
      double v = 0.0;
      try {
        std::size_t used = 0;
        v = std::stod(s, &used);
        if (used != s.size()) v = 0.0;
      } catch (const std::exception&) {
      }
      return std::isfinite(v) && v > 0.0 ? std::string() : "must be a finite stroke > 0 mm, got '" + s + "'";
    },
    "MM>0");

int Run(const Args& a) {
  if (a.out.empty() || a.report.empty()) throw io::InputError("", 0, 0, "fit: --out COMP.json and --report REPORT.json are required");
  if (!(a.max_dz_sigma_mm > 0.0)) throw io::InputError("", 0, 0, "fit: --max-dz-sigma must be > 0 mm");
  if (!(a.max_x_extrapolation >= 1.0) || !std::isfinite(a.max_x_extrapolation))
    throw io::InputError("", 0, 0, "fit: --max-x-extrapolation must be a finite number >= 1");
  if (a.logs.empty() && (a.trackers.empty() || a.controller.empty()))
    throw io::InputError("", 0, 0, "fit: give LOG.csv files and/or --tracker T.csv --controller C.csv");
  if (a.trackers.empty() != a.controller.empty())
    throw io::InputError("", 0, 0, "fit: --tracker and --controller go together");
  if (a.trackers.size() > 1 && !std::isnan(a.clock_offset_s))
    throw io::InputError("", 0, 0, "fit: --clock-offset with one --tracker only (several: time origins or the estimate)");
  if (!(a.clock_window_s > 0)) throw io::InputError("", 0, 0, "fit: --clock-window must be > 0 s");
  if (!(a.level_sigma_arcsec >= 0) || !std::isfinite(a.level_sigma_arcsec))
    throw io::InputError("", 0, 0, "fit: --level-sigma must be >= 0 arcsec");
  if (std::isinf(a.clock_offset_s))
    throw io::InputError("", 0, 0, "fit: --clock-offset must be a finite number of seconds");
  // Every output of the run, committed together at the end; checked now.
  io::OutputSet outputs;
  for (const auto& path : a.logs) outputs.AddInput(path);
  for (const auto& t : a.trackers) outputs.AddInput(t);
  outputs.AddInput(a.controller);
  outputs.Reserve(a.out);
  outputs.Reserve(a.report);
  if (!a.html.empty()) outputs.Reserve(a.html);
  fit::PipelineOptions po;
  if (a.model == "auto") po.auto_model = true;
  else if (a.model != "paper") throw io::InputError("", 0, 0, "fit: --model must be paper or auto, got '" + a.model + "'");
  if (!fit::FoldKindFromString(a.folds, &po.holdout.kind))
    throw io::InputError("", 0, 0, "fit: --folds must be auto, sweep, group, pass, station, theta, session or time_block");
  if (a.loss == "huber") po.fit.loss = fit::LossKind::kHuber;
  else if (a.loss == "cauchy") po.fit.loss = fit::LossKind::kCauchy;
  else if (a.loss == "none") po.fit.loss = fit::LossKind::kNone;
  else throw io::InputError("", 0, 0, "fit: --loss must be huber, cauchy or none");
  po.fit.progress = true;
  fit::SetSolverLogging(a.verbose);
  po.fit.level_sigma_arcsec = a.level_sigma_arcsec;
  po.holdout.progress = true;

  // Read (the reader throws InputError with file, line, column).
  std::vector<io::Log> logs;
  json inputs = json::array(), clock;
  io::ReadOptions ro;
  for (const auto& path : a.logs) {
    io::Progress pr("fit: reading " + path, 0);
    io::ReadSummary rs;
    logs.push_back(io::ReadLog(path, ro, &rs));
    inputs.push_back({{"path", path}, {"sha256", logs.back().sha256}, {"rows", rs.rows},
                      {"missing_measurements", rs.missing_measurements}});
  }
  std::vector<std::string> tracker_channels;  // measured by the instrument: unknown to the controller
  if (!a.trackers.empty()) {
    io::Progress pr("fit: reading and merging " + std::to_string(a.trackers.size()) + " tracker log(s) + " + a.controller, 0);
    std::vector<io::Log> ts;
    for (std::size_t k = 0; k < a.trackers.size(); ++k) ts.push_back(io::ReadTrackerInput(a.trackers[k], static_cast<int>(k)));
    io::ReadOptions rc = ro;
    rc.kind = io::LogKind::kController;
    const io::Log c = io::ReadLog(a.controller, rc);
    prep::StationMergeOptions so;
    so.merge.offset_s = a.clock_offset_s;
    so.clock_window_s = a.clock_window_s;
    std::vector<prep::StationMergeSummary> ms;
    for (io::Log& m : prep::MergeStations(ts, c, so, &ms)) logs.push_back(std::move(m));
    for (std::size_t k = 0; k < ts.size(); ++k) {
      inputs.push_back({{"path", a.trackers[k]}, {"sha256", ts[k].sha256}, {"rows", ts[k].size()}, {"role", "tracker"},
                        {"format", ts[k].metadata.count("source_format") ? ts[k].metadata.at("source_format") : "log"}});
      for (const auto& ch : ts[k].extra) tracker_channels.push_back(ch.name);
    }
    inputs.push_back({{"path", a.controller}, {"sha256", c.sha256}, {"rows", c.size()}, {"role", "controller"}});
    json per = json::array();
    for (const auto& m : ms)
      per.push_back({{"tracker", m.tracker_path}, {"mode", m.merge.point_mode ? "points" : "continuous"},
                     {"source", m.offset_source},
                     {"origin_offset_s", std::isfinite(m.origin_offset_s) ? json(m.origin_offset_s) : json()},
                     {"offset_s", m.merge.offset_s}, {"offset_sigma_s", m.merge.offset_sigma_s},
                     {"estimated", m.merge.estimated}, {"correlation", m.merge.correlation},
                     {"points_at_rest", m.merge.points_at_rest}, {"rows", m.rows}, {"interpolated", m.merge.interpolated},
                     {"message", m.merge.message}});
    const auto& m0 = ms.front().merge;
    clock = {{"offset_s", m0.offset_s}, {"offset_sigma_s", m0.offset_sigma_s}, {"estimated", m0.estimated},
             {"correlation", m0.correlation}, {"rows", m0.rows}, {"interpolated", m0.interpolated},
             {"message", m0.message}, {"trackers", per}};
  }
  {
    std::vector<const io::Log*> all;
    for (const auto& l : logs) all.push_back(&l);
    io::CheckSameRobot(all);  // logs that contradict each other are refused, naming both
  }
  // Classify (time base, motion, settle window from the ring-down unless --settle S), then group.
  prep::ClassifyOptions co;
  if (a.settle != "auto") {
    char* end = nullptr;
    co.settle_s = std::strtod(a.settle.c_str(), &end);
    if (a.settle.empty() || *end != '\0' || !(co.settle_s >= 0) || !std::isfinite(co.settle_s))
      throw io::InputError("", 0, 0, "fit: --settle must be auto or a time in seconds >= 0, got '" + a.settle + "'");
    co.settle_from_data = false;
  }
  std::vector<std::vector<io::SampleClass>> classes;
  std::vector<prep::ClassifySummary> summaries;
  for (auto& log : logs) {
    io::Progress pr("fit: classifying " + log.path, 0);
    prep::AddDerivedChannels(log);
    prep::AddLagChannels(log, prep::DefaultLagTimes());
    prep::ClassifyOptions lo = prep::ClassifyOptionsFor(log);  // stop-and-measure exports: no re-lock rule
    lo.settle_s = co.settle_s;
    lo.settle_from_data = co.settle_from_data;
    summaries.emplace_back();
    classes.push_back(prep::ClassifySamples(log, lo, &summaries.back()));
  }
  fit::FitProblem problem = fit::MakeFitProblem(logs, classes, fit::GroupingOptions{}, a.x_max_mm, a.z_max_mm);
  fit::SetClassification(&problem, std::move(summaries));
  for (const std::string& w : problem.counts.warnings) std::cerr << "deflect fit: warning: " << w << "\n";

  fit::PipelineResult pr = fit::RunFit(problem, po);
  if (!pr.final_fit.fit.summary.usable)
    throw io::InputError(a.logs.empty() ? a.controller : a.logs.front(), 0, 0,
                         "fit failed: " + pr.final_fit.fit.summary.termination + ": " + pr.final_fit.fit.summary.message);

  fit::ReportInput ri;
  ri.problem = &problem;
  ri.baseline = pr.baseline;
  ri.final_fit = pr.final_fit;
  ri.candidates = pr.candidates;
  ri.selection_folds = pr.selection_folds;
  ri.selected = pr.final_fit.name;
  ri.between_directions_rms_mm = pr.between_directions_rms_mm;
  ri.inputs = inputs;
  ri.clock = clock;
  ri.options = {{"model", a.model}, {"folds", a.folds}, {"loss", a.loss}, {"diagnose", !a.no_diagnose}};
  // Residual diagnosis (libfit/diag/diagnose.hpp) unless --no-diagnose:
  // adds the effects the model lacks (nuisances fitted, not exported) and
  // fills ri.effects (docs/formats.md "effects"), ri.diagnosis and ri.final_fit.
  libfit::diag::DiagnosisResult dr;  // no effects without the diagnosis
  if (!a.no_diagnose) {
    libfit::diag::DiagnosisOptions dopt;
    dopt.pipeline = po;
    dopt.candidates.motion_inputs = a.motion_inputs;
    dopt.progress = true;
    for (const auto& ch : tracker_channels) dopt.candidates.unknown_channels.push_back(ch);
    dr = libfit::diag::Diagnose(problem, pr.final_fit, dopt);
    ri.final_fit = dr.final_fit;
    ri.effects = dr.effects_json;
    ri.diagnosis = dr.diagnosis_json;
  }
  // The verdict: is what the exported model leaves at the noise floor?
  const fit::NoiseFloor noise = fit::EstimateNoiseFloor(problem, ri.final_fit.fit);
  std::vector<std::string> advice;  // the nuisances' advice (REPORT.json diagnosis.advice)
  for (const libfit::diag::EffectResult& e : dr.effects)
    if (!e.candidate.compensable) advice.push_back(e.candidate.name + ": " + e.candidate.advice);
  libfit::diag::VerdictOptions verdict_options;
  verdict_options.coverage_limit_mm = a.max_dz_sigma_mm;
  verdict_options.max_x_extrapolation = a.max_x_extrapolation;
  const libfit::diag::Verdict verdict =
      libfit::diag::MakeVerdict(problem, ri.final_fit, noise, po.fit, advice, verdict_options, dr.rivals);
  ri.noise = &noise;
  ri.verdict = libfit::diag::ToJson(verdict);
  ri.exported_holdout = &verdict.exported_holdout;
  // Compensation file through the one writer.
  libfit::runtime::CompFile cf;
  cf.model = ri.final_fit.fit.model;
  cf.x_max_mm = problem.x_max_mm;
  cf.z_max_mm = problem.z_max_mm;
  std::vector<double> group_theta_deg;
  for (const auto& g : problem.groups) group_theta_deg.push_back(g.theta_deg);
  cf.envelope = libfit::exporter::MakeEnvelope(cf.model, problem.ranges, group_theta_deg);
  auto& prov = cf.provenance;
  prov.created_utc = NowUtc();
  prov.toolkit_version = deflect::kVersion;
  for (const auto& in : inputs)
    prov.inputs.push_back({in["path"].get<std::string>(), in["sha256"].get<std::string>(), in["rows"].get<long>()});
  for (const auto& log : logs)
    for (const auto& [k, v] : log.metadata) {
      if (k == "robot_id" && prov.robot_id.empty()) prov.robot_id = v;
      prov.metadata.emplace(k, v);
    }
  prov.fit_summary.Set("model", ri.final_fit.name);
  prov.fit_summary.Set("rms_mm", ri.final_fit.fit.rms_vertical_mm);
  prov.fit_summary.Set("holdout_rms_mm", std::isfinite(ri.final_fit.holdout.rms_mm) ? libfit::runtime::Json(ri.final_fit.holdout.rms_mm) : libfit::runtime::Json());
  prov.fit_summary.Set("baseline_holdout_rms_mm", std::isfinite(ri.baseline.holdout.rms_mm) ? libfit::runtime::Json(ri.baseline.holdout.rms_mm) : libfit::runtime::Json());
  prov.fit_summary.Set("groups", ri.final_fit.fit.summary.groups);
  prov.fit_summary.Set("samples_used", static_cast<long>(problem.counts.used));

  std::string comp_text;
  try {
    comp_text = libfit::exporter::SerializeCompFile(cf);
  } catch (const std::invalid_argument& e) {
    throw io::InputError(a.out, 0, 0, std::string("compensation file not written: ") + e.what());
  }
  // The check a fresh log of this program will show: `deflect check` on the
  // calibration log with the file as written, plus the fit's optimism.
  libfit::runtime::CompFile written;
  std::string load_error;
  if (libfit::runtime::LoadCompFile(comp_text, &written, &load_error) != libfit::runtime::LoadStatus::kOk)
    throw io::InputError(a.out, 0, 0, "compensation file not written: it does not load back: " + load_error);
  const fit::CheckPrediction predicted =
      fit::PredictCheck(problem, written.model, ri.final_fit.fit, ri.final_fit.holdout.vertical_mm);
  ri.predicted_check = &predicted;
  const json report = fit::BuildReport(ri);

  // Plots and HTML report: rendered and staged with the other outputs.
  std::unique_ptr<libfit::plot::FitVisuals> visuals;
  if (!a.plots_dir.empty() || !a.html.empty()) {
    libfit::plot::FitVisualsRequest vr;
    vr.problem = &problem;
    vr.baseline = &ri.baseline.fit;
    const bool one_model = ri.final_fit.name == ri.baseline.name && dr.effects.empty();
    vr.final_fit = one_model ? nullptr : &ri.final_fit.fit;
    vr.report = &report;
    vr.text_report = fit::FormatTextReport(report);
    const std::filesystem::path first(a.logs.empty() ? a.controller : a.logs.front());
    vr.options.title = (first.parent_path().filename() / first.filename()).string();  // e.g. xcubed/log.csv
    vr.options.max_bins = libfit::diag::ProfileOptions{}.max_bins;  // the diagnosis's bins
    for (const libfit::diag::EffectResult& e : dr.effects)
      libfit::plot::AddFlagged(e.candidate.name, e.candidate.channels, &vr.options.flagged);
    vr.plots_dir = a.plots_dir;
    vr.html_path = a.html;
    visuals = std::make_unique<libfit::plot::FitVisuals>(vr, outputs);
  }

  // COMP, REPORT, plots, HTML and the text report: all complete, then renamed.
  for (const auto& w : problem.warnings) std::cerr << "deflect: warning: " << w << "\n";
  outputs.Add(a.out) << comp_text;
  outputs.Add(a.report) << report.dump(1) << "\n";
  if (!a.quiet) {
    outputs.Stdout() << fit::FormatTextReport(report);
    if (!ri.diagnosis.is_null()) outputs.Stdout() << libfit::diag::FormatDiagnosisText(ri.diagnosis, ri.effects);
  }
  outputs.Commit();
  if (a.require_explained && (!verdict.explained || !verdict.coverage.determined)) {
    std::cerr << "deflect: verdict: " << verdict.message << "\n";
    return deflect::kExitGateFailed;
  }
  return deflect::kExitOk;
}

}  // namespace

DEFLECT_COMMAND("fit", "Fit the deflection model and tracker registration; write COMP.json and REPORT.json",
                [](CLI::App& sub) {
                  auto a = std::make_shared<Args>();
                  sub.add_option("logs", a->logs, "Combined measurement logs (docs/formats.md)");
                  sub.add_option("--tracker", a->trackers, "Tracker log or the instrument's export, one per station (repeatable)")
                      ->allow_extra_args(false)  // one file per --tracker: a positional after it stays a positional
                      ->check(CLI::ExistingFile);
                  sub.add_option("--controller", a->controller, "Separate controller log")->check(CLI::ExistingFile);
                  sub.add_option("--out", a->out, "Compensation file to write (COMP.json)");
                  sub.add_option("--report", a->report, "Fit report to write (REPORT.json)");
                  sub.add_option("--model", a->model, "paper (the 12-delta model) or auto (orders by hold-out)");
                  sub.add_option("--folds", a->folds, "Hold-out folds: auto, sweep, group, pass, station, theta, session, time_block");
                  sub.add_option("--loss", a->loss, "Robust loss: huber, cauchy, none");
                  sub.add_option("--x-max", a->x_max_mm, "x stroke x_m (mm); default: metadata or data maximum")
                      ->check(kStrokeMm);
                  sub.add_option("--z-max", a->z_max_mm, "z stroke z_m (mm); default: metadata or data maximum")
                      ->check(kStrokeMm);
                  sub.add_option("--clock-offset", a->clock_offset_s, "Known tracker/controller clock offset (s)");
                  sub.add_option("--clock-window", a->clock_window_s,
                                 "Search +- this (s) around the offset the logs' time origins give (default 60)");
                  sub.add_option("--level-sigma", a->level_sigma_arcsec,
                                 "Level accuracy of a leveled tracker (arcsec, default 2; 0: no level prior)");
                  sub.add_option("--settle", a->settle,
                                 "Settle window after motion: auto (from the ring-down, default) or seconds");
                  sub.add_flag("--no-diagnose", a->no_diagnose, "Skip the residual diagnosis");
                  sub.add_option("--plots", a->plots_dir, "Directory for the diagnostic plots (PNG, created if missing)");
                  sub.add_option("--html", a->html, "Self-contained HTML report (tables, text report, plots)");
                  sub.add_flag("--quiet", a->quiet, "No text report on stdout");
                  sub.add_flag("--motion-inputs", a->motion_inputs,
                               "The controller provides each axis' direction of motion: direction effects are compensable");
                  sub.add_flag("--verbose", a->verbose, "Solver messages on stderr");
                  sub.add_flag("--require-explained", a->require_explained,
                               "Exit 1 when the verdict is 'unexplained' or the compensation is not determined over its envelope (outputs are still written)");
                  sub.add_option("--max-dz-sigma", a->max_dz_sigma_mm,
                                 "Largest 1-sigma of the exported dz over the envelope (mm) for a determined compensation "
                                 "(verdict.coverage; default 0.05)");
                  sub.add_option("--max-x-extrapolation", a->max_x_extrapolation,
                                 "A direction measured only up to x_max / this is not determined (verdict.coverage.x_reach; "
                                 "default 2)");
                  return std::function<int()>([a] { return Run(*a); });
                });

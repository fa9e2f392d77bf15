// deflect fit LOG.csv [LOG2.csv ...] --out COMP.json --report REPORT.json
//   [--tracker T.csv --controller C.csv] [--model paper|auto] [--no-diagnose]
// Joint tracker registration + deflection fit (issue 4; contract sections 3, 4).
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
#include "libfit/fit/pipeline.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/fit/report.hpp"
#include "libfit/io/atomic_file.hpp"
#include "libfit/io/classify.hpp"
#include "libfit/io/derived.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/merge.hpp"
#include "libfit/io/progress.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/runtime/comp_file.hpp"
#ifdef LIBFIT_PLOT_HAS_FIT
#include <filesystem>

#include "libfit/plot/from_fit.hpp"  // --plots, --html (issue 8)
#endif

namespace {

namespace fit = libfit::fit;
namespace io = libfit::io;
using nlohmann::json;

struct Args {
  std::vector<std::string> logs;
  std::string tracker, controller, out, report, model = "paper", folds = "auto", loss = "huber";
  std::string plots_dir, html;  // --plots DIR, --html FILE (issue 8)
  std::string settle = "auto";  // --settle auto|S
  double x_max_mm = 0.0, z_max_mm = 0.0, clock_offset_s = std::numeric_limits<double>::quiet_NaN();
  bool no_diagnose = false, quiet = false;
};

std::string NowUtc() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

int Run(const Args& a) {
  if (a.out.empty() || a.report.empty()) throw io::InputError("", 0, 0, "fit: --out COMP.json and --report REPORT.json are required");
  if (a.logs.empty() && (a.tracker.empty() || a.controller.empty()))
    throw io::InputError("", 0, 0, "fit: give LOG.csv files and/or --tracker T.csv --controller C.csv");
  if (a.tracker.empty() != a.controller.empty())
    throw io::InputError("", 0, 0, "fit: --tracker and --controller go together");
  fit::PipelineOptions po;
  if (a.model == "auto") po.auto_model = true;
  else if (a.model != "paper") throw io::InputError("", 0, 0, "fit: --model must be paper or auto, got '" + a.model + "'");
  if (!fit::FoldKindFromString(a.folds, &po.holdout.kind))
    throw io::InputError("", 0, 0, "fit: --folds must be auto, pass, station, theta, session or time_block");
  if (a.loss == "huber") po.fit.loss = fit::LossKind::kHuber;
  else if (a.loss == "cauchy") po.fit.loss = fit::LossKind::kCauchy;
  else if (a.loss == "none") po.fit.loss = fit::LossKind::kNone;
  else throw io::InputError("", 0, 0, "fit: --loss must be huber, cauchy or none");
  po.fit.progress = true;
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
  if (!a.tracker.empty()) {
    io::Progress pr("fit: reading and merging " + a.tracker + " + " + a.controller, 0);
    io::ReadOptions rt = ro, rc = ro;
    rt.kind = io::LogKind::kTracker;
    rc.kind = io::LogKind::kController;
    const io::Log t = io::ReadLog(a.tracker, rt);
    const io::Log c = io::ReadLog(a.controller, rc);
    io::MergeOptions mo;
    mo.offset_s = a.clock_offset_s;
    io::MergeSummary ms;
    logs.push_back(io::MergeLogs(t, c, mo, &ms));
    logs.back().path = a.controller;
    inputs.push_back({{"path", a.tracker}, {"sha256", t.sha256}, {"rows", t.size()}, {"role", "tracker"}});
    inputs.push_back({{"path", a.controller}, {"sha256", c.sha256}, {"rows", c.size()}, {"role", "controller"}});
    clock = {{"offset_s", ms.offset_s}, {"offset_sigma_s", ms.offset_sigma_s}, {"estimated", ms.estimated},
             {"correlation", ms.correlation}, {"rows", ms.rows}, {"interpolated", ms.interpolated},
             {"message", ms.message}};
  }
  // Classify (time base, motion, settle window from the ring-down unless --settle S), then group.
  io::ClassifyOptions co;
  if (a.settle != "auto") {
    char* end = nullptr;
    co.settle_s = std::strtod(a.settle.c_str(), &end);
    if (a.settle.empty() || *end != '\0' || !(co.settle_s >= 0) || !std::isfinite(co.settle_s))
      throw io::InputError("", 0, 0, "fit: --settle must be auto or a time in seconds >= 0, got '" + a.settle + "'");
    co.settle_from_data = false;
  }
  std::vector<std::vector<io::SampleClass>> classes;
  std::vector<io::ClassifySummary> summaries;
  for (auto& log : logs) {
    io::Progress pr("fit: classifying " + log.path, 0);
    io::AddDerivedChannels(log);
    summaries.emplace_back();
    classes.push_back(io::ClassifySamples(log, co, &summaries.back()));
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
  ri.inputs = inputs;
  ri.clock = clock;
  ri.options = {{"model", a.model}, {"folds", a.folds}, {"loss", a.loss}, {"diagnose", !a.no_diagnose}};
  // Residual diagnosis (issue 5, libfit/diag/diagnose.hpp) unless --no-diagnose:
  // adds the effects the model lacks (nuisances fitted, not exported) and
  // fills ri.effects (contract section 4 "effects"), ri.diagnosis and ri.final_fit.
  if (!a.no_diagnose) {
    libfit::diag::DiagnosisOptions dopt;
    dopt.pipeline = po;
    dopt.progress = true;
    libfit::diag::DiagnosisResult dr = libfit::diag::Diagnose(problem, pr.final_fit, dopt);
    ri.final_fit = dr.final_fit;
    ri.effects = dr.effects_json;
    ri.diagnosis = dr.diagnosis_json;
  }
  const json report = fit::BuildReport(ri);

  // Compensation file through the one writer (issue 6).
  libfit::runtime::CompFile cf;
  cf.model = ri.final_fit.fit.model;
  cf.x_max_mm = problem.x_max_mm;
  cf.z_max_mm = problem.z_max_mm;
  for (const auto& [name, range] : problem.ranges) {
    if (name == "t_s" || name == "station" || name == "comp_mm" || name.find(':') != std::string::npos) continue;
    cf.envelope.push_back({name, range.first, range.second});
  }
  auto& prov = cf.provenance;
  prov.created_utc = NowUtc();
  prov.toolkit_version = "deflect 0.1.0";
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

  // Plots and HTML report (issue 8): rendered and staged now, committed with the report.
#ifdef LIBFIT_PLOT_HAS_FIT
  std::unique_ptr<libfit::plot::FitVisuals> visuals;
  if (!a.plots_dir.empty() || !a.html.empty()) {
    libfit::plot::FitVisualsRequest vr;
    vr.problem = &problem;
    vr.baseline = &ri.baseline.fit;
    const bool one_model = ri.final_fit.name == ri.baseline.name && report.value("effects", json::array()).empty();
    vr.final_fit = one_model ? nullptr : &ri.final_fit.fit;
    vr.report = &report;
    vr.text_report = fit::FormatTextReport(report);
    const std::filesystem::path first(a.logs.empty() ? a.controller : a.logs.front());
    vr.options.title = (first.parent_path().filename() / first.filename()).string();  // e.g. xcubed/log.csv
    vr.options.flagged = libfit::plot::FlaggedFromReport(report);
    vr.plots_dir = a.plots_dir;
    vr.html_path = a.html;
    visuals = std::make_unique<libfit::plot::FitVisuals>(vr);
  }
#else
  if (!a.plots_dir.empty() || !a.html.empty())
    throw io::InputError("", 0, 0, "fit: --plots and --html need the plot module, not in this build");
#endif

  // Write: report to a temporary first, then COMP (atomic), then commit the report.
  io::AtomicFile rep(a.report);
  rep.stream() << report.dump(1) << "\n";
  try {
    libfit::runtime::WriteCompFile(cf, a.out);
  } catch (const std::invalid_argument& e) {
    throw io::InputError(a.out, 0, 0, std::string("compensation file not written: ") + e.what());
  }
  rep.Commit();
#ifdef LIBFIT_PLOT_HAS_FIT
  if (visuals) visuals->Commit();
#endif
  if (!a.quiet) {
    std::cout << fit::FormatTextReport(report);
    if (report.contains("diagnosis")) std::cout << libfit::diag::FormatDiagnosisText(report["diagnosis"], report["effects"]);
  }
  return deflect::kExitOk;
}

}  // namespace

DEFLECT_COMMAND("fit", "Fit the deflection model and tracker registration; write COMP.json and REPORT.json",
                [](CLI::App& sub) {
                  auto a = std::make_shared<Args>();
                  sub.add_option("logs", a->logs, "Combined measurement logs (contract section 1)");
                  sub.add_option("--tracker", a->tracker, "Separate tracker log")->check(CLI::ExistingFile);
                  sub.add_option("--controller", a->controller, "Separate controller log")->check(CLI::ExistingFile);
                  sub.add_option("--out", a->out, "Compensation file to write (COMP.json)");
                  sub.add_option("--report", a->report, "Fit report to write (REPORT.json)");
                  sub.add_option("--model", a->model, "paper (the 12-delta model) or auto (orders by hold-out)");
                  sub.add_option("--folds", a->folds, "Hold-out folds: auto, pass, station, theta, session, time_block");
                  sub.add_option("--loss", a->loss, "Robust loss: huber, cauchy, none");
                  sub.add_option("--x-max", a->x_max_mm, "x stroke x_m (mm); default: metadata or data maximum");
                  sub.add_option("--z-max", a->z_max_mm, "z stroke z_m (mm); default: metadata or data maximum");
                  sub.add_option("--clock-offset", a->clock_offset_s, "Known tracker/controller clock offset (s)");
                  sub.add_option("--settle", a->settle,
                                 "Settle window after motion: auto (from the ring-down, default) or seconds");
                  sub.add_flag("--no-diagnose", a->no_diagnose, "Skip the residual diagnosis");
                  sub.add_option("--plots", a->plots_dir, "Directory for the diagnostic plots (PNG, created if missing)");
                  sub.add_option("--html", a->html, "Self-contained HTML report (tables, text report, plots)");
                  sub.add_flag("--quiet", a->quiet, "No text report on stdout");
                  return std::function<int()>([a] { return Run(*a); });
                });

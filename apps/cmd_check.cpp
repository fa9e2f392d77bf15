// deflect check COMP.json LOG.csv [--max-rms MM] [--max-abs MM] [--json OUT.json]
// Evaluates a compensation against a recorded log (issue 4; contract section 3):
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
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "libfit/fit/fit.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/fit/report.hpp"
#include "libfit/io/atomic_file.hpp"
#include "libfit/io/classify.hpp"
#include "libfit/io/derived.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/reader.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace {

namespace fit = libfit::fit;
namespace io = libfit::io;

struct Args {
  std::string comp, log, json_out;
  double max_rms_mm = std::numeric_limits<double>::infinity();
  double max_abs_mm = std::numeric_limits<double>::infinity();
};

int Run(const Args& a) {
  if (!(a.max_rms_mm > 0.0) || !(a.max_abs_mm > 0.0)) throw io::InputError("", 0, 0, "check: gates must be > 0 mm");
  libfit::runtime::CompFile cf;
  libfit::runtime::LoadError le;
  if (libfit::runtime::LoadCompFilePath(a.comp, &cf, &le) != libfit::runtime::LoadStatus::kOk)
    throw io::InputError(a.comp, le.line, le.column, le.message);
  std::vector<io::Log> logs;  // one log, not copied: MakeFitProblem takes a list
  logs.push_back(io::ReadLog(a.log, io::ReadOptions{}));
  io::AddDerivedChannels(logs[0]);
  io::ClassifySummary cs;
  const std::vector<std::vector<io::SampleClass>> classes = {io::ClassifySamples(logs[0], io::ClassifyOptions{}, &cs)};
  for (const std::string& w : cs.warnings) std::cerr << "deflect check: warning: " << w << "\n";
  fit::FitProblem problem = fit::MakeFitProblem(logs, classes, fit::GroupingOptions{}, cf.x_max_mm, cf.z_max_mm);
  for (const auto& v : cf.model.variables())
    if (problem.FindChannel(v) < 0)
      throw io::InputError(a.log, 0, 0, "the compensation needs channel '" + v + "', which the log lacks");

  bool verification = false;
  for (const auto& g : problem.groups) verification = verification || g.comp_mm != 0.0;
  fit::FitOptions fo;
  fo.fit_model = false;
  fo.compute_covariance = false;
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
  const fit::FitResult r = fit::Fit(problem, model, fo);
  if (!r.summary.usable) throw io::InputError(a.log, 0, 0, "registration failed: " + r.summary.message);
  std::vector<double> vert, unc;
  for (const auto& g : r.residuals)
    if (g.active) {
      vert.push_back(g.vertical_mm);
      unc.push_back(g.measured_sag_mm);
    }
  const auto stats = fit::ResidualStats(vert);
  const double rms = stats["rms_mm"].get<double>(), mx = stats["max_abs_mm"].get<double>();
  const bool rms_ok = rms <= a.max_rms_mm, abs_ok = mx <= a.max_abs_mm;
  std::printf("check %s against %s (%s)\n", a.comp.c_str(), a.log.c_str(),
              verification ? "verification run, compensation on" : "fresh log, compensation predicted");
  std::printf("  groups %d, samples %zu, stations %zu, down-weighted %d\n", r.summary.groups, problem.counts.used,
              problem.stations.size(), r.summary.downweighted_groups);
  if (!verification) {
    const auto u = fit::ResidualStats(unc);
    std::printf("  uncompensated vertical error: rms %.4f mm, max |.| %.4f mm\n", u["rms_mm"].get<double>(),
                u["max_abs_mm"].get<double>());
  }
  std::printf("  residual vertical error:      rms %.4f mm, max |.| %.4f mm, p95 |.| %.4f mm\n", rms, mx,
              stats["p95_abs_mm"].get<double>());
  if (std::isfinite(a.max_rms_mm)) std::printf("  gate rms <= %.4f mm: %s\n", a.max_rms_mm, rms_ok ? "pass" : "FAIL");
  if (std::isfinite(a.max_abs_mm)) std::printf("  gate max <= %.4f mm: %s\n", a.max_abs_mm, abs_ok ? "pass" : "FAIL");
  if (!a.json_out.empty()) {
    nlohmann::json j = {{"format", "deflect-check/1"}, {"mode", verification ? "verification" : "fresh"},
                        {"residual", stats}, {"uncompensated", fit::ResidualStats(unc)},
                        {"gates", {{"max_rms_mm", std::isfinite(a.max_rms_mm) ? nlohmann::json(a.max_rms_mm) : nlohmann::json()},
                                   {"max_abs_mm", std::isfinite(a.max_abs_mm) ? nlohmann::json(a.max_abs_mm) : nlohmann::json()},
                                   {"pass", rms_ok && abs_ok}}}};
    io::WriteFileAtomic(a.json_out, j.dump(1) + "\n");
  }
  return rms_ok && abs_ok ? deflect::kExitOk : deflect::kExitGateFailed;
}

}  // namespace

DEFLECT_COMMAND("check", "Evaluate a compensation file against a recorded log (CI gate)", [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("comp", a->comp, "Compensation file (COMP.json)")->required();
  sub.add_option("log", a->log, "Recorded log: a verification run (comp_mm) or a fresh log")->required();
  sub.add_option("--max-rms", a->max_rms_mm, "Gate: residual rms (mm)");
  sub.add_option("--max-abs", a->max_abs_mm, "Gate: residual max |.| (mm)");
  sub.add_option("--json", a->json_out, "Also write the figures as JSON");
  return std::function<int()>([a] { return Run(*a); });
});

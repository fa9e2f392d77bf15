// deflect plan [REQUEST.json] [--scenario S.json] --budget-min M --program P.json --poses P.csv
//   --sigma SIGMA.json --plot SIGMA.png [--criterion I|D] [--theta ...] [--T ...] [--dwell S] ...
// deflect plan [REQUEST.json] --evaluate PROGRAM.json [--sigma ...] [--plot ...]
// A calibration program chosen for the least predicted dz uncertainty within
// a time budget (libfit/plan/plan.hpp), or the same prediction for an
// existing program.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/json_reader.hpp"
#include "libfit/plan/plan.hpp"
#include "libfit/sim/scenario.hpp"
#include "libfit/plot/figure.hpp"

namespace {

namespace plan = libfit::plan;
namespace io = libfit::io;
using nlohmann::json;

struct Args {
  std::string request, scenario, evaluate, program, poses, sigma, plot, criterion;
  double budget_min = 0.0, budget_s = 0.0, dwell_s = 0.0, target_um = 0.0;
  std::vector<double> theta, T;
  int max_visits = 0, seed = -1, restarts = 0, replicates = 0;
  bool quiet = false;
};

// Two heatmaps of the predicted sd of dz (um): max over theta (and T, load
// case) on the (x, z) grid, and max over z on the (x, theta) grid, with the dwells.
std::vector<unsigned char> RenderSigmaPng(const plan::PlanResult& p) {
  namespace pl = libfit::plot;
  const auto& axes = p.envelope.axes;
  const std::vector<double>&zs = axes[0].second, &xs = axes[1].second, &ths = axes[2].second;
  const std::size_t nz = zs.size(), nx = xs.size(), nt = ths.size();
  std::size_t rest = 1;
  for (std::size_t k = 3; k < axes.size(); ++k) rest *= axes[k].second.size();
  auto at = [&](std::size_t iz, std::size_t ix, std::size_t it, std::size_t ir) {
    return p.prediction.sigma_mm[((iz * nx + ix) * nt + it) * rest + ir] * 1000.0;
  };
  pl::Grid xz{xs.front(), xs.back(), zs.front(), zs.back(), static_cast<int>(nx), static_cast<int>(nz), {}};
  xz.values.assign(nx * nz, 0.0);
  pl::Grid xt{xs.front(), xs.back(), ths.front(), ths.back(), static_cast<int>(nx), static_cast<int>(nt), {}};
  xt.values.assign(nx * nt, 0.0);
  for (std::size_t iz = 0; iz < nz; ++iz)
    for (std::size_t ix = 0; ix < nx; ++ix)
      for (std::size_t it = 0; it < nt; ++it)
        for (std::size_t ir = 0; ir < rest; ++ir) {
          const double v = at(iz, ix, it, ir);
          xz.values[iz * nx + ix] = std::max(xz.values[iz * nx + ix], v);
          xt.values[it * nx + ix] = std::max(xt.values[it * nx + ix], v);
        }
  pl::Figure fig(1400, 620, 1, 2);
  std::ostringstream title;
  title.precision(3);
  title << "predicted sd of dz: max " << p.prediction.max_sigma_mm * 1000.0 << " um, rms "
        << p.prediction.rms_sigma_mm * 1000.0 << " um; " << p.route.poses.size() << " dwells, "
        << std::lround(p.duration_s / 60.0) << " min";
  fig.set_title(title.str());
  std::vector<double> px, pz, pt;
  for (const plan::Pose& q : p.route.poses) {
    px.push_back(q.x_mm);
    pz.push_back(q.z_mm);
    pt.push_back(q.theta_deg > ths.back() + 1e-9 ? q.theta_deg - 360.0 : q.theta_deg);
  }
  pl::HeatmapOptions ho;
  ho.colorbar_label = "sd of dz (um)";
  ho.cmin = 0.0;
  ho.cmax = p.prediction.max_sigma_mm * 1000.0;
  pl::Style dots;
  dots.color = pl::Color{255, 255, 255};
  dots.marker = pl::Marker::kCircle;
  dots.marker_size_px = 3.0;
  dots.line_width_px = 0.0;
  pl::Axes& a = fig.axes(0, 0);
  a.heatmap(xz, ho);
  a.scatter(px, pz, "dwells", dots);
  a.set_xlabel("x (mm)");
  a.set_ylabel("z (mm)");
  a.set_title("max over theta" + std::string(rest > 1 ? ", T, load case" : ""));
  a.set_legend(pl::LegendLoc::kHidden);
  pl::Axes& b = fig.axes(0, 1);
  b.heatmap(xt, ho);
  b.scatter(px, pt, "dwells", dots);
  b.set_xlabel("x (mm)");
  b.set_ylabel("theta (deg)");
  b.set_title("max over z" + std::string(rest > 1 ? ", T, load case" : ""));
  b.set_legend(pl::LegendLoc::kHidden);
  return fig.EncodePng();
}

// Every output of one run, written together: each goes to a temporary file
// first and all are renamed at the end, so a failure leaves none behind.
void WriteOutputs(const Args& a, const plan::PlanResult& p, const plan::PlanRequest& r) {
  io::OutputSet outputs;
  for (const auto* in : {&a.request, &a.scenario, &a.evaluate})
    if (!in->empty()) outputs.AddInput(*in);
  auto open = [&](const std::string& path) -> std::ostream& { return outputs.Add(path); };
  if (!a.program.empty()) {
    json s = libfit::sim::ToJson(p.program);
    s["description"] = "deflect plan: " + std::to_string(p.route.poses.size()) + " dwells, " +
                       std::to_string(std::lround(p.duration_s)) + " s";
    open(a.program) << s.dump(1) << "\n";
  }
  if (!a.poses.empty()) plan::WritePoseList(open(a.poses), p, r);
  if (!a.sigma.empty()) {
    json j = plan::ToJson(p, r);
    j["files"] = {{"request", a.request}, {"scenario", r.scenario_source}, {"evaluated", a.evaluate},
                  {"program", a.program}, {"poses", a.poses}, {"plot", a.plot}};
    open(a.sigma) << j.dump(1) << "\n";
  }
  if (!a.plot.empty()) {
    const std::vector<unsigned char> png = RenderSigmaPng(p);
    open(a.plot).write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  }
  outputs.Commit();
}

int Run(const Args& a) {
  if (!a.evaluate.empty() && (!a.program.empty() || !a.poses.empty()))
    throw io::InputError("", 0, 0, "plan: --program and --poses are written by a plan, not with --evaluate");
  if (a.budget_min > 0.0 && a.budget_s > 0.0) throw io::InputError("", 0, 0, "plan: give --budget-min or --budget-s, not both");
  // The request, with the flags written over its keys (errors keep the request's line and column).
  io::LocatedJson doc;
  json j = json::object();
  if (!a.request.empty()) {
    doc = io::ParseJsonFile(a.request, "plan request");
    j = doc.value();
  }
  if (!j.is_object()) throw io::InputError(a.request, 1, 1, "/: must be an object");
  if (!a.scenario.empty()) j["scenario"] = std::filesystem::absolute(a.scenario).string();
  // Evaluating a program without a scenario: its own robot, stations and tracker.
  else if (!a.evaluate.empty() && !j.contains("scenario")) j["scenario"] = std::filesystem::absolute(a.evaluate).string();
  if (a.budget_min > 0.0) j["budget_s"] = a.budget_min * 60.0;
  if (a.budget_s > 0.0) j["budget_s"] = a.budget_s;
  if (a.target_um > 0.0) j["target_max_sigma_um"] = a.target_um;
  if (!a.criterion.empty()) j["criterion"] = a.criterion;
  if (a.dwell_s > 0.0) j["dwell_s"] = a.dwell_s;
  if (a.max_visits > 0) j["max_visits"] = a.max_visits;
  if (a.replicates > 0) j["replicates"] = a.replicates;
  if (a.restarts > 0) j["restarts"] = a.restarts;
  if (a.seed >= 0) j["seed"] = a.seed;
  auto set_grid = [&](const char* key, const std::vector<double>& v) {
    if (v.empty()) return;
    if (!j.contains("candidates")) j["candidates"] = json::object();
    if (!j["candidates"].is_object()) return;  // the parser names the defect
    j["candidates"].erase("theta_range_deg");
    j["candidates"][key] = v;
  };
  set_grid("theta_deg", a.theta);
  set_grid("T_mm", a.T);
  const std::string base = a.request.empty() ? std::string() : std::filesystem::path(a.request).parent_path().string();
  const plan::PlanRequest r = plan::ParsePlanRequest(j, a.request, base, a.request.empty() ? nullptr : &doc);

  plan::PlanResult p;
  if (!a.evaluate.empty()) {
    p = plan::EvaluateProgram(r, libfit::sim::ReadScenarioFile(a.evaluate));
  } else {
    if (a.program.empty() && a.poses.empty() && a.sigma.empty() && a.plot.empty())
      throw io::InputError("", 0, 0, "plan: nothing to write: give --program, --poses, --sigma and/or --plot");
    p = plan::MakePlan(r);
  }
  if (p.status != plan::PlanStatus::kOk)
    throw std::runtime_error("plan refused: " + p.message);  // not a defect of a file: exit 2 with the reason
  WriteOutputs(a, p, r);
  if (!a.quiet) std::cout << plan::Summary(p);
  return deflect::kExitOk;
}

}  // namespace

DEFLECT_COMMAND("plan", "Plan a calibration run: dwells for the least predicted dz uncertainty within a time budget",
                [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("request", a->request, "Plan request JSON (docs/formats.md); default: every default")
      ->check(CLI::ExistingFile);
  sub.add_option("--scenario", a->scenario, "Robot, stations, tracker, motion (a deflect-scenario/1 file)")
      ->check(CLI::ExistingFile);
  sub.add_option("--budget-min", a->budget_min, "Time budget in minutes (the program's run time, moves included)")
      ->check(CLI::PositiveNumber);
  sub.add_option("--budget-s", a->budget_s, "Time budget in seconds")->check(CLI::PositiveNumber);
  sub.add_option("--target-max-um", a->target_um,
                 "Plan the shortest program whose predicted max sd of dz is at most this (um); a budget caps it")
      ->check(CLI::PositiveNumber);
  sub.add_option("--criterion", a->criterion, "I (least mean var dz over the envelope, default) or D")
      ->check(CLI::IsMember({"I", "D"}));
  sub.add_option("--theta", a->theta, "Candidate directions (deg), e.g. --theta -90,0,90,180")->delimiter(',');
  sub.add_option("--T", a->T, "Candidate traverse positions (mm)")->delimiter(',');
  sub.add_option("--dwell", a->dwell_s, "Dwell per pose (s)")->check(CLI::PositiveNumber);
  sub.add_option("--replicates", a->replicates, "Times each planned dwell is measured (default 2: hold-out by pass)")
      ->check(CLI::Range(1, 10));
  sub.add_option("--max-visits", a->max_visits, "Times one candidate pose may be in the design (default 1)")
      ->check(CLI::Range(1, 1000));
  sub.add_option("--restarts", a->restarts, "Random starts of the exchange (default 3)")->check(CLI::Range(1, 1000));
  sub.add_option("--seed", a->seed, "Seed of the exchange's random starts (default 1)")->check(CLI::NonNegativeNumber);
  sub.add_option("--evaluate", a->evaluate, "Predict an existing program (scenario) instead of planning")
      ->check(CLI::ExistingFile);
  sub.add_option("--program", a->program, "Write the program as a scenario `deflect simulate` runs");
  sub.add_option("--poses", a->poses, "Write the pose list CSV a controller executes");
  sub.add_option("--sigma", a->sigma, "Write the predicted dz sigma map and the plan's figures (JSON)");
  sub.add_option("--plot", a->plot, "Write the predicted dz sigma map as PNG");
  sub.add_flag("--quiet", a->quiet, "No summary on stdout");
  return std::function<int()>([a] { return Run(*a); });
});

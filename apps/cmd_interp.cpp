// deflect interp PATH.json --method dual|single --out TRAJ.csv --report R.json
// (contract sections 3 and 5): runs the interpolator over a path file and
// writes the trajectory with its path error and a report.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command.hpp"
#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/path_error.hpp"
#include "libfit/interp/tuner.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/json_input.hpp"
#include "libfit/io/reading.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/path_file.hpp"
#include <filesystem>

#include "libfit/plot/from_interp.hpp"  // --plot (issue 8)

namespace {

using nlohmann::json;
namespace li = libfit::interp;
using libfit::io::InputError;

struct Window {
  int seg = -1, prev = -1;
  double t0 = 0.0, t1 = 0.0;
  li::PathErrorStats err;
};

int Run(const std::string& path_file, const std::string& method_name, const std::string& out_file,
        const std::string& report_file, double tune_tol_mm, const std::string& plot_file) {
  // TRAJ, report and plot, committed together; checked before the work.
  libfit::io::OutputSet outputs;
  outputs.AddInput(path_file);
  outputs.Reserve(out_file);
  if (!report_file.empty()) outputs.Reserve(report_file);
  if (!plot_file.empty()) outputs.Reserve(plot_file);
  std::string path_text;
  li::Program prog;
  {
    const libfit::io::ReadingScope reading(path_file);
    path_text = libfit::io::ReadJsonInput(path_file, "path file");
    prog = libfit::io::ReadPathFile(path_text, path_file);
  }
  const li::Method method = method_name == "single" ? li::Method::kSingle : li::Method::kDual;
  json tuned = nullptr;
  if (tune_tol_mm >= 0.0) {
    li::TuneOptions opt;
    opt.default_tol_mm = tune_tol_mm;
    li::TuneSummary ts;
    li::PlanError e;
    if (!li::TuneOverlaps(&prog, opt, &ts, &e)) libfit::io::ThrowPlanError(path_text, path_file, e);
    tuned = json::array();
    for (const auto& j : ts.junctions)
      tuned.push_back({{"segment", j.segment + 1}, {"tol_mm", j.tol_mm}, {"overlap_s", j.overlap_s},
                       {"overlap_mm", j.overlap_mm < 0 ? json(nullptr) : json(j.overlap_mm)},
                       {"deviation_mm", j.deviation_mm}});
  }
  li::Interpolator ip;
  li::PlanError err;
  if (!ip.Load(prog, method, &err)) libfit::io::ThrowPlanError(path_text, path_file, err);
  const auto geo = ip.geometry();
  const int n = static_cast<int>(geo.size());

  const li::PathIndex index(geo);  // err_mm in O(log n) a sample, not O(segments)
  std::ostream& os = outputs.Add(out_file);
  os << "t_s,q1_deg,q2_deg,q3_deg,z_mm,x_mm,y_mm,phi_deg,err_mm\n";
  li::PathErrorStats all, outside;
  std::vector<double> seg_t0(n, -1.0), seg_t1(n, -1.0);
  std::vector<Window> windows;
  auto emit = [&](const li::JointSetpoint& sp) {
    std::string e;
    if (!sp.ptp) {
      double sd = 0.0;
      const double d = index.Distance(sp.tcp.x_mm, sp.tcp.y_mm, &sd, sp.segment, sp.segment_prev);
      if (d >= 0.0) {
        e = fmt::format("{:.9g}", d);
        all.Add(sd);
        if (sp.segment_prev < 0) outside.Add(sd);
        if (sp.segment_prev >= 0 && !windows.empty()) windows.back().err.Add(sd);
      }
    }
    os << fmt::format("{:.6f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{}\n", sp.t_s, sp.q[0], sp.q[1],
                      sp.q[2], sp.z_cmd_mm, sp.tcp.x_mm, sp.tcp.y_mm, sp.tcp.phi_deg, e);
  };
  li::JointSetpoint sp = ip.StartSetpoint();
  emit(sp);
  long rows = 1;
  for (;;) {
    const li::Status st = ip.tick(&sp);
    if (st != li::Status::kWorking && st != li::Status::kFinished)
      throw InputError(path_file, 0, 0, std::string("interpolation stopped: ") + li::StatusName(st));
    for (int k : {sp.segment, sp.segment_prev}) {
      if (k < 0) continue;
      if (seg_t0[k] < 0.0) seg_t0[k] = sp.t_s - prog.sample_time_s;
      seg_t1[k] = sp.t_s;
    }
    if (sp.segment_prev >= 0) {
      if (windows.empty() || windows.back().seg != sp.segment || windows.back().prev != sp.segment_prev) {
        Window w;
        w.seg = sp.segment;
        w.prev = sp.segment_prev;
        w.t0 = sp.t_s - prog.sample_time_s;
        windows.push_back(w);
      }
      windows.back().t1 = sp.t_s;
    }
    emit(sp);
    ++rows;
    if (st == li::Status::kFinished) break;
  }
  const double cycle = sp.t_s;

  auto T = [](double t) { return std::round(t * 1e9) / 1e9; };  // sample times, no float noise
  json rep;
  rep["format"] = "deflect-interp-report/1";
  rep["path_file"] = path_file;
  rep["method"] = li::MethodName(method);
  rep["sample_time_s"] = prog.sample_time_s;
  rep["filter_order"] = prog.filter_order;
  rep["cycle_time_s"] = T(cycle);
  rep["samples"] = rows;
  auto stats = [](const li::PathErrorStats& s) {
    return json{{"samples", s.samples}, {"max_abs_mm", s.max_abs_mm}, {"pp_mm", s.PeakToPeak()},
                {"rms_mm", s.Rms()}, {"min_signed_mm", s.min_signed_mm}, {"max_signed_mm", s.max_signed_mm}};
  };
  rep["path_error"] = stats(all);
  rep["path_error_outside_overlap"] = stats(outside);
  rep["path_error"]["note"] = "xy distance of the TCP from the programmed LP/CP geometry; pp of the signed error (+ left)";
  json segs = json::array();
  for (int k = 0; k < n; ++k) {
    const auto& pl = ip.plan().segments[k];
    segs.push_back({{"index", k + 1}, {"type", li::SegmentTypeName(geo[k].type)}, {"start_s", T(seg_t0[k])},
                    {"end_s", T(seg_t1[k])}, {"overlap_s", T(pl.overlap_samples * prog.sample_time_s)},
                    {"speed_scale", pl.speed_scale}});
  }
  rep["segments"] = segs;
  json wins = json::array();
  for (const auto& w : windows)
    wins.push_back({{"segments", {w.prev + 1, w.seg + 1}}, {"start_s", T(w.t0)}, {"end_s", T(w.t1)},
                    {"max_abs_mm", w.err.max_abs_mm}, {"samples", w.err.samples}});
  rep["overlap_windows"] = wins;
  rep["peak_joint_speed_ratio"] = ip.plan().peak_speed_ratio;
  rep["max_override_pct"] = ip.plan().max_override_pct;
  if (!tuned.is_null()) rep["tuned_junctions"] = tuned;

  if (!report_file.empty()) outputs.Add(report_file) << rep.dump(2) << "\n";
  // --plot: programmed vs single vs dual and the path error (issue 8), staged with the other outputs.
  if (!plot_file.empty())
    libfit::plot::WriteInterpPlot(prog, outputs.Add(plot_file), std::filesystem::path(path_file).filename().string() +
                                                                    ": programmed vs single vs dual");
  outputs.Commit();
  return deflect::kExitOk;
}

std::function<int()> Setup(CLI::App& sub) {
  struct Opt {
    std::string path, method = "dual", out, report;
    double tune = -1.0;
    std::string plot;
  };
  auto o = std::make_shared<Opt>();
  sub.add_option("PATH.json", o->path, "Path file (contract section 5)")->required();
  sub.add_option("--method", o->method, "single (conventional, one filter) or dual (the paper's)")
      ->check(CLI::IsMember({"single", "dual"}));
  sub.add_option("--out", o->out, "Trajectory TRAJ.csv")->required();
  sub.add_option("--report", o->report, "Report R.json");
  sub.add_option("--tune", o->tune, "Tune every overlap to this corner tolerance in mm (segment corner_tol_mm wins)")
      ->check(CLI::NonNegativeNumber);
  sub.add_option("--plot", o->plot, "PNG plot: programmed vs single vs dual path and the path error over time");
  return [o]() { return Run(o->path, o->method, o->out, o->report, o->tune, o->plot); };
}

}  // namespace

DEFLECT_COMMAND("interp", "Interpolate a path file (PATH.json) into a trajectory (TRAJ.csv)", Setup);

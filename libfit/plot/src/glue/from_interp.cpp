#include "libfit/plot/from_interp.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/path_error.hpp"

namespace libfit::plot {

namespace {

std::string Summary(const interp::PathErrorStats& s) {
  char b[160];
  std::snprintf(b, sizeof b, "Emax %.3f mm, p-p %.3f mm, rms %.3f mm", s.max_abs_mm, s.PeakToPeak(), s.Rms());
  return b;
}

}  // namespace

PathPlotData MakePathPlotData(const interp::Program& program, std::string* notes) {
  PathPlotData d;
  std::string why;
  bool geometry_done = false;
  for (interp::Method m : {interp::Method::kSingle, interp::Method::kDual}) {
    interp::Interpolator ip;
    interp::PlanError err;
    const std::string name = interp::ToString(m);
    if (!ip.Load(program, m, &err)) {
      why += name + " not shown: " + err.Format() + "\n";
      continue;
    }
    const auto geo = ip.geometry();
    if (!geometry_done) {
      geometry_done = true;
      for (const auto& g : geo) {
        if (g.type == interp::SegmentType::kPtp) continue;
        const int n = g.type == interp::SegmentType::kLp ? 2 : 200;
        std::vector<double> xs, ys;
        for (int i = 0; i < n; ++i) {
          const interp::Pose p = g.At(g.length * i / (n - 1));
          xs.push_back(p.x_mm);
          ys.push_back(p.y_mm);
        }
        d.programmed_x_mm.push_back(std::move(xs));
        d.programmed_y_mm.push_back(std::move(ys));
      }
    }
    const interp::PathIndex index(geo);
    PathTrace tr;
    tr.name = name;
    interp::PathErrorStats stats;
    bool in_window = false;
    auto record = [&](const interp::JointSetpoint& sp) {
      tr.t_s.push_back(sp.t_s);
      tr.x_mm.push_back(sp.tcp.x_mm);
      tr.y_mm.push_back(sp.tcp.y_mm);
      double sd = std::nan("");
      if (!sp.ptp) {
        double s = 0.0;
        if (index.Distance(sp.tcp.x_mm, sp.tcp.y_mm, &s, sp.segment, sp.segment_prev) >= 0.0) {
          sd = s;
          stats.Add(s);
        }
      }
      tr.err_mm.push_back(sd);
      if (m == interp::Method::kDual) {
        const bool w = sp.segment_prev >= 0;
        if (w && !in_window) d.overlap_windows_s.emplace_back(sp.t_s - program.sample_time_s, sp.t_s);
        if (w) d.overlap_windows_s.back().second = sp.t_s;
        in_window = w;
      }
    };
    interp::JointSetpoint sp = ip.StartSetpoint();
    record(sp);
    for (;;) {
      const interp::Status st = ip.Tick(&sp);
      if (st != interp::Status::kWorking && st != interp::Status::kFinished) {
        why += name + " stopped early: " + interp::ToString(st) + "\n";
        break;
      }
      record(sp);
      if (st == interp::Status::kFinished) break;
    }
    tr.summary = Summary(stats);
    d.traces.push_back(std::move(tr));
  }
  if (d.traces.empty()) throw std::invalid_argument("libfit::plot: the program loads with neither method:\n" + why);
  d.error_label = "path error, + left (mm)";
  if (notes) *notes = why;
  return d;
}

std::string WriteInterpPlot(const interp::Program& program, std::ostream& out, const std::string& title) {
  std::string notes;
  PathPlotData d = MakePathPlotData(program, &notes);
  d.title = title;
  Figure fig = RenderPathPlot(d);
  if (!notes.empty()) {
    std::string line = notes.substr(0, notes.find('\n'));
    fig.axes(0, 1).note(line.size() > 70 ? line.substr(0, 67) + "..." : line);
  }
  const auto png = fig.EncodePng();
  out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
  return notes;
}

}  // namespace libfit::plot

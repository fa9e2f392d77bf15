// deflect interp PATH.json --method dual|single --out TRAJ.csv --report R.json
// (contract sections 3 and 5): runs the interpolator over a path file and
// writes the trajectory with its path error and a report.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "command.hpp"
#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/path_error.hpp"
#include "libfit/interp/tuner.hpp"
#include "libfit/io/atomic_file.hpp"
#include "libfit/io/error.hpp"
#ifdef LIBFIT_PLOT_HAS_INTERP
#include <filesystem>

#include "libfit/plot/from_interp.hpp"  // --plot (issue 8)
#endif

namespace {

using nlohmann::json;
namespace li = libfit::interp;
using libfit::io::InputError;

// Byte offset of the value at a path of keys / array indices in valid JSON
// text (nlohmann keeps no positions), std::string::npos if absent.
class JsonLocator {
 public:
  explicit JsonLocator(const std::string& text) : t_(text) {}
  std::size_t Find(const std::vector<std::string>& path) const {
    std::size_t i = 0, found = std::string::npos;
    Ws(i);
    Scan(i, path, 0, &found);
    return found;
  }

 private:
  void Ws(std::size_t& i) const {
    while (i < t_.size() && (t_[i] == ' ' || t_[i] == '\t' || t_[i] == '\n' || t_[i] == '\r')) ++i;
  }
  std::string Str(std::size_t& i) const {  // at '"'
    std::string s;
    ++i;
    while (i < t_.size() && t_[i] != '"') {
      if (t_[i] == '\\' && i + 1 < t_.size()) ++i;
      s += t_[i++];
    }
    ++i;
    return s;
  }
  // match: path[0..depth) matched so far (depth == npos: not on the path).
  void Scan(std::size_t& i, const std::vector<std::string>& path, std::size_t depth, std::size_t* found) const {
    if (i >= t_.size()) return;
    if (depth == path.size()) *found = i;
    const bool on = depth != std::string::npos && depth < path.size();
    const char c = t_[i];
    if (c == '{' || c == '[') {
      const char close = c == '{' ? '}' : ']';
      ++i;
      long index = 0;
      for (;;) {
        Ws(i);
        if (i >= t_.size() || t_[i] == close) break;
        std::string key;
        if (c == '{') {
          key = Str(i);
          Ws(i);
          ++i;  // ':'
          Ws(i);
        } else {
          key = std::to_string(index++);
        }
        const bool hit = on && key == path[depth];
        Scan(i, path, hit ? depth + 1 : std::string::npos, found);
        Ws(i);
        if (i < t_.size() && t_[i] == ',') ++i;
      }
      ++i;
    } else if (c == '"') {
      Str(i);
    } else {
      while (i < t_.size() && t_[i] != ',' && t_[i] != '}' && t_[i] != ']' && t_[i] != ' ' && t_[i] != '\n' &&
             t_[i] != '\r' && t_[i] != '\t')
        ++i;
    }
  }
  const std::string& t_;
};

void LineColumn(const std::string& text, std::size_t offset, long* line, long* col) {
  *line = 1;
  *col = 1;
  if (offset == std::string::npos) {
    *line = *col = 0;
    return;
  }
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') {
      ++*line;
      *col = 1;
    } else {
      ++*col;
    }
  }
}

using Path = std::vector<std::string>;

std::string PointerText(const Path& p) {
  std::string s;
  for (const auto& k : p) s += "/" + k;
  return s.empty() ? "/" : s;
}

class PathReader {
 public:
  PathReader(std::string file, std::string text) : file_(std::move(file)), text_(std::move(text)), loc_(text_) {}

  [[noreturn]] void Fail(const Path& at, const std::string& msg) const {
    // Point at the deepest existing prefix of the path.
    Path p = at;
    std::size_t off = std::string::npos;
    while (true) {
      off = loc_.Find(p);
      if (off != std::string::npos || p.empty()) break;
      p.pop_back();
    }
    long line = 0, col = 0;
    LineColumn(text_, off, &line, &col);
    throw InputError(file_, line, col, PointerText(at) + ": " + msg);
  }

  json Parse() const {
    try {
      return json::parse(text_);
    } catch (const json::parse_error& e) {
      long line = 0, col = 0;
      const std::size_t off = e.byte > 0 ? e.byte - 1 : 0;
      LineColumn(text_, std::min(off, text_.size()), &line, &col);
      std::string what = e.what();
      const auto pos = what.find("parse error");
      throw InputError(file_, line, col, "invalid JSON: " + (pos == std::string::npos ? what : what.substr(pos)));
    }
  }

  const json* Get(const json& obj, const Path& at, const char* key, bool required) const {
    if (!obj.is_object()) Fail(at, "expected an object");
    auto it = obj.find(key);
    if (it == obj.end()) {
      if (required) Fail(at, std::string("missing key \"") + key + "\"");
      return nullptr;
    }
    return &*it;
  }
  double Num(const json& obj, const Path& at, const char* key, std::optional<double> def) const {
    const json* v = Get(obj, at, key, !def.has_value());
    if (!v) return *def;
    Path p = at;
    p.push_back(key);
    if (!v->is_number()) Fail(p, "expected a number");
    const double d = v->get<double>();
    if (!std::isfinite(d)) Fail(p, "not a finite number");
    return d;
  }
  std::vector<double> Array(const json& obj, const Path& at, const char* key, std::size_t min_n,
                            std::size_t max_n) const {
    const json* v = Get(obj, at, key, true);
    Path p = at;
    p.push_back(key);
    if (!v->is_array() || v->size() < min_n || v->size() > max_n)
      Fail(p, fmt::format("expected an array of {}{} numbers", min_n, max_n > min_n ? fmt::format("..{}", max_n) : ""));
    std::vector<double> out;
    for (std::size_t i = 0; i < v->size(); ++i) {
      Path pi = p;
      pi.push_back(std::to_string(i));
      if (!(*v)[i].is_number()) Fail(pi, "expected a number");
      out.push_back((*v)[i].get<double>());
    }
    return out;
  }
  void Keys(const json& obj, const Path& at, std::initializer_list<const char*> allowed) const {
    for (auto it = obj.begin(); it != obj.end(); ++it) {
      const std::string& k = it.key();
      if (!k.empty() && k[0] == '_') continue;  // comments
      bool ok = false;
      for (const char* a : allowed) ok = ok || k == a;
      if (!ok) {
        Path p = at;
        p.push_back(k);
        Fail(p, "unknown key \"" + k + "\"");
      }
    }
  }

  li::Program Read() const {
    const json j = Parse();
    li::Program prog;
    if (!j.is_object()) Fail({}, "expected a JSON object");
    Keys(j, {}, {"robot", "sample_time_s", "filter_order", "start", "segments", "name", "description"});
    const json& robot = *Get(j, {}, "robot", true);
    const Path rp{"robot"};
    Keys(robot, rp, {"type", "link_mm", "elbow", "joint_max_deg_s", "joint_max", "r0_mm", "e_mm", "x_max_mm",
                     "singular_margin_deg", "z_max_mm_s"});
    std::string type = "scara";
    if (const json* t = Get(robot, rp, "type", false)) {
      if (!t->is_string()) Fail({"robot", "type"}, "expected \"scara\" or \"cylindrical\"");
      type = t->get<std::string>();
    }
    if (type == "scara") {
      prog.robot.type = li::RobotType::kScara;
      const auto l = Array(robot, rp, "link_mm", 3, 3);
      prog.robot.link_mm = {l[0], l[1], l[2]};
      const double e = Num(robot, rp, "elbow", 1.0);
      if (e != 1.0 && e != -1.0) Fail({"robot", "elbow"}, "elbow must be 1 or -1");
      prog.robot.elbow = static_cast<int>(e);
      if (robot.contains("joint_max_deg_s")) {
        const auto w = Array(robot, rp, "joint_max_deg_s", 3, 4);
        for (std::size_t i = 0; i < w.size(); ++i) prog.robot.joint_max[i] = w[i];
      }
      prog.robot.joint_max[3] = Num(robot, rp, "z_max_mm_s", prog.robot.joint_max[3]);
    } else if (type == "cylindrical") {
      prog.robot.type = li::RobotType::kCylindrical;
      prog.robot.r0_mm = Num(robot, rp, "r0_mm", 0.0);
      prog.robot.e_mm = Num(robot, rp, "e_mm", 0.0);
      prog.robot.x_max_mm = Num(robot, rp, "x_max_mm", std::nullopt);
      if (robot.contains("joint_max")) {
        const auto w = Array(robot, rp, "joint_max", 4, 4);
        for (std::size_t i = 0; i < 4; ++i) prog.robot.joint_max[i] = w[i];
      }
      prog.robot.singular_margin_deg = 5.0;
    } else {
      Fail({"robot", "type"}, "unknown robot type \"" + type + "\" (scara, cylindrical)");
    }
    prog.robot.singular_margin_deg = Num(robot, rp, "singular_margin_deg", prog.robot.singular_margin_deg);
    for (int i = 0; i < li::kJoints; ++i)
      if (prog.robot.joint_max[i] < 0.0) Fail({"robot"}, "joint maxima must be >= 0");
    prog.sample_time_s = Num(j, {}, "sample_time_s", 0.001);
    if (!(prog.sample_time_s > 0.0 && prog.sample_time_s <= 1.0)) Fail({"sample_time_s"}, "must be in (0, 1] s");
    const double order = Num(j, {}, "filter_order", 1.0);
    if (order != 1.0 && order != 2.0) Fail({"filter_order"}, "must be 1 or 2");
    prog.filter_order = static_cast<int>(order);
    const json& start = *Get(j, {}, "start", true);
    Keys(start, {"start"}, {"x_mm", "y_mm", "phi_deg", "z_mm"});
    prog.start = {Num(start, {"start"}, "x_mm", std::nullopt), Num(start, {"start"}, "y_mm", std::nullopt),
                  Num(start, {"start"}, "phi_deg", std::nullopt), Num(start, {"start"}, "z_mm", 0.0)};
    const json& segs = *Get(j, {}, "segments", true);
    if (!segs.is_array() || segs.empty()) Fail({"segments"}, "expected a non-empty array of segments");
    const auto kin = li::MakeKinematics(prog.robot);
    li::Pose pose = prog.start;
    double z = prog.start.z_mm;
    for (std::size_t i = 0; i < segs.size(); ++i) {
      const Path sp{"segments", std::to_string(i)};
      const json& s = segs[i];
      if (!s.is_object()) Fail(sp, "expected an object");
      li::SegmentSpec seg;
      const json* t = Get(s, sp, "type", true);
      const std::string ty = t->is_string() ? t->get<std::string>() : "";
      Keys(s, sp, {"type", "to", "via", "to_joints_deg", "to_joints", "speed_mm_s", "speed_pct", "acc_s", "dec_s",
                   "jerk_s", "overlap_s", "overlap_mm", "corner_tol_mm", "name"});
      if (ty == "LP" || ty == "CP") {
        seg.type = ty == "LP" ? li::SegmentType::kLp : li::SegmentType::kCp;
        const json& to = *Get(s, sp, "to", true);
        Path tp = sp;
        tp.push_back("to");
        Keys(to, tp, {"x_mm", "y_mm", "phi_deg", "z_mm"});
        seg.to = {Num(to, tp, "x_mm", std::nullopt), Num(to, tp, "y_mm", std::nullopt),
                  Num(to, tp, "phi_deg", pose.phi_deg), Num(to, tp, "z_mm", z)};
        if (seg.type == li::SegmentType::kCp) {
          const json& via = *Get(s, sp, "via", true);
          Path vp = sp;
          vp.push_back("via");
          Keys(via, vp, {"x_mm", "y_mm"});
          seg.via_x_mm = Num(via, vp, "x_mm", std::nullopt);
          seg.via_y_mm = Num(via, vp, "y_mm", std::nullopt);
        }
        seg.speed_mm_s = Num(s, sp, "speed_mm_s", std::nullopt);
        pose = seg.to;
      } else if (ty == "PTP") {
        seg.type = li::SegmentType::kPtp;
        const char* key = s.contains("to_joints") ? "to_joints" : "to_joints_deg";
        const auto q = Array(s, sp, key, 3, 4);
        seg.to_joints = {q[0], q[1], q[2], q.size() > 3 ? q[3] : z};
        seg.speed_pct = Num(s, sp, "speed_pct", 100.0);
        kin->Forward(seg.to_joints, &pose);
      } else {
        Fail({"segments", std::to_string(i), "type"}, "segment type must be \"LP\", \"CP\" or \"PTP\"");
      }
      z = pose.z_mm;
      seg.acc_s = Num(s, sp, "acc_s", 0.0);
      seg.dec_s = Num(s, sp, "dec_s", seg.acc_s);
      seg.jerk_s = Num(s, sp, "jerk_s", -1.0);
      seg.overlap_s = Num(s, sp, "overlap_s", 0.0);
      seg.overlap_mm = Num(s, sp, "overlap_mm", -1.0);
      if (s.contains("overlap_mm") && seg.overlap_mm < 0.0)
        Fail({"segments", std::to_string(i), "overlap_mm"}, "must be >= 0");
      if (s.contains("overlap_mm") && s.contains("overlap_s"))
        Fail({"segments", std::to_string(i), "overlap_mm"}, "give overlap_s or overlap_mm, not both");
      seg.corner_tol_mm = Num(s, sp, "corner_tol_mm", -1.0);
      prog.segments.push_back(seg);
    }
    return prog;
  }

  // A planning error of the library, located at the segment (and key) it names.
  [[noreturn]] void FailPlan(const li::PlanError& e) const {
    Path p;
    if (e.segment >= 0) {
      p = {"segments", std::to_string(e.segment)};
      if (!e.field.empty()) p.push_back(e.field);
    } else if (!e.field.empty()) {
      p = {e.field == "link_mm" || e.field == "elbow" || e.field == "joint_max_deg_s" ? "robot" : e.field};
      if (p[0] == "robot" && e.field != "robot") p.push_back(e.field);
    }
    const li::Program* prog = nullptr;
    (void)prog;
    Fail(p, e.Format());
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_, text_;
  JsonLocator loc_;
};

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, 0, "cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Window {
  int seg = -1, prev = -1;
  double t0 = 0.0, t1 = 0.0;
  li::PathErrorStats err;
};

int Run(const std::string& path_file, const std::string& method_name, const std::string& out_file,
        const std::string& report_file, double tune_tol_mm, const std::string& plot_file) {
  const PathReader reader(path_file, ReadFile(path_file));
  li::Program prog = reader.Read();
  const li::Method method = method_name == "single" ? li::Method::kSingle : li::Method::kDual;
  json tuned = nullptr;
  if (tune_tol_mm >= 0.0) {
    li::TuneOptions opt;
    opt.default_tol_mm = tune_tol_mm;
    li::TuneSummary ts;
    li::PlanError e;
    if (!li::TuneOverlaps(&prog, opt, &ts, &e)) reader.FailPlan(e);
    tuned = json::array();
    for (const auto& j : ts.junctions)
      tuned.push_back({{"segment", j.segment + 1}, {"tol_mm", j.tol_mm}, {"overlap_s", j.overlap_s},
                       {"overlap_mm", j.overlap_mm < 0 ? json(nullptr) : json(j.overlap_mm)},
                       {"deviation_mm", j.deviation_mm}});
  }
  li::Interpolator ip;
  li::PlanError err;
  if (!ip.Load(prog, method, &err)) reader.FailPlan(err);
  const auto geo = ip.geometry();
  const int n = static_cast<int>(geo.size());

  libfit::io::AtomicFile out(out_file);
  std::ostream& os = out.stream();
  os << "t_s,q1_deg,q2_deg,q3_deg,z_mm,x_mm,y_mm,phi_deg,err_mm\n";
  li::PathErrorStats all, outside;
  std::vector<double> seg_t0(n, -1.0), seg_t1(n, -1.0);
  std::vector<Window> windows;
  auto emit = [&](const li::JointSetpoint& sp) {
    std::string e;
    if (!sp.ptp) {
      double sd = 0.0;
      const double d = li::PathDistance(geo, sp.tcp.x_mm, sp.tcp.y_mm, &sd);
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

  std::optional<libfit::io::AtomicFile> rf;
  if (!report_file.empty()) {
    rf.emplace(report_file);
    rf->stream() << rep.dump(2) << "\n";
  }
  // --plot: programmed vs single vs dual and the path error (issue 8), staged with the other outputs.
#ifdef LIBFIT_PLOT_HAS_INTERP
  std::optional<libfit::io::AtomicFile> pf;
  if (!plot_file.empty()) {
    pf.emplace(plot_file);
    libfit::plot::WriteInterpPlot(prog, pf->stream(), std::filesystem::path(path_file).filename().string() +
                                                          ": programmed vs single vs dual");
  }
#else
  if (!plot_file.empty()) throw InputError(plot_file, 0, 0, "--plot needs the plot module, not in this build");
#endif
  out.Commit();
  if (rf) rf->Commit();
#ifdef LIBFIT_PLOT_HAS_INTERP
  if (pf) pf->Commit();
#endif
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

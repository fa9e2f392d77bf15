// Path-file reader (docs/formats.md), shared by the CLI and the fuzzer
// (tests/fuzz).
#include "libfit/io/path_file.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "libfit/interp/kinematics.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/json_input.hpp"

namespace libfit::io {
namespace {

using nlohmann::json;
namespace li = libfit::interp;

using Path = JsonPath;

std::string PointerText(const Path& p) {
  std::string s;
  for (const auto& k : p) s += "/" + k;
  return s.empty() ? "/" : s;
}

class PathReader {
 public:
  PathReader(std::string file, std::string text) : file_(std::move(file)), doc_(ParseJsonLocated(std::move(text), file_)) {}

  [[noreturn]] void Fail(const Path& at, const std::string& msg) const {
    // Point at the deepest existing prefix of the path.
    long line = 0, col = 0;
    doc_.LineColumn(at, &line, &col);
    throw InputError(file_, line, col, PointerText(at) + ": " + msg);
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
    if (!obj.is_object()) Fail(at, "expected an object");  // it.key() below throws on arrays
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
    const json& j = doc_.value();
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

  // A planning error of the library, located at the segment (and key) it
  // names, as the file spells it: the library names one key of each pair of
  // alternatives (to_joints_deg for to_joints, overlap_s for overlap_mm, the
  // LP/CP speed for a PTP speed_pct, ...); a key the file leaves out is named
  // as defaulted, at its object.
  [[noreturn]] void FailPlan(const li::PlanError& e) const {
    Path p;
    if (e.segment >= 0) {
      p = {"segments", std::to_string(e.segment)};
      if (!e.field.empty()) p.push_back(e.field);
    } else if (!e.field.empty()) {
      const bool robot_key = e.field == "link_mm" || e.field == "elbow" || e.field == "joint_max_deg_s" ||
                             e.field == "joint_max" || e.field == "singular_margin_deg";
      p = {robot_key ? "robot" : e.field};
      if (robot_key) p.push_back(e.field);
    }
    std::string note;
    if (p.size() >= 2 && !doc_.Contains(p)) {
      static const std::pair<const char*, const char*> kSpelled[] = {
          {"to_joints_deg", "to_joints"}, {"to_joints", "to_joints_deg"}, {"overlap_s", "overlap_mm"},
          {"overlap_mm", "overlap_s"},    {"speed_mm_s", "speed_pct"},     {"to", "to_joints_deg"},
          {"to", "to_joints"},            {"joint_max_deg_s", "joint_max"}, {"joint_max", "joint_max_deg_s"},
          {"dec_s", "acc_s"}};
      bool found = false;
      for (const auto& [named, spelled] : kSpelled) {
        if (p.back() != named) continue;
        Path q = p;
        q.back() = spelled;
        if (doc_.Contains(q)) {
          p = q;
          found = true;
          break;
        }
      }
      if (!found) {
        note = " (\"" + p.back() + "\" is not given: its default applies)";
        p.pop_back();
      }
    }
    Fail(p, e.Format() + note);
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
  LocatedJson doc_;
};

}  // namespace

interp::Program ReadPathFile(std::string_view text, const std::string& name) {
  const PathReader reader(name, std::string(text));
  return reader.Read();
}

void ThrowPlanError(std::string_view text, const std::string& name, const interp::PlanError& error) {
  const PathReader reader(name, std::string(text));
  reader.FailPlan(error);
}

}  // namespace libfit::io

// deflect interp PATH.json --method dual|single --out TRAJ.csv --report R.json
// (docs/cli.md, docs/formats.md): runs the interpolator over a path file and
// writes the trajectory with its path error and a report.
// --comp COMP.json runs the runtime compensator in the loop (loop_compensator.hpp;
// TRAJ.csv adds dz_mm,z_cmd_mm); --events EVENTS.json drives pause, resume and
// override at given times and reports the path error with and without them.
#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command.hpp"
#include "loop_compensator.hpp"
#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/path_error.hpp"
#include "libfit/interp/tuner.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/json_input.hpp"
#include "libfit/io/reading.hpp"
#include "libfit/io/output_set.hpp"
#include "libfit/io/path_file.hpp"
#include "libfit/plot/from_interp.hpp"  // --plot
#include "libfit/runtime/compensator.hpp"

namespace {

using nlohmann::json;
namespace li = libfit::interp;
namespace rt = libfit::runtime;
using libfit::io::InputError;

struct Window {
  int seg = -1, prev = -1;
  double t0 = 0.0, t1 = 0.0;
  li::PathErrorStats err;
};

// One scheduled event of EVENTS.json (docs/formats.md#events-file-eventsjson).
struct Event {
  double t_s = 0.0;
  enum Type { kPause, kResume, kOverride } type = kPause;
  double override_pct = 100.0;
};

struct Options {
  std::string path, method = "dual", out, report;
  double tune = -1.0;
  std::string plot;
  std::string comp, events;
  bool eq9 = false, refuse = false;
  double max_dz_mm = rt::CompensatorOptions{}.max_abs_dz_mm;
  double max_step_dz_mm = std::numeric_limits<double>::infinity();
  std::vector<std::string> channels;  // NAME=VALUE
  double radial_offset_mm = std::numeric_limits<double>::quiet_NaN();  // NaN: not given (0)
};

// EVENTS.json: {"events": [{"t_s": f, "type": "pause"|"resume"|"override", "override_pct": f}, ...]}
// or the bare array. Strict (unknown keys, types, order); located errors.
std::vector<Event> ReadEvents(const std::string& file, double max_override_pct) {
  const libfit::io::LocatedJson doc = libfit::io::ParseJsonLocated(libfit::io::ReadJsonInput(file, "events file"), file);
  const json& j = doc.value();
  auto fail = [&](const libfit::io::JsonPath& at, const std::string& msg) {
    long line = 0, col = 0;
    doc.LineColumn(at, &line, &col);
    std::string ptr;
    for (const auto& k : at) ptr += "/" + k;
    throw InputError(file, line, col, (ptr.empty() ? "/" : ptr) + ": " + msg);
  };
  libfit::io::JsonPath base;
  const json* list = &j;
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key() != "events" && it.key() != "description" && (it.key().empty() || it.key()[0] != '_'))
        fail({it.key()}, "unknown key \"" + it.key() + "\"");
    if (!j.contains("events")) fail({}, "missing key \"events\"");
    list = &j["events"];
    base = {"events"};
  }
  if (!list->is_array()) fail(base, "expected an array of events");
  std::vector<Event> ev;
  for (std::size_t i = 0; i < list->size(); ++i) {
    libfit::io::JsonPath at = base;
    at.push_back(std::to_string(i));
    const json& e = (*list)[i];
    if (!e.is_object()) fail(at, "expected an object {\"t_s\", \"type\"[, \"override_pct\"]}");
    for (auto it = e.begin(); it != e.end(); ++it) {
      const std::string& k = it.key();
      if (k != "t_s" && k != "type" && k != "override_pct" && k != "name" && (k.empty() || k[0] != '_')) {
        auto a = at;
        a.push_back(k);
        fail(a, "unknown key \"" + k + "\" (t_s, type, override_pct)");
      }
    }
    auto key = [&](const char* k) {
      auto a = at;
      a.push_back(k);
      return a;
    };
    if (!e.contains("t_s")) fail(at, "missing key \"t_s\"");
    if (!e["t_s"].is_number()) fail(key("t_s"), "expected a number (s)");
    Event x;
    x.t_s = e["t_s"].get<double>();
    if (!(std::isfinite(x.t_s) && x.t_s >= 0.0)) fail(key("t_s"), "must be a finite time >= 0 s");
    if (!ev.empty() && x.t_s < ev.back().t_s)
      fail(key("t_s"), fmt::format("events must be in time order ({} s after {} s)", x.t_s, ev.back().t_s));
    if (!e.contains("type")) fail(at, "missing key \"type\"");
    const std::string ty = e["type"].is_string() ? e["type"].get<std::string>() : "";
    if (ty == "pause") {
      x.type = Event::kPause;
    } else if (ty == "resume") {
      x.type = Event::kResume;
    } else if (ty == "override") {
      x.type = Event::kOverride;
    } else {
      fail(key("type"), "type must be \"pause\", \"resume\" or \"override\"");
    }
    if (x.type == Event::kOverride) {
      if (!e.contains("override_pct")) fail(at, "an override event needs \"override_pct\"");
      if (!e["override_pct"].is_number()) fail(key("override_pct"), "expected a number (%)");
      x.override_pct = e["override_pct"].get<double>();
      if (!(std::isfinite(x.override_pct) && x.override_pct >= 0.0 && x.override_pct <= max_override_pct))
        fail(key("override_pct"), fmt::format("must be in [0, {}] %", max_override_pct));
    } else if (e.contains("override_pct")) {
      fail(key("override_pct"), "only an override event has override_pct");
    }
    ev.push_back(x);
  }
  // The motion must be able to end: running, at an override > 0, after the last event.
  bool paused = false;
  double ovr = 100.0;
  std::size_t last_stop = 0;
  for (std::size_t i = 0; i < ev.size(); ++i) {
    if (ev[i].type == Event::kPause) paused = true;
    if (ev[i].type == Event::kResume) paused = false;
    if (ev[i].type == Event::kOverride) ovr = ev[i].override_pct;
    if ((ev[i].type == Event::kPause && paused) || (ev[i].type == Event::kOverride && ovr == 0.0)) last_stop = i;
  }
  if (paused || ovr == 0.0) {
    auto a = base;
    a.push_back(std::to_string(last_stop));
    fail(a, paused ? "pause without a later resume: the motion would never end"
                   : "override 0 % without a later override > 0: the motion would never end");
  }
  return ev;
}

double ParseChannelValue(const std::string& arg, std::string* name) {
  const auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 >= arg.size())
    throw InputError("", 0, 0, "--channel " + arg + ": expected NAME=VALUE (e.g. payload_kg=25)");
  *name = arg.substr(0, eq);
  const std::string v = arg.substr(eq + 1);
  char* end = nullptr;
  errno = 0;
  const double d = std::strtod(v.c_str(), &end);
  if (end != v.c_str() + v.size() || errno == ERANGE || !std::isfinite(d))
    throw InputError("", 0, 0, "--channel " + arg + ": \"" + v + "\" is not a finite number");
  return d;
}

// Compensation statistics of one run (status/flag counts, dz, its rate).
struct CompStats {
  long samples = 0;
  std::map<std::string, long> status;
  long clamped = 0, capped = 0, rate_limited = 0;
  double max_abs_dz = 0.0, max_step = 0.0;
  double prev_dz = 0.0;
  bool has_prev = false;
  void Add(const rt::InverseResult& r, double applied_dz) {
    ++samples;
    ++status[rt::ToString(r.status)];
    if (r.flags & rt::kFlagClamped) ++clamped;
    if (r.flags & rt::kFlagDzCapped) ++capped;
    if (r.flags & rt::kFlagRateLimited) ++rate_limited;
    max_abs_dz = std::max(max_abs_dz, std::fabs(applied_dz));
    if (has_prev) max_step = std::max(max_step, std::fabs(applied_dz - prev_dz));
    prev_dz = applied_dz;
    has_prev = true;
  }
};

struct RunResult {
  li::PathErrorStats all, outside;
  double cycle_s = 0.0;
  long rows = 0;
  long events_applied = 0;
  double paused_s = 0.0;  // time with the pause in effect
};

int Run(const Options& o) {
  // TRAJ, report and plot, committed together; checked before the work.
  libfit::io::OutputSet outputs;
  outputs.AddInput(o.path);
  if (!o.comp.empty()) outputs.AddInput(o.comp);
  if (!o.events.empty()) outputs.AddInput(o.events);
  outputs.Reserve(o.out);
  if (!o.report.empty()) outputs.Reserve(o.report);
  if (!o.plot.empty()) outputs.Reserve(o.plot);
  std::string path_text;
  li::Program prog;
  {
    const libfit::io::ReadingScope reading(o.path);
    path_text = libfit::io::ReadJsonInput(o.path, "path file");
    prog = libfit::io::ReadPathFile(path_text, o.path);
  }
  const bool offset_given = !std::isnan(o.radial_offset_mm);
  if (offset_given) {
    if (prog.robot.type != li::RobotType::kScara)
      throw InputError(o.path, 0, 0,
                       "--radial-offset-mm applies to the scara robot only (a cylindrical robot's x is its joint)");
    if (!std::isfinite(o.radial_offset_mm)) throw InputError(o.path, 0, 0, "--radial-offset-mm must be finite");
    prog.robot.radial_offset_mm = o.radial_offset_mm;
  }
  const li::Method method = o.method == "single" ? li::Method::kSingle : li::Method::kDual;

  // --comp: the runtime compensator, loaded and bound like a controller does.
  rt::Compensator comp;
  rt::CompensatorOptions copt;
  std::unique_ptr<deflect::LoopCompensator> loop;
  json channels_used = json::object();
  if (!o.comp.empty()) {
    copt.envelope_policy = o.refuse ? rt::EnvelopePolicy::kRefuse : rt::EnvelopePolicy::kClamp;
    copt.max_abs_dz_mm = o.max_dz_mm;
    copt.max_step_dz_mm = o.max_step_dz_mm;
    copt.eq9 = o.eq9;
    std::string why;
    if (!copt.IsValid(&why)) throw InputError("", 0, 0, "invalid option: " + why);
    rt::LoadError le;
    {
      const libfit::io::ReadingScope reading(o.comp);
      if (comp.LoadPath(o.comp, copt, &le) != rt::LoadStatus::kOk)
        throw InputError(o.comp, le.line, le.column, le.message);
    }
    loop = std::make_unique<deflect::LoopCompensator>(&comp);
    std::vector<bool> given(static_cast<std::size_t>(comp.num_channels()), false);
    for (const auto& arg : o.channels) {
      std::string name;
      const double v = ParseChannelValue(arg, &name);
      const int k = comp.FindChannel(name);
      if (k < 0) {
        std::string need;
        for (const auto& n : comp.channel_names()) need += (need.empty() ? "" : ", ") + n;
        throw InputError(o.comp, 0, 0, "--channel " + name + ": the compensation model does not use it (it needs: " +
                                           (need.empty() ? std::string("none") : need) + ")");
      }
      loop->SetChannel(k, v);
      given[static_cast<std::size_t>(k)] = true;
      channels_used[name] = v;
    }
    for (int k = 0; k < comp.num_channels(); ++k)
      if (!given[static_cast<std::size_t>(k)])
        throw InputError(o.comp, 0, 0, "the compensation model needs channel \"" + comp.channel_names()[k] +
                                           "\": give --channel " + comp.channel_names()[k] + "=VALUE");
  }

  json tuned = nullptr;
  if (o.tune >= 0.0) {
    li::TuneOptions opt;
    opt.default_tol_mm = o.tune;
    li::TuneSummary ts;
    li::PlanError e;
    if (!li::TuneOverlaps(&prog, opt, &ts, &e)) libfit::io::ThrowPlanError(path_text, o.path, e);
    tuned = json::array();
    for (const auto& j : ts.junctions)
      tuned.push_back({{"segment", j.segment + 1}, {"tol_mm", j.tol_mm}, {"overlap_s", j.overlap_s},
                       {"overlap_mm", j.overlap_mm < 0 ? json(nullptr) : json(j.overlap_mm)},
                       {"deviation_mm", j.deviation_mm}});
  }
  li::Interpolator ip;
  if (loop) ip.SetCompensator(loop.get());
  li::PlanError err;
  if (!ip.Load(prog, method, &err)) libfit::io::ThrowPlanError(path_text, o.path, err);
  std::vector<Event> events;
  if (!o.events.empty()) {
    const libfit::io::ReadingScope reading(o.events);
    events = ReadEvents(o.events, ip.plan().max_override_pct);
  }
  const auto geo = ip.geometry();
  const int n = static_cast<int>(geo.size());
  const double ts = prog.sample_time_s;
  const li::PathIndex index(geo);  // err_mm in O(log n) a sample, not O(segments)

  // Bound on the ticks of a run: the nominal plan stretched by the slowest
  // override in effect, plus the events' times and a margin for the filters.
  double min_ovr = 100.0;
  for (const auto& e : events)
    if (e.type == Event::kOverride && e.override_pct > 0.0) min_ovr = std::min(min_ovr, e.override_pct);
  const double last_event_s = events.empty() ? 0.0 : events.back().t_s;
  const long max_ticks = static_cast<long>(std::min(
      1e12, 2.0 * (static_cast<double>(ip.plan().total_steps) * (100.0 / min_ovr) + last_event_s / ts) + 1e5));

  std::vector<double> seg_t0(n, -1.0), seg_t1(n, -1.0);
  std::vector<Window> windows;
  CompStats cstats;
  // One run from the start pose. write: this run's rows go to TRAJ.csv and its
  // segment timing, overlap windows and compensation statistics to the report.
  auto run = [&](const std::vector<Event>& ev, std::ostream* os) {
    RunResult res;
    ip.Restart();
    ip.SetOverride(100.0);
    ip.Resume();
    if (loop) comp.Reset();  // each run from the start pose: Restart and an earlier run moved the rate limiter
    auto emit = [&](const li::JointSetpoint& sp) {
      std::string e;
      if (!sp.ptp) {
        double sd = 0.0;
        const double d = index.Distance(sp.tcp.x_mm, sp.tcp.y_mm, &sd, sp.segment, sp.segment_prev);
        if (d >= 0.0) {
          e = fmt::format("{:.9g}", d);
          res.all.Add(sd);
          if (sp.segment_prev < 0) res.outside.Add(sd);
          if (os && sp.segment_prev >= 0 && !windows.empty()) windows.back().err.Add(sd);
        }
      }
      if (!os) return;
      *os << fmt::format("{:.6f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{:.9f},{}", sp.t_s, sp.q[0], sp.q[1],
                         sp.q[2], sp.q[3], sp.tcp.x_mm, sp.tcp.y_mm, sp.tcp.phi_deg, e);
      if (loop) {
        // Shortest round-trip form: z_cmd_mm - dz_mm reproduces z_r to the last bit.
        const double dz = loop->applied_dz_mm();
        *os << fmt::format(",{},{}", dz, sp.z_cmd_mm);
        cstats.Add(loop->last(), dz);
      }
      *os << '\n';
    };
    li::JointSetpoint sp = ip.StartSetpoint();
    emit(sp);
    res.rows = 1;
    std::size_t next_event = 0;
    double t_now = 0.0;
    for (long tick = 0;; ++tick) {
      if (tick > max_ticks) throw InputError(o.path, 0, 0, "interpolation did not finish");
      // Events at t_s <= now take effect from the next sample on.
      while (next_event < ev.size() && ev[next_event].t_s <= t_now + 1e-9 * ts) {
        const Event& e = ev[next_event++];
        if (e.type == Event::kPause) ip.Pause();
        if (e.type == Event::kResume) ip.Resume();
        if (e.type == Event::kOverride) ip.SetOverride(e.override_pct);
        ++res.events_applied;
      }
      if (ip.paused()) res.paused_s += ts;
      const li::Status st = ip.Tick(&sp);
      if (st != li::Status::kWorking && st != li::Status::kFinished && st != li::Status::kCompensationFailed)
        throw InputError(o.path, 0, 0, std::string("interpolation stopped: ") + li::ToString(st));
      t_now = sp.t_s;
      if (os) {
        for (int k : {sp.segment, sp.segment_prev}) {
          if (k < 0) continue;
          if (seg_t0[k] < 0.0) seg_t0[k] = sp.t_s - ts;
          seg_t1[k] = sp.t_s;
        }
        if (sp.segment_prev >= 0) {
          if (windows.empty() || windows.back().seg != sp.segment || windows.back().prev != sp.segment_prev) {
            Window w;
            w.seg = sp.segment;
            w.prev = sp.segment_prev;
            w.t0 = sp.t_s - ts;
            windows.push_back(w);
          }
          windows.back().t1 = sp.t_s;
        }
      }
      emit(sp);
      ++res.rows;
      // kCompensationFailed is a valid setpoint (z uncompensated); finished once every slot is.
      if (st == li::Status::kFinished || ip.finished()) break;
    }
    res.cycle_s = sp.t_s;
    return res;
  };

  std::ostream& os = outputs.Add(o.out);
  os << "t_s,q1_deg,q2_deg,q3_deg,z_mm,x_mm,y_mm,phi_deg,err_mm";
  if (loop) os << ",dz_mm,z_cmd_mm";
  os << "\n";
  RunResult plain;
  if (!events.empty()) plain = run({}, nullptr);  // the reference: the same plan without the events
  const RunResult res = run(events, &os);
  const double cycle = res.cycle_s;

  auto T = [](double t) { return std::round(t * 1e9) / 1e9; };  // sample times, no float noise
  json rep;
  rep["format"] = "deflect-interp-report/1";
  rep["path_file"] = o.path;
  rep["method"] = li::ToString(method);
  rep["sample_time_s"] = prog.sample_time_s;
  rep["filter_order"] = prog.filter_order;
  rep["cycle_time_s"] = T(cycle);
  rep["samples"] = res.rows;
  auto stats = [](const li::PathErrorStats& s) {
    return json{{"samples", s.samples}, {"max_abs_mm", s.max_abs_mm}, {"pp_mm", s.PeakToPeak()},
                {"rms_mm", s.Rms()}, {"min_signed_mm", s.min_signed_mm}, {"max_signed_mm", s.max_signed_mm}};
  };
  rep["path_error"] = stats(res.all);
  rep["path_error_outside_overlap"] = stats(res.outside);
  rep["path_error"]["note"] = "xy distance of the TCP from the programmed LP/CP geometry; pp of the signed error (+ left)";
  json segs = json::array();
  for (int k = 0; k < n; ++k) {
    const auto& pl = ip.plan().segments[k];
    segs.push_back({{"index", k + 1}, {"type", li::ToString(geo[k].type)}, {"start_s", T(seg_t0[k])},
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
  if (loop) {
    const bool scara = prog.robot.type == li::RobotType::kScara;
    json st = json::object();
    for (rt::Status s : {rt::Status::kOk, rt::Status::kLimited, rt::Status::kRefused, rt::Status::kNonFinite,
                         rt::Status::kNotInvertible, rt::Status::kNotLoaded}) {
      const std::string key = rt::ToString(s);
      st[key] = cstats.status.count(key) ? cstats.status.at(key) : 0;
    }
    rep["compensation"] = {
        {"file", o.comp},
        {"options",
         {{"eq9", copt.eq9},
          {"inverse", copt.eq9 ? "eq9: z' = z_r + dz(z_r)" : "exact: z' - dz(z') = z_r"},
          {"envelope_policy", copt.envelope_policy == rt::EnvelopePolicy::kRefuse ? "refuse" : "clamp"},
          {"max_abs_dz_mm", copt.max_abs_dz_mm},
          {"max_step_dz_mm", std::isfinite(copt.max_step_dz_mm) ? json(copt.max_step_dz_mm) : json(nullptr)}}},
        {"model_inputs",
         scara ? json{{"robot", "scara"},
                      {"z_mm", "z_r, the programmed z (TRAJ z_mm)"},
                      {"theta_deg", "atan2(y_mm, x_mm) of the TCP, deg"},
                      {"x_mm", "hypot(x_mm, y_mm) of the TCP - radial_offset_mm"},
                      {"radial_offset_mm", prog.robot.radial_offset_mm}}
               : json{{"robot", "cylindrical"},
                      {"z_mm", "z_r, the programmed z (TRAJ z_mm)"},
                      {"theta_deg", "joint theta (TRAJ q1_deg)"},
                      {"x_mm", "joint x (TRAJ q2_deg column holds x_mm)"}}},
        {"channels", channels_used},
        {"samples", cstats.samples},
        {"status", st},
        {"flags", {{"clamped", cstats.clamped}, {"capped", cstats.capped}, {"rate_limited", cstats.rate_limited}}},
        {"max_abs_dz_mm", cstats.max_abs_dz},
        {"max_abs_ddz_dt_mm_s", cstats.max_step / ts},
        {"max_step_per_tick_mm", cstats.max_step}};
  }
  if (!o.events.empty()) {
    rep["events"] = {{"file", o.events},
                     {"events", static_cast<long>(events.size())},
                     {"applied", res.events_applied},
                     {"paused_s", T(res.paused_s)},
                     {"cycle_time_without_s", T(plain.cycle_s)},
                     {"cycle_time_with_s", T(res.cycle_s)},
                     {"path_error_without", stats(plain.all)},
                     {"path_error_with", stats(res.all)},
                     {"path_error_outside_overlap_without", stats(plain.outside)},
                     {"path_error_outside_overlap_with", stats(res.outside)}};
  }

  if (!o.report.empty()) outputs.Add(o.report) << rep.dump(2) << "\n";
  // --plot: programmed vs single vs dual and the path error, staged with the other outputs.
  if (!o.plot.empty())
    libfit::plot::WriteInterpPlot(prog, outputs.Add(o.plot), std::filesystem::path(o.path).filename().string() +
                                                                 ": programmed vs single vs dual");
  outputs.Commit();
  return deflect::kExitOk;
}

std::function<int()> Setup(CLI::App& sub) {
  auto o = std::make_shared<Options>();
  sub.add_option("PATH.json", o->path, "Path file (docs/formats.md)")->required();
  sub.add_option("--method", o->method, "single (conventional, one filter) or dual (the paper's)")
      ->check(CLI::IsMember({"single", "dual"}));
  sub.add_option("--out", o->out, "Trajectory TRAJ.csv")->required();
  sub.add_option("--report", o->report, "Report R.json");
  sub.add_option("--tune", o->tune, "Tune every overlap to this corner tolerance in mm (segment corner_tol_mm wins)")
      ->check(CLI::NonNegativeNumber);
  sub.add_option("--plot", o->plot, "PNG plot: programmed vs single vs dual path and the path error over time");
  auto* comp = sub.add_option("--comp", o->comp,
                              "Compensation file COMP.json: the runtime compensator in the loop; TRAJ.csv adds "
                              "dz_mm,z_cmd_mm");
  sub.add_flag("--eq9", o->eq9, "With --comp: paper Eq. 9, z' = z_r + dz(z_r) (default: exact, z' - dz(z') = z_r)")
      ->needs(comp);
  sub.add_flag("--refuse", o->refuse, "With --comp: a pose outside the envelope is refused (default: clamp)")
      ->needs(comp);
  sub.add_option("--max-dz-mm", o->max_dz_mm, "With --comp: safety cap on |dz| in mm (default 50)")->needs(comp);
  sub.add_option("--max-step-dz-mm", o->max_step_dz_mm, "With --comp: rate limit on dz per tick in mm (default off)")
      ->needs(comp);
  sub.add_option("--channel", o->channels, "With --comp: NAME=VALUE of a model channel, e.g. payload_kg=25 (repeat)")
      ->needs(comp)
      ->allow_extra_args(false);
  sub.add_option("--radial-offset-mm", o->radial_offset_mm,
                 "SCARA: model x = TCP radius - this, in mm (default 0)");
  sub.add_option("--events", o->events, "EVENTS.json: pause, resume and override at given times");
  return [o]() { return Run(*o); };
}

}  // namespace

DEFLECT_COMMAND("interp", "Interpolate a path file (PATH.json) into a trajectory (TRAJ.csv)", Setup);

#include "libfit/sim/scenario.hpp"

#include <cmath>
#include <numbers>

#include "libfit/io/error.hpp"
#include "libfit/io/json_input.hpp"
#include "libfit/io/reading.hpp"
#include "libfit/io/json_reader.hpp"
#include "libfit/model/basis.hpp"

namespace libfit::sim {

using nlohmann::json;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using Obj = io::JsonObjectReader;

constexpr double kBig = 1e9;

void ParseAxis(Obj& o, const std::string& k, AxisLimits* a) {
  o.Sub(k, [&](Obj& s) {
    s.Num("v_max", &a->v_max, 1e-6, kBig);
    s.Num("a_max", &a->a_max, 1e-6, kBig);
  });
}

void ParseTerms(Obj& o, std::vector<SineTerm>* terms) {
  if (o.Get("terms") != nullptr) terms->clear();
  o.Array(
      "terms",
      [&](Obj& t, std::size_t) {
        SineTerm s;
        t.Num("amplitude_mm", &s.amplitude_mm, -1e3, 1e3);
        t.Num("period_mm", &s.period_mm, 1.0, kBig);
        t.Num("phase_deg", &s.phase_deg, -1e4, 1e4);
        terms->push_back(s);
      },
      0);
}

json TermsJson(const std::vector<SineTerm>& t) {
  json a = json::array();
  for (const auto& s : t) a.push_back({{"amplitude_mm", s.amplitude_mm}, {"period_mm", s.period_mm}, {"phase_deg", s.phase_deg}});
  return a;
}

}  // namespace

std::array<std::array<double, 3>, 3> Station::Rotation() const {
  const double cy = std::cos(yaw_deg * kDeg), sy = std::sin(yaw_deg * kDeg);
  const double cp = std::cos(pitch_deg * kDeg), sp = std::sin(pitch_deg * kDeg);
  const double cr = std::cos(roll_deg * kDeg), sr = std::sin(roll_deg * kDeg);
  const double Rz[3][3] = {{cy, -sy, 0}, {sy, cy, 0}, {0, 0, 1}};
  const double Ry[3][3] = {{cp, 0, sp}, {0, 1, 0}, {-sp, 0, cp}};
  const double Rx[3][3] = {{1, 0, 0}, {0, cr, -sr}, {0, sr, cr}};
  double A[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) A[i][j] += Ry[i][k] * Rz[k][j];
  std::array<std::array<double, 3>, 3> R{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) R[i][j] += Rx[i][k] * A[k][j];
  return R;
}

bool Station::Sees(double theta_deg) const {
  return std::abs(model::WrapDeg(theta_deg - sector_center_deg)) <= sector_half_width_deg;
}

std::vector<Station> DefaultStations() {
  Station a;  // in front (+X), sees theta -90, 0, 90
  a.position_mm = {9000.0, -1200.0, 1400.0};
  a.yaw_deg = 172.0;
  a.pitch_deg = 0.35;
  a.roll_deg = -0.25;
  a.sector_center_deg = 0.0;
  a.sector_half_width_deg = 100.0;
  Station b;  // behind (-X), sees theta 90, 180, 270
  b.position_mm = {-5500.0, 1500.0, 900.0};
  b.yaw_deg = -8.0;
  b.pitch_deg = -0.2;
  b.roll_deg = 0.4;
  b.sector_center_deg = 180.0;
  b.sector_half_width_deg = 100.0;
  return {a, b};
}

std::vector<double> Program::VisitedT() const {
  std::vector<double> out;
  auto add = [&](double t) {
    for (double v : out)
      if (v == t) return;
    out.push_back(t);
  };
  if (poses.empty()) {
    for (double t : T_mm) add(t);
  } else {
    for (const Stop& q : poses) add(q.T_mm);
  }
  return out;
}

std::vector<Pass> Program::VisitedPasses() const {
  if (poses.empty()) return passes;
  std::vector<Pass> out;
  for (const Stop& q : poses) {
    bool seen = false;
    for (const Pass& p : out) seen = seen || (p.payload_kg == q.payload_kg && p.arm_id == q.arm_id);
    if (!seen) out.push_back({q.payload_kg, q.arm_id});
  }
  return out;
}

bool Scenario::WritesPayload() const {
  if (effects.payload.enabled) return true;
  for (const auto& c : write_channels)
    if (c == "payload_kg") return true;
  for (const Pass& p : program.VisitedPasses())
    if (p.payload_kg != 0.0) return true;
  return false;
}
bool Scenario::WritesArm() const {
  if (effects.arm.enabled) return true;
  for (const auto& c : write_channels)
    if (c == "arm_id") return true;
  for (const Pass& p : program.VisitedPasses())
    if (p.arm_id != 0) return true;
  return false;
}
bool Scenario::WritesTemperature() const {
  if (effects.drift.enabled) return true;
  for (const auto& c : write_channels)
    if (c == "temp_C") return true;
  return false;
}

namespace {

Scenario ParseScenario(const json& j, const std::string& file, const io::LocatedJson* loc) {
  Scenario s;
  s.stations = DefaultStations();
  Obj root(j, "", file, loc);
  std::string format = "deflect-scenario/1";
  root.Str("format", &format);
  if (format != "deflect-scenario/1") root.Fail("/format", "expected \"deflect-scenario/1\", got \"" + format + "\"");
  std::string description;
  root.Str("description", &description);  // free text, echoed nowhere

  root.Sub("robot", [&](Obj& o) {
    Robot& r = s.robot;
    o.Str("id", &r.id);
    o.Num("x_max_mm", &r.x_max_mm, 1.0, 1e5);
    o.Num("z_max_mm", &r.z_max_mm, 1.0, 1e5);
    o.Num("T_max_mm", &r.T_max_mm, 0.0, 1e6);
    o.Num("theta_min_deg", &r.theta_min_deg, -720.0, 720.0);
    o.Num("theta_max_deg", &r.theta_max_deg, -720.0, 720.0);
    o.Num("r0_mm", &r.r0_mm, -1e5, 1e5);
    o.Num("e_mm", &r.e_mm, -1e5, 1e5);
    if (const json* d = o.Get("deltas_mm")) {
      const std::string p = o.Key("deltas_mm");
      if (!d->is_array() || d->size() != 3) o.Fail(p, "must be 3 rows (z = 0, z_m/2, z_m) of 4 values (theta = -90, 0, 90, 180)");
      for (int i = 0; i < 3; ++i) {
        const json& row = (*d)[i];
        if (!row.is_array() || row.size() != 4) o.Fail(p + "/" + std::to_string(i), "must have 4 values (theta = -90, 0, 90, 180)");
        for (int k = 0; k < 4; ++k)
          r.deltas_mm[i][k] = o.NumOf(row[k], p + "/" + std::to_string(i) + "/" + std::to_string(k), -1e3, 1e3);
      }
    }
    o.Sub("axes", [&](Obj& a) {
      ParseAxis(a, "z", &r.z);
      ParseAxis(a, "theta", &r.theta);
      ParseAxis(a, "x", &r.x);
      ParseAxis(a, "T", &r.T);
    });
    o.Sub("vibration", [&](Obj& v) {
      v.Bool("enabled", &r.vibration.enabled);
      v.Num("freq_hz", &r.vibration.freq_hz, 0.1, 100.0);
      v.Num("damping", &r.vibration.damping, 0.001, 2.0);
      v.Num("accel_coupling_mm_per_m_s2", &r.vibration.accel_coupling_mm_per_m_s2, -100.0, 100.0);
    });
    if (r.theta_min_deg >= r.theta_max_deg) o.Fail(o.Key("theta_max_deg"), "must exceed theta_min_deg");
  });

  root.Sub("program", [&](Obj& o) {
    Program& p = s.program;
    o.Num("sample_rate_hz", &p.sample_rate_hz, 1.0, 10000.0);
    o.Num("start_time_s", &p.start_time_s, -1e9, 1e9);
    o.Nums("theta_deg", &p.theta_deg, -720.0, 720.0, 1);
    o.Nums("z_mm", &p.z_mm, -1e5, 1e5, 1);
    o.Nums("T_mm", &p.T_mm, -1e6, 1e6, 1);
    o.Int("x_steps", &p.x_steps, 2, 1000);
    o.Num("dwell_s", &p.dwell_s, 0.0, 1e5);
    o.Num("speed_fraction", &p.speed_fraction, 1e-3, 1.0);
    o.Num("station_change_s", &p.station_change_s, 0.0, 1e6);
    if (o.Get("passes") != nullptr) p.passes.clear();
    o.Array(
        "passes",
        [&](Obj& q, std::size_t) {
          Pass ps;
          q.Num("payload_kg", &ps.payload_kg, -1e4, 1e4);
          q.Int("arm_id", &ps.arm_id, 0, 15);
          p.passes.push_back(ps);
        },
        1);
    o.Array(
        "sweeps",
        [&](Obj& q, std::size_t) {
          Sweep w;
          q.Num("z_mm", &w.z_mm, -1e5, 1e5);
          q.Num("theta_deg", &w.theta_deg, -720.0, 720.0);
          q.Num("T_mm", &w.T_mm, -1e6, 1e6);
          q.Num("x_from_mm", &w.x_from_mm, -1e5, 1e5);
          q.Num("x_to_mm", &w.x_to_mm, -1e5, 1e5);
          q.Num("speed_mm_s", &w.speed_mm_s, 1e-3, 1e6);
          q.Num("accel_mm_s2", &w.accel_mm_s2, 1e-3, 1e7);
          q.Int("cycles", &w.cycles, 1, 1000);
          q.Num("dwell_s", &w.dwell_s, 0.0, 1e5);
          p.sweeps.push_back(w);
        },
        0);
    if (o.Has("poses")) {
      for (const char* k : {"theta_deg", "z_mm", "T_mm", "x_steps", "passes", "sweeps"})
        if (o.Has(k)) o.Fail(o.Key(k), "not used with /program/poses (the poses are the program): remove one of them");
    }
    o.Array(
        "poses",
        [&](Obj& q, std::size_t) {
          Stop st;
          st.dwell_s = p.dwell_s;
          q.Num("z_mm", &st.z_mm, -1e5, 1e5);
          q.Num("x_mm", &st.x_mm, -1e5, 1e5);
          q.Num("theta_deg", &st.theta_deg, -720.0, 720.0);
          q.Num("T_mm", &st.T_mm, -1e6, 1e6);
          q.Num("dwell_s", &st.dwell_s, 0.0, 1e5);
          q.Int("station", &st.station, 0, 1000);
          q.Num("payload_kg", &st.payload_kg, -1e4, 1e4);
          q.Int("arm_id", &st.arm_id, 0, 15);
          q.Bool("measure", &st.measure);
          p.poses.push_back(st);
        },
        1);
  });

  if (root.Get("stations") != nullptr) s.stations.clear();
  root.Array(
      "stations",
      [&](Obj& o, std::size_t) {
        Station st;
        std::vector<double> pos(st.position_mm.begin(), st.position_mm.end());
        o.Nums("position_mm", &pos, -1e6, 1e6, 3, 3);
        for (int k = 0; k < 3; ++k) st.position_mm[k] = pos[k];
        o.Num("yaw_deg", &st.yaw_deg, -720.0, 720.0);
        o.Num("pitch_deg", &st.pitch_deg, -90.0, 90.0);
        o.Num("roll_deg", &st.roll_deg, -180.0, 180.0);
        o.Num("sector_center_deg", &st.sector_center_deg, -720.0, 720.0);
        o.Num("sector_half_width_deg", &st.sector_half_width_deg, 0.0, 180.0);
        s.stations.push_back(st);
      },
      1);

  root.Sub("tracker", [&](Obj& o) {
    Tracker& t = s.tracker;
    o.Num("noise_um", &t.noise_um, 0.0, 1e5);
    o.Num("noise_um_per_m", &t.noise_um_per_m, 0.0, 1e5);
    o.Num("beam_breaks_per_min", &t.beam_breaks_per_min, 0.0, 600.0);
    o.Num("beam_break_min_s", &t.beam_break_min_s, 0.0, 1e4);
    o.Num("beam_break_max_s", &t.beam_break_max_s, 0.0, 1e4);
    o.Int("relock_samples", &t.relock_samples, 0, 1000);
    o.Num("relock_error_min_mm", &t.relock_error_min_mm, 0.0, 1e3);
    o.Num("relock_error_max_mm", &t.relock_error_max_mm, 0.0, 1e3);
    o.Num("outlier_rate", &t.outlier_rate, 0.0, 1.0);
    o.Num("outlier_min_mm", &t.outlier_min_mm, 0.0, 1e4);
    o.Num("outlier_max_mm", &t.outlier_max_mm, 0.0, 1e4);
    if (t.beam_break_max_s < t.beam_break_min_s) o.Fail(o.Key("beam_break_max_s"), "must be >= beam_break_min_s");
    if (t.relock_error_max_mm < t.relock_error_min_mm) o.Fail(o.Key("relock_error_max_mm"), "must be >= relock_error_min_mm");
    if (t.outlier_max_mm < t.outlier_min_mm) o.Fail(o.Key("outlier_max_mm"), "must be >= outlier_min_mm");
  });

  root.Sub("effects", [&](Obj& o) {
    Effects& e = s.effects;
    o.Sub("bending", [&](Obj& q) {
      q.Bool("enabled", &e.bending.enabled);
      q.Num("c3_mm", &e.bending.c3_mm, -1e3, 1e3);
      q.Num("c4_mm", &e.bending.c4_mm, -1e3, 1e3);
    });
    o.Sub("payload", [&](Obj& q) {
      q.Bool("enabled", &e.payload.enabled);
      q.Num("k_per_kg", &e.payload.k_per_kg, -1.0, 1.0);
    });
    o.Sub("rail_T", [&](Obj& q) {
      q.Bool("enabled", &e.rail_T.enabled);
      ParseTerms(q, &e.rail_T.terms);
    });
    o.Sub("drift", [&](Obj& q) {
      q.Bool("enabled", &e.drift.enabled);
      q.Num("mm_per_C", &e.drift.mm_per_C, -100.0, 100.0);
      q.Num("rise_C", &e.drift.rise_C, -100.0, 100.0);
      q.Num("tau_s", &e.drift.tau_s, 1e-3, 1e7);
      q.Num("sensor_lag_s", &e.drift.sensor_lag_s, 0.0, 1e7);
      q.Num("ambient_C", &e.drift.ambient_C, -100.0, 200.0);
      q.Num("sensor_noise_C", &e.drift.sensor_noise_C, 0.0, 100.0);
    });
    o.Sub("backlash", [&](Obj& q) {
      q.Bool("enabled", &e.backlash.enabled);
      q.Num("delta_mm", &e.backlash.delta_mm, -1e3, 1e3);
    });
    o.Sub("arm", [&](Obj& q) {
      q.Bool("enabled", &e.arm.enabled);
      q.Nums("scale", &e.arm.scale, 0.01, 100.0, 1, 16);
    });
    o.Sub("z_error", [&](Obj& q) {
      q.Bool("enabled", &e.z_error.enabled);
      ParseTerms(q, &e.z_error.terms);
    });
  });

  root.Sub("classes", [&](Obj& o) { o.Num("settle_s", &s.classes.settle_s, 0.0, 1e4); });
  root.Sub("split", [&](Obj& o) {
    o.Num("clock_offset_s", &s.split.clock_offset_s, -1e9, 1e9);
    o.Num("controller_rate_hz", &s.split.controller_rate_hz, 0.0, 10000.0);
    o.Num("controller_phase_s", &s.split.controller_phase_s, 0.0, 1e3);
  });
  if (const json* w = root.Get("write_channels")) {
    if (!w->is_array()) root.Fail("/write_channels", "must be an array of channel names");
    for (std::size_t i = 0; i < w->size(); ++i) {
      const json& c = (*w)[i];
      const std::string p = "/write_channels/" + std::to_string(i);
      if (!c.is_string()) root.Fail(p, "must be a string");
      const std::string n = c.get<std::string>();
      if (n != "payload_kg" && n != "arm_id" && n != "temp_C") root.Fail(p, "unknown channel \"" + n + "\" (payload_kg, arm_id, temp_C)");
      s.write_channels.push_back(n);
    }
  }
  root.Done();

  // Cross-field checks.
  const Program& p = s.program;
  if (!p.poses.empty()) {
    for (std::size_t i = 0; i < p.poses.size(); ++i) {
      const Stop& q = p.poses[i];
      const std::string k = "/program/poses/" + std::to_string(i);
      if (q.z_mm < 0.0 || q.z_mm > s.robot.z_max_mm) root.Fail(k + "/z_mm", "outside [0, z_max_mm]");
      if (q.x_mm < 0.0 || q.x_mm > s.robot.x_max_mm) root.Fail(k + "/x_mm", "outside [0, x_max_mm]");
      if (q.T_mm < 0.0 || q.T_mm > s.robot.T_max_mm) root.Fail(k + "/T_mm", "outside [0, T_max_mm]");
      if (q.theta_deg < s.robot.theta_min_deg || q.theta_deg > s.robot.theta_max_deg)
        root.Fail(k + "/theta_deg", "outside robot theta range");
      if (q.station >= static_cast<int>(s.stations.size()))
        root.Fail(k + "/station", "no such station (" + std::to_string(s.stations.size()) + " in /stations)");
      if (q.measure && q.dwell_s > 0.0 && !s.stations[static_cast<std::size_t>(q.station)].Sees(q.theta_deg))
        root.Fail(k + "/theta_deg", "station " + std::to_string(q.station) + "'s sector does not see this direction");
      if (s.effects.arm.enabled && q.arm_id >= static_cast<int>(s.effects.arm.scale.size()))
        root.Fail(k + "/arm_id", "no scale for this arm in /effects/arm/scale");
    }
    return s;  // the grid keys are not used
  }
  for (std::size_t i = 0; i < p.theta_deg.size(); ++i)
    if (p.theta_deg[i] < s.robot.theta_min_deg || p.theta_deg[i] > s.robot.theta_max_deg)
      root.Fail("/program/theta_deg/" + std::to_string(i), "outside robot theta range");
  for (std::size_t i = 0; i < p.z_mm.size(); ++i)
    if (p.z_mm[i] < 0.0 || p.z_mm[i] > s.robot.z_max_mm) root.Fail("/program/z_mm/" + std::to_string(i), "outside [0, z_max_mm]");
  for (std::size_t i = 0; i < p.T_mm.size(); ++i)
    if (p.T_mm[i] < 0.0 || p.T_mm[i] > s.robot.T_max_mm) root.Fail("/program/T_mm/" + std::to_string(i), "outside [0, T_max_mm]");
  for (std::size_t i = 0; i < p.sweeps.size(); ++i) {
    const Sweep& w = p.sweeps[i];
    const std::string q = "/program/sweeps/" + std::to_string(i);
    if (w.x_from_mm < 0 || w.x_from_mm > s.robot.x_max_mm || w.x_to_mm < 0 || w.x_to_mm > s.robot.x_max_mm)
      root.Fail(q, "x_from_mm and x_to_mm must be in [0, x_max_mm]");
    if (w.z_mm < 0 || w.z_mm > s.robot.z_max_mm) root.Fail(q + "/z_mm", "outside [0, z_max_mm]");
    if (w.T_mm < 0 || w.T_mm > s.robot.T_max_mm) root.Fail(q + "/T_mm", "outside [0, T_max_mm]");
    if (w.theta_deg < s.robot.theta_min_deg || w.theta_deg > s.robot.theta_max_deg) root.Fail(q + "/theta_deg", "outside robot theta range");
  }
  auto seen = [&](double th) {
    for (const Station& st : s.stations)
      if (st.Sees(th)) return true;
    return false;
  };
  for (std::size_t i = 0; i < p.theta_deg.size(); ++i)
    if (!seen(p.theta_deg[i])) root.Fail("/program/theta_deg/" + std::to_string(i), "no station's sector sees this direction");
  for (std::size_t i = 0; i < p.sweeps.size(); ++i)
    if (!seen(p.sweeps[i].theta_deg)) root.Fail("/program/sweeps/" + std::to_string(i) + "/theta_deg", "no station's sector sees this direction");
  for (std::size_t i = 0; i < p.passes.size(); ++i)
    if (s.effects.arm.enabled && p.passes[i].arm_id >= static_cast<int>(s.effects.arm.scale.size()))
      root.Fail("/program/passes/" + std::to_string(i) + "/arm_id", "no scale for this arm in /effects/arm/scale");
  return s;
}

}  // namespace

Scenario ParseScenario(const json& j, const std::string& file) { return ParseScenario(j, file, nullptr); }

Scenario ReadScenarioFile(const std::string& path) {
  const io::ReadingScope reading(path);
  const io::LocatedJson doc = io::ParseJsonLocated(io::ReadJsonInput(path, "scenario file"), path);
  return ParseScenario(doc.value(), path, &doc);
}

json ToJson(const Scenario& s) {
  const Robot& r = s.robot;
  auto axis = [](const AxisLimits& a) { return json{{"v_max", a.v_max}, {"a_max", a.a_max}}; };
  json deltas = json::array();
  for (const auto& row : r.deltas_mm) deltas.push_back(json(std::vector<double>(row.begin(), row.end())));
  json j;
  j["format"] = "deflect-scenario/1";
  j["robot"] = {{"id", r.id},
                {"x_max_mm", r.x_max_mm},
                {"z_max_mm", r.z_max_mm},
                {"T_max_mm", r.T_max_mm},
                {"theta_min_deg", r.theta_min_deg},
                {"theta_max_deg", r.theta_max_deg},
                {"r0_mm", r.r0_mm},
                {"e_mm", r.e_mm},
                {"deltas_mm", deltas},
                {"axes", {{"z", axis(r.z)}, {"theta", axis(r.theta)}, {"x", axis(r.x)}, {"T", axis(r.T)}}},
                {"vibration",
                 {{"enabled", r.vibration.enabled},
                  {"freq_hz", r.vibration.freq_hz},
                  {"damping", r.vibration.damping},
                  {"accel_coupling_mm_per_m_s2", r.vibration.accel_coupling_mm_per_m_s2}}}};
  const Program& p = s.program;
  json passes = json::array();
  for (const Pass& q : p.passes) passes.push_back({{"payload_kg", q.payload_kg}, {"arm_id", q.arm_id}});
  json sweeps = json::array();
  for (const Sweep& w : p.sweeps)
    sweeps.push_back({{"z_mm", w.z_mm}, {"theta_deg", w.theta_deg}, {"T_mm", w.T_mm}, {"x_from_mm", w.x_from_mm},
                      {"x_to_mm", w.x_to_mm}, {"speed_mm_s", w.speed_mm_s}, {"accel_mm_s2", w.accel_mm_s2},
                      {"cycles", w.cycles}, {"dwell_s", w.dwell_s}});
  if (p.poses.empty()) {
    j["program"] = {{"sample_rate_hz", p.sample_rate_hz}, {"start_time_s", p.start_time_s}, {"theta_deg", p.theta_deg},
                    {"z_mm", p.z_mm}, {"T_mm", p.T_mm}, {"x_steps", p.x_steps}, {"dwell_s", p.dwell_s},
                    {"speed_fraction", p.speed_fraction}, {"station_change_s", p.station_change_s},
                    {"passes", passes}, {"sweeps", sweeps}};
  } else {
    json poses = json::array();
    for (const Stop& q : p.poses)
      poses.push_back({{"z_mm", q.z_mm}, {"x_mm", q.x_mm}, {"theta_deg", q.theta_deg}, {"T_mm", q.T_mm},
                       {"dwell_s", q.dwell_s}, {"station", q.station}, {"payload_kg", q.payload_kg},
                       {"arm_id", q.arm_id}, {"measure", q.measure}});
    j["program"] = {{"sample_rate_hz", p.sample_rate_hz}, {"start_time_s", p.start_time_s}, {"dwell_s", p.dwell_s},
                    {"speed_fraction", p.speed_fraction}, {"station_change_s", p.station_change_s},
                    {"poses", poses}};
  }
  json st = json::array();
  for (const Station& q : s.stations)
    st.push_back({{"position_mm", std::vector<double>(q.position_mm.begin(), q.position_mm.end())},
                  {"yaw_deg", q.yaw_deg}, {"pitch_deg", q.pitch_deg}, {"roll_deg", q.roll_deg},
                  {"sector_center_deg", q.sector_center_deg}, {"sector_half_width_deg", q.sector_half_width_deg}});
  j["stations"] = st;
  const Tracker& t = s.tracker;
  j["tracker"] = {{"noise_um", t.noise_um}, {"noise_um_per_m", t.noise_um_per_m},
                  {"beam_breaks_per_min", t.beam_breaks_per_min}, {"beam_break_min_s", t.beam_break_min_s},
                  {"beam_break_max_s", t.beam_break_max_s}, {"relock_samples", t.relock_samples},
                  {"relock_error_min_mm", t.relock_error_min_mm}, {"relock_error_max_mm", t.relock_error_max_mm},
                  {"outlier_rate", t.outlier_rate}, {"outlier_min_mm", t.outlier_min_mm},
                  {"outlier_max_mm", t.outlier_max_mm}};
  const Effects& e = s.effects;
  j["effects"] = {
      {"bending", {{"enabled", e.bending.enabled}, {"c3_mm", e.bending.c3_mm}, {"c4_mm", e.bending.c4_mm}}},
      {"payload", {{"enabled", e.payload.enabled}, {"k_per_kg", e.payload.k_per_kg}}},
      {"rail_T", {{"enabled", e.rail_T.enabled}, {"terms", TermsJson(e.rail_T.terms)}}},
      {"drift",
       {{"enabled", e.drift.enabled}, {"mm_per_C", e.drift.mm_per_C}, {"rise_C", e.drift.rise_C},
        {"tau_s", e.drift.tau_s}, {"sensor_lag_s", e.drift.sensor_lag_s}, {"ambient_C", e.drift.ambient_C},
        {"sensor_noise_C", e.drift.sensor_noise_C}}},
      {"backlash", {{"enabled", e.backlash.enabled}, {"delta_mm", e.backlash.delta_mm}}},
      {"arm", {{"enabled", e.arm.enabled}, {"scale", e.arm.scale}}},
      {"z_error", {{"enabled", e.z_error.enabled}, {"terms", TermsJson(e.z_error.terms)}}}};
  j["classes"] = {{"settle_s", s.classes.settle_s}};
  j["split"] = {{"clock_offset_s", s.split.clock_offset_s}, {"controller_rate_hz", s.split.controller_rate_hz},
                {"controller_phase_s", s.split.controller_phase_s}};
  j["write_channels"] = s.write_channels;
  return j;
}

}  // namespace libfit::sim

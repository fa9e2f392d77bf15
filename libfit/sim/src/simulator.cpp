#include "libfit/sim/simulator.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numbers>
#include <set>
#include <sstream>

#include "libfit/io/output_set.hpp"
#include "libfit/model/kinematics.hpp"
#include "libfit/sim/motion.hpp"
#include "libfit/sim/random.hpp"
#include "libfit/sim/truth.hpp"

namespace libfit::sim {

using nlohmann::json;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kGravity_mm_s2 = 9806.65;

// Random streams: one per purpose.
enum Stream : std::uint64_t {
  kStreamNoise = 1, kStreamBreaks = 2, kStreamRelock = 3, kStreamOutlierDraw = 4,
  kStreamOutlierShape = 5, kStreamTemp = 6, kStreamControllerTemp = 7,
};

std::string Num(double v) {
  std::ostringstream s;
  s.precision(15);
  s << v;
  return s.str();
}

struct Interval {
  double t0, t1;
};

std::vector<Interval> BeamBreaks(const Tracker& tr, double duration_s, std::uint64_t seed) {
  std::vector<Interval> out;
  if (tr.beam_breaks_per_min <= 0.0) return out;
  Rng rng(seed, kStreamBreaks);
  const double mean_gap = 60.0 / tr.beam_breaks_per_min;
  double t = 0.0;
  for (;;) {
    t += rng.Exponential(mean_gap);
    if (t >= duration_s) break;
    const double d = rng.Uniform(tr.beam_break_min_s, tr.beam_break_max_s);
    out.push_back({t, t + d});
    t += d;
  }
  return out;
}

// Fork input of the vibration mode at t.
struct ForkInput {
  const Scenario& s;
  const Timeline& tl;
  const TrueDeflection& td;
  double operator()(double t, std::size_t* hint) const {
    const MotionSample m = tl.At(t, hint);
    RobotState st{t, m.pos[kAxisZ], m.pos[kAxisTheta], m.pos[kAxisX], m.pos[kAxisT], m.payload_kg, m.arm_id, m.x_direction};
    const SagParts p = td.Evaluate(st);
    const Vibration& v = s.robot.vibration;
    return p.fork_mm * (1.0 + m.acc[kAxisZ] / kGravity_mm_s2) +
           v.accel_coupling_mm_per_m_s2 * (m.acc[kAxisX] / 1000.0) * (m.pos[kAxisX] / s.robot.x_max_mm);
  }
};

void AddMetadata(io::Log& log, const Scenario& s, std::uint64_t seed) {
  log.metadata["robot_id"] = s.robot.id;
  log.metadata["x_max_mm"] = Num(s.robot.x_max_mm);
  log.metadata["z_max_mm"] = Num(s.robot.z_max_mm);
  log.metadata["seed"] = std::to_string(seed);
  log.metadata["source"] = "deflect simulate (synthetic log)";
}

std::vector<double> Linspace(double a, double b, int n) {
  std::vector<double> v;
  for (int i = 0; i < n; ++i) v.push_back(n == 1 ? a : a + (b - a) * i / (n - 1));
  return v;
}

std::vector<double> SortedUnique(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  v.erase(std::unique(v.begin(), v.end()), v.end());
  return v;
}

}  // namespace

json TruthGrid(const Scenario& s) {
  const TrueDeflection td(s);
  struct AxisDef {
    std::string name;
    std::vector<double> values;
  };
  std::vector<AxisDef> axes = {
      {"z_mm", Linspace(0.0, s.robot.z_max_mm, 9)},
      {"x_mm", Linspace(0.0, s.robot.x_max_mm, 9)},
      {"theta_deg", Linspace(-180.0, 180.0, 25)},
  };
  if (s.effects.rail_T.enabled) {
    std::vector<double> T = Linspace(0.0, s.robot.T_max_mm, 8);
    for (double t : s.program.VisitedT()) T.push_back(t);
    axes.push_back({"T_mm", SortedUnique(T)});
  }
  if (s.effects.payload.enabled) {
    std::vector<double> p = {0.0};
    for (const Pass& q : s.program.VisitedPasses()) p.push_back(q.payload_kg);
    axes.push_back({"payload_kg", SortedUnique(p)});
  }
  if (s.effects.arm.enabled) {
    std::vector<double> a;
    for (std::size_t i = 0; i < s.effects.arm.scale.size(); ++i) a.push_back(static_cast<double>(i));
    axes.push_back({"arm_id", a});
  }
  std::size_t n = 1;
  for (const auto& a : axes) n *= a.values.size();
  std::vector<double> dz(n);
  std::vector<std::size_t> idx(axes.size(), 0);
  for (std::size_t k = 0; k < n; ++k) {
    std::size_t r = k;
    for (std::size_t j = axes.size(); j-- > 0;) {
      idx[j] = r % axes[j].values.size();
      r /= axes[j].values.size();
    }
    RobotState st;
    for (std::size_t j = 0; j < axes.size(); ++j) {
      const double v = axes[j].values[idx[j]];
      const std::string& nm = axes[j].name;
      if (nm == "z_mm") st.z_mm = v;
      else if (nm == "x_mm") st.x_mm = v;
      else if (nm == "theta_deg") st.theta_deg = v;
      else if (nm == "T_mm") st.T_mm = v;
      else if (nm == "payload_kg") st.payload_kg = v;
      else if (nm == "arm_id") st.arm_id = static_cast<int>(v);
    }
    dz[k] = td.Evaluate(st).compensable_mm();
  }
  json ja = json::array();
  for (const auto& a : axes) ja.push_back({{"name", a.name}, {"values", a.values}});
  return {{"definition",
           "compensable static sag dz_mm (mm, positive = fork low): fork + rail_T + z_error; excludes drift(t), "
           "backlash and vibration; dz_mm row-major over axes, last axis fastest"},
          {"axes", ja},
          {"dz_mm", dz}};
}

SimOutput Simulate(const Scenario& s, std::uint64_t seed, const SimOptions& options) {
  SimOutput out;
  const Timeline tl(s);
  const TrueDeflection td(s);
  const Program& p = s.program;
  const Robot& r = s.robot;
  const Tracker& tr = s.tracker;
  const double dt = 1.0 / p.sample_rate_hz;
  const double duration = tl.duration_s();
  const std::size_t n = static_cast<std::size_t>(std::floor(duration * p.sample_rate_hz + 1e-9)) + 1;

  std::vector<std::array<std::array<double, 3>, 3>> R;
  for (const Station& st : s.stations) R.push_back(st.Rotation());
  const std::vector<Interval> breaks = BeamBreaks(tr, duration, seed);

  Rng rng_noise(seed, kStreamNoise), rng_relock(seed, kStreamRelock), rng_odraw(seed, kStreamOutlierDraw),
      rng_oshape(seed, kStreamOutlierShape), rng_temp(seed, kStreamTemp);

  io::Log& log = out.log;
  AddMetadata(log, s, seed);
  bool any_T = s.effects.rail_T.enabled;
  for (double T : p.VisitedT()) any_T = any_T || T != 0.0;
  for (const Sweep& w : p.sweeps) any_T = any_T || (p.poses.empty() && w.T_mm != 0.0);
  log.has_T = any_T;
  log.has_station = s.stations.size() > 1;
  log.has_valid = true;
  const bool w_payload = s.WritesPayload(), w_arm = s.WritesArm(), w_temp = s.WritesTemperature();
  std::vector<double> payload, arm, temp;

  // Vibration state (fork sag y, dy/dt), RK4 with sub-steps <= 1 ms.
  const ForkInput u{s, tl, td};
  const Vibration& vib = r.vibration;
  const double w = 2.0 * std::numbers::pi * vib.freq_hz, zeta = vib.damping;
  std::size_t hint_u = 0, hint = 0;
  double y = u(0.0, &hint_u), yd = 0.0, t_ode = 0.0;
  const int nsub = std::max(1, static_cast<int>(std::ceil(dt / 0.001 - 1e-9)));
  const double h = dt / nsub;
  auto f = [&](double uu, double yy, double vv) { return w * w * (uu - yy) - 2.0 * zeta * w * vv; };

  bool prev_measured = false;
  int prev_station = -1;
  int glitch_left = 0;
  std::size_t ib = 0;
  std::array<std::size_t, 4> counts{};
  std::size_t n_outliers = 0;
  out.rows.reserve(n);

  for (std::size_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    if (vib.enabled) {
      if (k > 0) {
        for (int j = 0; j < nsub; ++j) {
          const double t0 = t_ode, th = t_ode + 0.5 * h, t1 = t_ode + h;
          const double u0 = u(t0, &hint_u), uh = u(th, &hint_u), u1 = u(t1, &hint_u);
          const double k1y = yd, k1v = f(u0, y, yd);
          const double k2y = yd + 0.5 * h * k1v, k2v = f(uh, y + 0.5 * h * k1y, yd + 0.5 * h * k1v);
          const double k3y = yd + 0.5 * h * k2v, k3v = f(uh, y + 0.5 * h * k2y, yd + 0.5 * h * k2v);
          const double k4y = yd + h * k3v, k4v = f(u1, y + h * k3y, yd + h * k3v);
          y += h / 6.0 * (k1y + 2 * k2y + 2 * k3y + k4y);
          yd += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
          t_ode = t1;
        }
        t_ode = t;  // no drift of the integration clock
      }
    }
    const MotionSample m = tl.At(t, &hint);
    const RobotState st{t, m.pos[kAxisZ], m.pos[kAxisTheta], m.pos[kAxisX], m.pos[kAxisT], m.payload_kg, m.arm_id, m.x_direction};
    const SagParts parts = td.Evaluate(st);
    const double fork_dyn = vib.enabled ? y : parts.fork_mm;
    const double sag = fork_dyn + parts.rail_mm + parts.z_error_mm + parts.drift_mm + parts.backlash_mm;

    // Reflector in the base frame (docs/model.md).
    const double th = st.theta_deg * kDeg;
    double P[3];
    model::ReflectorPosition(st.T_mm, st.x_mm, std::cos(th), std::sin(th), st.z_mm, r.r0_mm, r.e_mm, sag, P);
    const int si = m.station;
    const Station& sta = s.stations[static_cast<std::size_t>(si)];
    double d[3] = {P[0] - sta.position_mm[0], P[1] - sta.position_mm[1], P[2] - sta.position_mm[2]};
    double Pt[3];
    for (int i = 0; i < 3; ++i) Pt[i] = R[si][i][0] * d[0] + R[si][i][1] * d[1] + R[si][i][2] * d[2];
    const double dist_m = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) / 1000.0;
    const double sigma = (tr.noise_um + tr.noise_um_per_m * dist_m) / 1000.0;
    // Draws made on every row, so the streams stay aligned whatever is measured.
    const double nz[3] = {rng_noise.Normal(), rng_noise.Normal(), rng_noise.Normal()};
    const bool outlier_draw = rng_odraw.Uniform() < tr.outlier_rate;
    const double temp_noise = rng_temp.Normal();

    while (ib < breaks.size() && breaks[ib].t1 <= t) ++ib;
    const bool in_break = ib < breaks.size() && breaks[ib].t0 <= t && t < breaks[ib].t1;
    const bool measured = !m.relocating && !in_break && sta.Sees(st.theta_deg);

    TruthRow row;
    row.t_s = p.start_time_s + t;
    row.station = si;
    row.x_direction = m.x_direction;
    row.sag_static_mm = parts.total_mm();
    row.sag_mm = sag;
    row.compensable_mm = parts.compensable_mm();
    row.paper_mm = parts.paper_mm;
    row.fork_mm = parts.fork_mm;
    row.rail_mm = parts.rail_mm;
    row.z_error_mm = parts.z_error_mm;
    row.drift_mm = parts.drift_mm;
    row.backlash_mm = parts.backlash_mm;
    row.temp_struct_C = s.effects.drift.enabled || w_temp ? td.StructureTempC(t) : 0.0;
    row.X_true_mm = Pt[0];
    row.Y_true_mm = Pt[1];
    row.Z_true_mm = Pt[2];
    row.sigma_mm = sigma;

    double M[3] = {Pt[0] + sigma * nz[0], Pt[1] + sigma * nz[1], Pt[2] + sigma * nz[2]};
    if (measured) {
      if (!prev_measured || prev_station != si) glitch_left = tr.relock_samples;
      if (glitch_left > 0) {
        --glitch_left;
        double dir[3];
        rng_relock.UnitVector(dir);
        const double mag = rng_relock.Uniform(tr.relock_error_min_mm, tr.relock_error_max_mm);
        for (int i = 0; i < 3; ++i) M[i] += mag * dir[i];
        row.glitch_mm = mag;
        row.sample_class = io::SampleClass::kRelock;
      } else if (m.moving || m.since_motion_s < s.classes.settle_s) {
        row.sample_class = io::SampleClass::kDynamic;
      } else {
        row.sample_class = io::SampleClass::kSettled;
      }
      if (outlier_draw) {
        double dir[3];
        rng_oshape.UnitVector(dir);
        const double mag = rng_oshape.Uniform(tr.outlier_min_mm, tr.outlier_max_mm);
        for (int i = 0; i < 3; ++i) M[i] += mag * dir[i];
        row.outlier = true;
        ++n_outliers;
      }
    } else {
      row.sample_class = io::SampleClass::kNoMeasurement;
      glitch_left = 0;
    }
    prev_measured = measured;
    prev_station = si;
    ++counts[static_cast<std::size_t>(row.sample_class)];

    log.t_s.push_back(row.t_s);
    log.z_mm.push_back(st.z_mm);
    log.theta_deg.push_back(st.theta_deg);
    log.x_mm.push_back(st.x_mm);
    log.T_mm.push_back(st.T_mm);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    log.X_mm.push_back(measured ? M[0] : nan);
    log.Y_mm.push_back(measured ? M[1] : nan);
    log.Z_mm.push_back(measured ? M[2] : nan);
    log.station.push_back(si);
    log.valid.push_back(measured ? 1 : 0);
    log.comp_mm.push_back(0.0);
    if (w_payload) payload.push_back(m.payload_kg);
    if (w_arm) arm.push_back(m.arm_id);
    if (w_temp) temp.push_back(td.SensorTempC(t) + s.effects.drift.sensor_noise_C * temp_noise);
    out.rows.push_back(row);
  }
  if (w_payload) log.extra.push_back({"payload_kg", payload});
  if (w_arm) log.extra.push_back({"arm_id", arm});
  if (w_temp) log.extra.push_back({"temp_C", temp});
  log.header = {"t_s", "z_mm", "theta_deg", "x_mm"};
  if (log.has_T) log.header.push_back("T_mm");
  for (const char* c : {"X_mm", "Y_mm", "Z_mm"}) log.header.push_back(c);
  if (log.has_station) log.header.push_back("station");
  log.header.push_back("valid");
  for (const auto& ch : log.extra) log.header.push_back(ch.name);

  // Split logs: the tracker's rows on its own clock, the controller sampled at its own instants.
  out.clock_offset_s = s.split.clock_offset_s;
  if (options.split) {
    io::Log& tl_log = out.tracker_log;
    AddMetadata(tl_log, s, seed);
    tl_log.metadata.erase("x_max_mm");
    tl_log.metadata.erase("z_max_mm");
    tl_log.t_s = log.t_s;
    tl_log.X_mm = log.X_mm;
    tl_log.Y_mm = log.Y_mm;
    tl_log.Z_mm = log.Z_mm;
    tl_log.valid = log.valid;
    tl_log.station = log.station;
    tl_log.has_valid = true;
    tl_log.has_station = log.has_station;
    io::Log& cl = out.controller_log;
    AddMetadata(cl, s, seed);
    cl.has_T = log.has_T;
    const double rate_c = s.split.controller_rate_hz > 0.0 ? s.split.controller_rate_hz : p.sample_rate_hz;
    Rng rng_ct(seed, kStreamControllerTemp);
    std::vector<double> cp, ca, ct;
    std::size_t hc = 0;
    for (std::size_t j = 0;; ++j) {
      const double t = s.split.controller_phase_s + static_cast<double>(j) / rate_c;
      if (t > duration) break;
      const MotionSample m = tl.At(t, &hc);
      cl.t_s.push_back(p.start_time_s + t);
      cl.z_mm.push_back(m.pos[kAxisZ]);
      cl.theta_deg.push_back(m.pos[kAxisTheta]);
      cl.x_mm.push_back(m.pos[kAxisX]);
      cl.T_mm.push_back(m.pos[kAxisT]);
      const double tn = rng_ct.Normal();
      if (w_payload) cp.push_back(m.payload_kg);
      if (w_arm) ca.push_back(m.arm_id);
      if (w_temp) ct.push_back(td.SensorTempC(t) + s.effects.drift.sensor_noise_C * tn);
    }
    if (w_payload) cl.extra.push_back({"payload_kg", cp});
    if (w_arm) cl.extra.push_back({"arm_id", ca});
    if (w_temp) cl.extra.push_back({"temp_C", ct});
  }

  // Truth file.
  json& j = out.truth;
  j["format"] = "deflect-truth/1";
  j["seed"] = seed;
  j["scenario"] = ToJson(s);
  json stations = json::array();
  for (std::size_t i = 0; i < s.stations.size(); ++i) {
    json Rj = json::array();
    for (const auto& row : R[i]) Rj.push_back(std::vector<double>(row.begin(), row.end()));
    stations.push_back({{"R", Rj},
                        {"c_mm", std::vector<double>(s.stations[i].position_mm.begin(), s.stations[i].position_mm.end())},
                        {"sector_center_deg", s.stations[i].sector_center_deg},
                        {"sector_half_width_deg", s.stations[i].sector_half_width_deg}});
  }
  json deltas = json::array();
  for (const auto& row : r.deltas_mm) deltas.push_back(std::vector<double>(row.begin(), row.end()));
  j["parameters"] = {{"x_max_mm", r.x_max_mm}, {"z_max_mm", r.z_max_mm}, {"r0_mm", r.r0_mm}, {"e_mm", r.e_mm},
                     {"deltas_mm", deltas},
                     {"delta_layout", "deltas_mm[i][j]: z_i = 0, z_m/2, z_m; theta_j = -90, 0, 90, 180 deg"},
                     {"stations", stations},
                     {"station_convention", "P_tracker = R (P - c_mm) (docs/model.md)"},
                     {"effects", ToJson(s)["effects"]},
                     {"vibration", ToJson(s)["robot"]["vibration"]}};
  std::vector<std::string> enabled;
  const Effects& e = s.effects;
  if (e.bending.enabled) enabled.push_back("bending");
  if (e.payload.enabled) enabled.push_back("payload");
  if (e.rail_T.enabled) enabled.push_back("rail_T");
  if (e.drift.enabled) enabled.push_back("drift");
  if (e.backlash.enabled) enabled.push_back("backlash");
  if (e.arm.enabled) enabled.push_back("arm");
  if (e.z_error.enabled) enabled.push_back("z_error");
  j["effects_enabled"] = enabled;
  j["split"] = {{"clock_offset_s", out.clock_offset_s},
                {"definition", "tracker clock = controller clock + clock_offset_s"},
                {"controller_rate_hz", s.split.controller_rate_hz > 0.0 ? s.split.controller_rate_hz : p.sample_rate_hz},
                {"controller_phase_s", s.split.controller_phase_s}};
  j["samples"] = {{"total", n},
                  {"duration_s", duration},
                  {"settled", counts[0]},
                  {"no_measurement", counts[1]},
                  {"dynamic", counts[2]},
                  {"relock", counts[3]},
                  {"outliers", n_outliers},
                  {"beam_breaks", breaks.size()},
                  {"settle_s", s.classes.settle_s},
                  {"relock_samples", tr.relock_samples}};
  j["grid"] = TruthGrid(s);
  return out;
}

namespace {
void AppendCell(std::string& s, double v, int dec) {
  char buf[64];
  auto r = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::fixed, dec);
  s.append(buf, static_cast<std::size_t>(r.ptr - buf));
}
}  // namespace

void WriteTruthRows(std::ostream& out, const std::vector<TruthRow>& rows) {
  std::string s =
      "# per-row truth of deflect simulate; class: 0 settled, 1 no measurement, 2 dynamic, 3 re-lock\n"
      "t_s,class,outlier,station,x_direction,sag_static_mm,sag_mm,compensable_mm,paper_mm,fork_mm,rail_mm,"
      "z_error_mm,drift_mm,backlash_mm,temp_struct_C,X_true_mm,Y_true_mm,Z_true_mm,sigma_mm,glitch_mm\n";
  for (const TruthRow& r : rows) {
    AppendCell(s, r.t_s, 4);
    s += ',' + std::to_string(static_cast<int>(r.sample_class)) + ',' + (r.outlier ? "1" : "0") + ',' +
         std::to_string(r.station) + ',' + std::to_string(r.x_direction);
    for (double v : {r.sag_static_mm, r.sag_mm, r.compensable_mm, r.paper_mm, r.fork_mm, r.rail_mm, r.z_error_mm,
                     r.drift_mm, r.backlash_mm, r.temp_struct_C, r.X_true_mm, r.Y_true_mm, r.Z_true_mm, r.sigma_mm,
                     r.glitch_mm}) {
      s += ',';
      AppendCell(s, v, 6);
    }
    s += '\n';
    if (s.size() > (1u << 16)) {
      out << s;
      s.clear();
    }
  }
  out << s;
}

void WriteTruthRowsFile(const std::string& path, const std::vector<TruthRow>& rows) {
  io::OutputSet out;
  WriteTruthRows(out.Add(path), rows);
  out.Commit();
}

}  // namespace libfit::sim

// deflect interp --comp / --events (issue 16 section 3): the runtime
// compensator in the loop, checked against `deflect compensate` on the same
// file (an independent path through the CLI), and scheduled pause / resume /
// override events checked against the plain run.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "deflect_cli.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string& kBin = libfit::test::kDeflect;
const std::string kComp = LIBFIT_SOURCE_DIR "/tests/consumer/comp.json";  // z, x, theta only

fs::path TempDir() {
  static fs::path d = [] {
    fs::path p = fs::temp_directory_path() / ("interp_comp_cli_" + std::to_string(::getpid()));
    fs::create_directories(p);
    return p;
  }();
  return d;
}

std::string Slurp(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

using libfit::test::Deflect;

std::pair<int, int> Where(const std::string& text, const std::string& needle) {
  const auto off = text.find(needle);
  int line = 1, col = 1;
  for (std::size_t i = 0; i < off; ++i) {
    if (text[i] == '\n') {
      ++line;
      col = 1;
    } else {
      ++col;
    }
  }
  return {line, col};
}

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;  // empty cells: NaN
  int Col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  }
};

Csv ReadCsv(const fs::path& p) {
  Csv c;
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) c.header.push_back(h);
  while (std::getline(in, line)) {
    std::vector<double> r;
    std::size_t b = 0;
    for (;;) {
      const auto e = line.find(',', b);
      const std::string cell = line.substr(b, e == std::string::npos ? std::string::npos : e - b);
      r.push_back(cell.empty() ? std::nan("") : std::strtod(cell.c_str(), nullptr));
      if (e == std::string::npos) break;
      b = e + 1;
    }
    c.rows.push_back(r);
  }
  return c;
}

// SCARA 700/700/450: a 1 m LP at 500 mm/s that lifts z, a corner, a second LP
// that lowers it. theta = atan2(y, x) runs -11..69 deg, the radius 1000..1300 mm.
const char* kPath = R"({
  "robot": {"type": "scara", "link_mm": [700, 700, 450], "elbow": 1},
  "sample_time_s": 0.001,
  "start": {"x_mm": 1000, "y_mm": -200, "phi_deg": 90, "z_mm": 200},
  "segments": [
    {"type": "LP", "to": {"x_mm": 1000, "y_mm": 800, "z_mm": 900}, "speed_mm_s": 500,
     "acc_s": 0.2, "dec_s": 0.2, "overlap_s": 0.2},
    {"type": "LP", "to": {"x_mm": 300, "y_mm": 800, "z_mm": 100}, "speed_mm_s": 500,
     "acc_s": 0.2, "dec_s": 0.2}
  ]
}
)";

fs::path PathFile() {
  const fs::path p = TempDir() / "lp2.json";
  if (!fs::exists(p)) std::ofstream(p) << kPath;
  return p;
}

// TRAJ rows -> POSES.csv (z_mm, x_mm, theta_deg of the model), deflect compensate, dz per row.
std::vector<double> CompensateCli(const Csv& traj, double radial_offset_mm, const std::string& extra) {
  const fs::path poses = TempDir() / "poses.csv", out = TempDir() / "poses_out.csv";
  {
    std::ofstream o(poses);
    o.precision(17);
    o << "z_mm,x_mm,theta_deg\n";
    const int cz = traj.Col("z_mm"), cx = traj.Col("x_mm"), cy = traj.Col("y_mm");
    for (const auto& r : traj.rows)
      o << r[cz] << "," << std::hypot(r[cx], r[cy]) - radial_offset_mm << ","
        << std::atan2(r[cy], r[cx]) * 180.0 / M_PI << "\n";
  }
  std::string err;
  EXPECT_EQ(Deflect("compensate " + kComp + " --in " + poses.string() + " --out " + out.string() + " " + extra, &err),
            0)
      << err;
  const Csv c = ReadCsv(out);
  std::vector<double> dz;  // the applied correction z_cmd - z_r (compensate's dz_mm is dz at z_r)
  const int kc = c.Col("z_cmd_mm"), kz = c.Col("z_mm");
  for (const auto& r : c.rows) dz.push_back(r[kc] - r[kz]);
  return dz;
}

}  // namespace

TEST(InterpCompCli, CommandEqualsReferencePlusDzOfDeflectCompensate) {
  const fs::path d = TempDir();
  struct Case {
    std::string flags;
    double offset;
  };
  for (const Case& c : {Case{"", 0.0}, Case{"--eq9", 0.0}, Case{"--radial-offset-mm 350", 350.0}}) {
    SCOPED_TRACE(c.flags);
    const fs::path traj = d / "traj.csv", rep = d / "traj.json";
    std::string err;
    ASSERT_EQ(Deflect("interp " + PathFile().string() + " --comp " + kComp + " " + c.flags + " --out " +
                          traj.string() + " --report " + rep.string(),
                      &err),
              0)
        << err;
    const Csv t = ReadCsv(traj);
    ASSERT_EQ(t.header, (std::vector<std::string>{"t_s", "q1_deg", "q2_deg", "q3_deg", "z_mm", "x_mm", "y_mm",
                                                  "phi_deg", "err_mm", "dz_mm", "z_cmd_mm"}));
    const int cz = t.Col("z_mm"), cd = t.Col("dz_mm"), cc = t.Col("z_cmd_mm");
    const bool eq9 = c.flags == "--eq9";
    const std::vector<double> dz = CompensateCli(t, c.offset, eq9 ? "--eq9" : "");
    ASSERT_EQ(dz.size(), t.rows.size());
    double max_dz = 0.0, zmin = 1e9, zmax = -1e9;
    for (std::size_t i = 0; i < t.rows.size(); ++i) {
      const auto& r = t.rows[i];
      ASSERT_NEAR(r[cc] - r[cd], r[cz], 1e-9) << "row " << i + 2;
      ASSERT_NEAR(r[cd], dz[i], 1e-9) << "row " << i + 2;
      max_dz = std::max(max_dz, std::fabs(r[cd]));
      zmin = std::min(zmin, r[cz]);
      zmax = std::max(zmax, r[cz]);
    }
    EXPECT_GT(max_dz, 0.5) << "the compensation is not negligible on this path";
    // z_mm is the programmed z_r: 200 at the start, 100 at the end, below 900
    // (the corner blends the lift into the descent).
    EXPECT_NEAR(t.rows.front()[cz], 200.0, 1e-9);
    EXPECT_NEAR(t.rows.back()[cz], 100.0, 1e-9);
    EXPECT_NEAR(zmin, 100.0, 1e-9);
    EXPECT_GT(zmax, 800.0);
    EXPECT_LE(zmax, 900.0 + 1e-9);
    const json r = json::parse(Slurp(rep));
    const json& comp = r["compensation"];
    EXPECT_EQ(comp["options"]["eq9"].get<bool>(), eq9);
    EXPECT_EQ(comp["options"]["envelope_policy"], "clamp");
    EXPECT_EQ(comp["samples"].get<long>(), static_cast<long>(t.rows.size()));
    long sum = 0;
    for (const auto& [k, v] : comp["status"].items()) sum += v.get<long>();
    EXPECT_EQ(sum, static_cast<long>(t.rows.size()));
    EXPECT_EQ(comp["status"]["refused"].get<long>(), 0);
    EXPECT_NEAR(comp["max_abs_dz_mm"].get<double>(), max_dz, 1e-9);
    EXPECT_NEAR(comp["model_inputs"]["radial_offset_mm"].get<double>(), c.offset, 0.0);
    double step = 0.0;
    for (std::size_t i = 1; i < t.rows.size(); ++i) step = std::max(step, std::fabs(t.rows[i][cd] - t.rows[i - 1][cd]));
    EXPECT_NEAR(comp["max_step_per_tick_mm"].get<double>(), step, 1e-9);
    EXPECT_NEAR(comp["max_abs_ddz_dt_mm_s"].get<double>(), step / 0.001, 1e-6);
  }
  // Without --comp the contract's columns only.
  ASSERT_EQ(Deflect("interp " + PathFile().string() + " --out " + (d / "plain.csv").string()), 0);
  EXPECT_EQ(ReadCsv(d / "plain.csv").header.size(), 9u);
}

TEST(InterpCompCli, BadInputsExitTwoLocatedAndWriteNothing) {
  const fs::path d = TempDir();
  const fs::path out = d / "keep.csv", rep = d / "keep.json";
  auto prepare = [&] {
    std::ofstream(out) << "keep\n";
    fs::remove(rep);
  };
  auto untouched = [&] {
    EXPECT_EQ(Slurp(out), "keep\n");
    EXPECT_FALSE(fs::exists(rep));
    for (const auto& e : fs::directory_iterator(d))
      EXPECT_EQ(e.path().filename().string().find(".deflect-tmp."), std::string::npos) << e.path();
  };
  const std::string tail = " --out " + out.string() + " --report " + rep.string();
  std::string err;
  // A bad COMP.json: located.
  const std::string bad_comp = "{\n  \"format\": \"deflect-comp/1\",\n  \"inputs\": [\"z_mm\", \"x_mm\",, 3]\n}\n";
  std::ofstream(d / "bad_comp.json") << bad_comp;
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --comp " + (d / "bad_comp.json").string() + tail, &err), 2);
  EXPECT_NE(err.find("bad_comp.json:3:"), std::string::npos) << err;
  untouched();
  // A channel the model does not use, and a missing one (the comp file needs none, so name an extra).
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --comp " + kComp + " --channel payload_kg=25" + tail, &err), 2);
  EXPECT_NE(err.find("payload_kg"), std::string::npos) << err;
  untouched();
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --comp " + kComp + " --channel payload_kg" + tail, &err), 2);
  EXPECT_NE(err.find("NAME=VALUE"), std::string::npos) << err;
  untouched();
  // A bad EVENTS.json: located at the offending value.
  const std::string ev =
      "{\"events\": [\n  {\"t_s\": 0.5, \"type\": \"pause\"},\n  {\"t_s\": 0.9, \"type\": \"jump\"}\n]}\n";
  std::ofstream(d / "bad_ev.json") << ev;
  const auto [line, col] = Where(ev, "\"jump\"");
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --events " + (d / "bad_ev.json").string() + tail, &err), 2);
  EXPECT_NE(err.find("bad_ev.json:" + std::to_string(line) + ":" + std::to_string(col) + ": /events/1/type"),
            std::string::npos)
      << err;
  untouched();
  // A pause that is never resumed: the motion would never end.
  std::ofstream(d / "stuck.json") << "[{\"t_s\": 0.5, \"type\": \"pause\"}]\n";
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --events " + (d / "stuck.json").string() + tail, &err), 2);
  EXPECT_NE(err.find("stuck.json:1:2: /0: pause without a later resume"), std::string::npos) << err;
  untouched();
  // Out of time order, override out of range, invalid JSON.
  std::ofstream(d / "order.json") << "[{\"t_s\": 0.5, \"type\": \"pause\"},\n {\"t_s\": 0.4, \"type\": \"resume\"}]\n";
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --events " + (d / "order.json").string() + tail, &err), 2);
  EXPECT_NE(err.find("order.json:2:"), std::string::npos) << err;
  untouched();
  std::ofstream(d / "ovr.json") << "[{\"t_s\": 0.5, \"type\": \"override\", \"override_pct\": 400}]\n";
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --events " + (d / "ovr.json").string() + tail, &err), 2);
  EXPECT_NE(err.find("ovr.json:1:"), std::string::npos) << err;
  untouched();
  // Options of the compensator without --comp: usage error.
  prepare();
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --eq9" + tail, &err), 2);
  untouched();
}

TEST(InterpCompCli, MissingChannelIsNamed) {
  // A compensation file whose model needs payload_kg: fitted from the bundled payload log.
  const fs::path d = TempDir(), comp = d / "payload_comp.json";
  std::string err;
  ASSERT_EQ(Deflect("fit " + std::string(LIBFIT_SOURCE_DIR) + "/data/payload/log.csv --out " + comp.string() +
                        " --report " + (d / "payload_report.json").string(),
                    &err),
            0)
      << err;
  const json cf = json::parse(Slurp(comp));
  bool needs_payload = false;
  for (const auto& v : cf["inputs"]) needs_payload = needs_payload || v == "payload_kg";
  if (!needs_payload) GTEST_SKIP() << "the payload fit exported no payload term";
  const fs::path out = d / "pl.csv";
  fs::remove(out);
  EXPECT_EQ(Deflect("interp " + PathFile().string() + " --comp " + comp.string() + " --out " + out.string(), &err), 2);
  EXPECT_NE(err.find("needs channel \"payload_kg\""), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(out));
  ASSERT_EQ(Deflect("interp " + PathFile().string() + " --comp " + comp.string() + " --channel payload_kg=25 --out " +
                        out.string() + " --report " + (d / "pl.json").string(),
                    &err),
            0)
      << err;
  const json r = json::parse(Slurp(d / "pl.json"));
  EXPECT_EQ(r["compensation"]["channels"]["payload_kg"].get<double>(), 25.0);
}

TEST(InterpCompCli, PauseHoldsStillAndDelaysTheEndByItsDuration) {
  const fs::path d = TempDir();
  // Pause in the cruise of the first LP (t 0.2 .. 2.0 s), resume 0.5 s later.
  const double t_pause = 0.8, t_resume = 1.3, ramp = 0.2, ts = 0.001;
  std::ofstream(d / "ev.json") << "{\"events\": [{\"t_s\": 0.8, \"type\": \"pause\"},\n"
                                  "  {\"t_s\": 1.3, \"type\": \"resume\"}]}\n";
  std::string err;
  ASSERT_EQ(Deflect("interp " + PathFile().string() + " --out " + (d / "p0.csv").string() + " --report " +
                        (d / "p0.json").string(),
                    &err),
            0)
      << err;
  ASSERT_EQ(Deflect("interp " + PathFile().string() + " --events " + (d / "ev.json").string() + " --out " +
                        (d / "p1.csv").string() + " --report " + (d / "p1.json").string(),
                    &err),
            0)
      << err;
  const json r0 = json::parse(Slurp(d / "p0.json")), r1 = json::parse(Slurp(d / "p1.json"));
  const json& ev = r1["events"];
  EXPECT_EQ(ev["applied"].get<long>(), 2);
  EXPECT_NEAR(ev["paused_s"].get<double>(), t_resume - t_pause, ts + 1e-9);
  // The plain run inside the events run's report is the plain run.
  EXPECT_NEAR(ev["cycle_time_without_s"].get<double>(), r0["cycle_time_s"].get<double>(), 1e-9);
  EXPECT_NEAR(ev["path_error_without"]["max_abs_mm"].get<double>(), r0["path_error"]["max_abs_mm"].get<double>(),
              1e-12);
  // End time grows by the pause duration, within the filter times (a pause
  // that starts in a cruise ramps down and back up over the same filter).
  const double grow = r1["cycle_time_s"].get<double>() - r0["cycle_time_s"].get<double>();
  EXPECT_NEAR(grow, t_resume - t_pause, ramp + ts) << grow;
  // Still for the pause after decelerating: from t_pause + ramp + 1 sample up to t_resume.
  const Csv t = ReadCsv(d / "p1.csv");
  const int cx = t.Col("x_mm"), cy = t.Col("y_mm"), ct = t.Col("t_s"), ce = t.Col("err_mm");
  long still = 0;
  double err_max = 0.0;
  for (std::size_t i = 1; i < t.rows.size(); ++i) {
    const double tt = t.rows[i][ct];
    const double v = std::hypot(t.rows[i][cx] - t.rows[i - 1][cx], t.rows[i][cy] - t.rows[i - 1][cy]) / ts;
    if (tt > t_pause + ramp + 2 * ts && tt <= t_resume + 1e-9) {
      EXPECT_LT(v, 1e-6) << "t = " << tt;  // mm/s; the running-sum filter leaves ~1e-13 mm per sample
      ++still;
    }
    if (tt > t_pause + 2 * ts && tt < t_pause + ramp - 2 * ts) {
      EXPECT_GT(v, 0.0) << "decelerating at t = " << tt;
    }
    if (!std::isnan(t.rows[i][ce])) err_max = std::max(err_max, t.rows[i][ce]);
  }
  EXPECT_GT(still, 250);
  // Path within the programmed geometry: the pause lies outside every overlap
  // window, so the corner blend runs as in the plain run and the error can
  // differ only by the sub-sample shift of the segments' relative timing,
  // at most speed * Ts = 0.5 mm; outside the overlap the TCP stays on the line.
  const double e0 = r0["path_error"]["max_abs_mm"].get<double>(), e1 = r1["path_error"]["max_abs_mm"].get<double>();
  EXPECT_LE(e1, e0 + 500.0 * ts) << e0 << " -> " << e1;
  EXPECT_NEAR(err_max, e1, 1e-6);
  EXPECT_LE(r1["path_error_outside_overlap"]["max_abs_mm"].get<double>(), 1e-6);
  EXPECT_NEAR(ev["path_error_with"]["max_abs_mm"].get<double>(), e1, 1e-12);
}

TEST(InterpCompCli, OverrideAndPauseWithCompensatorInTheLoop) {
  const fs::path d = TempDir();
  std::ofstream(d / "ev2.json") << R"({"events": [
  {"t_s": 0.6, "type": "override", "override_pct": 50},
  {"t_s": 1.0, "type": "pause"},
  {"t_s": 1.4, "type": "resume"},
  {"t_s": 1.6, "type": "override", "override_pct": 120}
]})";
  std::string err;
  ASSERT_EQ(Deflect("interp " + PathFile().string() + " --comp " + kComp + " --events " + (d / "ev2.json").string() +
                        " --out " + (d / "e2.csv").string() + " --report " + (d / "e2.json").string(),
                    &err),
            0)
      << err;
  const json r = json::parse(Slurp(d / "e2.json"));
  EXPECT_EQ(r["events"]["applied"].get<long>(), 4);
  // The corner is blended at 120 %: the filters keep their times, so the
  // distances both segments cover in the overlap window, and with them the
  // corner deviation of two lines, scale by the override (<= 1.2x), plus the
  // sub-sample timing shift (speed * Ts * 1.2 = 0.6 mm).
  const double e0 = r["events"]["path_error_without"]["max_abs_mm"].get<double>();
  const double e1 = r["events"]["path_error_with"]["max_abs_mm"].get<double>();
  EXPECT_GT(e1, e0);
  EXPECT_LE(e1, 1.2 * e0 + 0.6) << e0 << " -> " << e1;
  EXPECT_LE(r["events"]["path_error_outside_overlap_with"]["max_abs_mm"].get<double>(), 1e-6);
  const Csv t = ReadCsv(d / "e2.csv");
  const std::vector<double> dz = CompensateCli(t, 0.0, "");
  for (std::size_t i = 0; i < t.rows.size(); ++i) ASSERT_NEAR(t.rows[i][t.Col("dz_mm")], dz[i], 1e-9) << i;
}

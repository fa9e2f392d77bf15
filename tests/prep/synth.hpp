// Synthetic motion and logs for the prep tests, with known truth: a stop-and-go
// program of cycloidal moves (zero speed and acceleration at both ends), the
// docs/model.md kinematics, a tracker pose, fork ringing after stops,
// noise, beam breaks and a clock offset. Independent of the library code.
#pragma once

#include <cmath>
#include <random>
#include <vector>

#include "libfit/io/log.hpp"

namespace libfit::prep::synth {

using namespace libfit::io;  // the logs built

struct Axes {
  double z = 1000, theta = 30, x = 500, T = 2000;  // mm, deg, mm, mm
};

struct Move {
  double t0, t1;  // true time, s
  Axes from, to;
};

// Stop-and-go program: n moves of random targets, durations and dwells.
struct Program {
  std::vector<Move> moves;
  double t_end = 0;

  static Program Random(std::mt19937_64& rng, int n, double dwell_min = 2.0, double dwell_max = 4.0) {
    Program p;
    std::uniform_real_distribution<double> u(0, 1);
    Axes cur;
    double t = 1.5;
    for (int i = 0; i < n; ++i) {
      Axes to = cur;
      const int which = static_cast<int>(rng() % 4);
      if (which == 0 || u(rng) < 0.3) to.z = 200 + 2000 * u(rng);
      if (which == 1 || u(rng) < 0.3) to.theta = -170 + 340 * u(rng);
      if (which == 2 || u(rng) < 0.3) to.x = 3600 * u(rng);
      if (which == 3) to.T = 6000 * u(rng);
      const double dur = 0.8 + 2.0 * u(rng);
      p.moves.push_back({t, t + dur, cur, to});
      cur = to;
      t += dur + dwell_min + (dwell_max - dwell_min) * u(rng);
    }
    p.t_end = t;
    return p;
  }

  // Cycloidal profile s(u) = u - sin(2 pi u) / (2 pi); ds/du = 1 - cos(2 pi u).
  void At(double t, Axes* pos, Axes* vel) const {
    Axes p = moves.empty() ? Axes{} : moves.front().from, v{0, 0, 0, 0};
    for (const Move& m : moves) {
      if (t < m.t0) break;
      if (t >= m.t1) {
        p = m.to;
        continue;
      }
      const double dur = m.t1 - m.t0, u = (t - m.t0) / dur;
      const double s = u - std::sin(2 * M_PI * u) / (2 * M_PI), ds = (1 - std::cos(2 * M_PI * u)) / dur;
      p.z = m.from.z + s * (m.to.z - m.from.z), v.z = ds * (m.to.z - m.from.z);
      p.theta = m.from.theta + s * (m.to.theta - m.from.theta), v.theta = ds * (m.to.theta - m.from.theta);
      p.x = m.from.x + s * (m.to.x - m.from.x), v.x = ds * (m.to.x - m.from.x);
      p.T = m.from.T + s * (m.to.T - m.from.T), v.T = ds * (m.to.T - m.from.T);
      break;
    }
    *pos = p;
    if (vel) *vel = v;
  }

  // Fork ringing (mm, vertical): a damped 3 Hz mode excited at each stop.
  double Ringing(double t, double amp_mm = 0.3) const {
    double r = 0;
    for (const Move& m : moves)
      if (t > m.t1) {
        const double s = t - m.t1, w = 2 * M_PI * 3.0;
        r += amp_mm * std::exp(-0.04 * w * s) * std::sin(w * s);
      }
    return r;
  }
};

struct Geometry {
  double r0 = 350, e = 40;  // mm
  double yaw = 0.7, tilt = 0.01;  // rad, tracker pose
  double cx = -3000, cy = 4000, cz = -500;
  // Reflector in the tracker frame (docs/model.md, sag = ringing).
  void Tracker(const Axes& a, double sag, double out[3]) const {
    const double th = a.theta * M_PI / 180;
    const double P[3] = {a.T + (r0 + a.x) * std::cos(th) - e * std::sin(th),
                         (r0 + a.x) * std::sin(th) + e * std::cos(th), a.z - sag};
    const double d[3] = {P[0] - cx, P[1] - cy, P[2] - cz};
    const double c = std::cos(yaw), s = std::sin(yaw), ct = std::cos(tilt), st = std::sin(tilt);
    // R = Rx(tilt) * Rz(yaw)
    const double x1 = c * d[0] + s * d[1], y1 = -s * d[0] + c * d[1], z1 = d[2];
    out[0] = x1;
    out[1] = ct * y1 + st * z1;
    out[2] = -st * y1 + ct * z1;
  }
};

struct Break {
  double t0, t1;   // true time
  bool drop_rows;  // true: rows absent (time gap); false: valid = 0 rows
};

// Tracker log (kind kTracker layout): clock t_tracker = t_true + clock_s.
inline Log TrackerLog(const Program& p, const Geometry& g, double rate_hz, double clock_s, double t_from,
                      double t_to, double noise_mm, const std::vector<Break>& breaks, std::mt19937_64& rng,
                      double ringing_mm = 0.3, int station = 0) {
  Log log;
  log.path = "tracker.csv";
  log.header = {"t_s", "X_mm", "Y_mm", "Z_mm", "valid", "station"};
  log.has_valid = log.has_station = true;
  std::normal_distribution<double> n(0, noise_mm);
  for (long k = 0;; ++k) {
    const double tt = t_from + static_cast<double>(k) / rate_hz;
    if (tt > t_to) break;
    bool valid = true, drop = false;
    for (const Break& b : breaks)
      if (tt >= b.t0 && tt < b.t1) {
        if (b.drop_rows) drop = true;
        else valid = false;
      }
    if (drop) continue;
    Axes a;
    p.At(tt, &a, nullptr);
    double X[3];
    g.Tracker(a, p.Ringing(tt, ringing_mm), X);
    log.t_s.push_back(tt + clock_s);
    log.X_mm.push_back(valid ? X[0] + n(rng) : NAN);
    log.Y_mm.push_back(valid ? X[1] + n(rng) : NAN);
    log.Z_mm.push_back(valid ? X[2] + n(rng) : NAN);
    log.valid.push_back(valid ? 1 : 0);
    log.station.push_back(station);
    log.line.push_back(k + 2);
  }
  return log;
}

// Controller log (kind kController layout): clock t_ctrl = t_true + clock_s.
inline Log ControllerLog(const Program& p, double rate_hz, double clock_s, double t_from, double t_to) {
  Log log;
  log.path = "controller.csv";
  log.header = {"t_s", "z_mm", "theta_deg", "x_mm", "T_mm"};
  log.has_T = true;
  for (long k = 0;; ++k) {
    const double tt = t_from + static_cast<double>(k) / rate_hz;
    if (tt > t_to) break;
    Axes a;
    p.At(tt, &a, nullptr);
    log.t_s.push_back(tt + clock_s);
    log.z_mm.push_back(a.z);
    log.theta_deg.push_back(a.theta);
    log.x_mm.push_back(a.x);
    log.T_mm.push_back(a.T);
    log.comp_mm.push_back(0);
    log.line.push_back(k + 2);
  }
  return log;
}

}  // namespace libfit::prep::synth

#include "libfit/sim/motion.hpp"

#include <algorithm>
#include <cmath>

namespace libfit::sim {

Trapezoid Trapezoid::Make(double p0, double p1, double v_max, double a_max) {
  Trapezoid t;
  t.p0 = p0;
  t.p1 = p1;
  const double d = std::abs(p1 - p0);
  if (d <= 0.0) return t;
  t.a = a_max;
  if (d >= v_max * v_max / a_max) {  // reaches v_max
    t.v = v_max;
    t.t_acc = v_max / a_max;
    t.t_flat = (d - v_max * t.t_acc) / v_max;
  } else {  // triangle
    t.t_acc = std::sqrt(d / a_max);
    t.v = a_max * t.t_acc;
    t.t_flat = 0.0;
  }
  return t;
}

void Trapezoid::At(double tau, double* p, double* vel, double* acc) const noexcept {
  const double sgn = p1 >= p0 ? 1.0 : -1.0;
  double s = 0.0, v_ = 0.0, a_ = 0.0;
  const double T = duration();
  if (T <= 0.0 || tau >= T) {
    s = std::abs(p1 - p0);
  } else if (tau <= 0.0) {
    s = 0.0;
  } else if (tau < t_acc) {
    s = 0.5 * a * tau * tau;
    v_ = a * tau;
    a_ = a;
  } else if (tau < t_acc + t_flat) {
    s = 0.5 * a * t_acc * t_acc + v * (tau - t_acc);
    v_ = v;
  } else {
    const double r = T - tau;
    s = std::abs(p1 - p0) - 0.5 * a * r * r;
    v_ = a * r;
    a_ = -a;
  }
  if (tau >= T && T > 0.0) s = std::abs(p1 - p0);
  *p = tau >= T ? p1 : p0 + sgn * s;
  *vel = sgn * v_;
  *acc = sgn * a_;
}

void ProgramLimits(const Scenario& s, AxisArray* v_max, AxisArray* a_max) {
  const Robot& r = s.robot;
  const double f = s.program.speed_fraction;
  *v_max = {f * r.z.v_max, f * r.theta.v_max, f * r.x.v_max, f * r.T.v_max};
  *a_max = {r.z.a_max, r.theta.a_max, r.x.a_max, r.T.a_max};
}

double MoveDuration(const AxisArray& from, const AxisArray& to, const AxisArray& v_max, const AxisArray& a_max) {
  double d = 0.0;
  for (int k = 0; k < kNumAxes; ++k) d = std::max(d, Trapezoid::Make(from[k], to[k], v_max[k], a_max[k]).duration());
  return d;
}

void Timeline::MoveTo(const std::array<double, kNumAxes>& target, const std::array<double, kNumAxes>& v,
                      const std::array<double, kNumAxes>& a, double dwell_s) {
  Segment g;
  g.t0_s = segments_.empty() ? 0.0 : segments_.back().end_s();
  for (int k = 0; k < kNumAxes; ++k) {
    g.axes[k] = Trapezoid::Make(pose_[k], target[k], v[k], a[k]);
    g.move_s = std::max(g.move_s, g.axes[k].duration());
  }
  g.dwell_s = dwell_s;
  g.station = station_;
  g.relocating = relocating_;
  g.payload_kg = payload_;
  g.arm_id = arm_;
  g.x_direction_before = x_dir_;
  if (!segments_.empty()) {
    const Segment& b = segments_.back();
    g.last_motion_end_s = b.move_s > 0.0 ? b.t0_s + b.move_s : b.last_motion_end_s;
  }
  if (target[kAxisX] > pose_[kAxisX]) x_dir_ = 1;
  if (target[kAxisX] < pose_[kAxisX]) x_dir_ = -1;
  pose_ = target;
  segments_.push_back(g);
}

void Timeline::BuildPoses(const Scenario& s, const AxisArray& v, const AxisArray& a) {
  const Program& p = s.program;
  const Stop& first = p.poses.front();
  pose_ = {first.z_mm, first.theta_deg, 0.0, first.T_mm};
  station_ = first.station;
  for (const Stop& q : p.poses) {
    if (q.station != station_) {  // relocate the tracker: robot idle where it is
      station_ = q.station;
      relocating_ = true;
      MoveTo(pose_, v, a, p.station_change_s);
    }
    relocating_ = !q.measure;
    payload_ = q.payload_kg;
    arm_ = q.arm_id;
    MoveTo({q.z_mm, q.theta_deg, q.x_mm, q.T_mm}, v, a, q.dwell_s);
    relocating_ = false;
  }
}

Timeline::Timeline(const Scenario& s) {
  const Robot& r = s.robot;
  const Program& p = s.program;
  AxisArray v_grid, a_grid;
  ProgramLimits(s, &v_grid, &a_grid);
  if (!p.poses.empty()) {
    BuildPoses(s, v_grid, a_grid);
    return;
  }
  pose_ = {p.z_mm.front(), p.theta_deg.front(), 0.0, p.T_mm.front()};
  std::vector<double> xs;
  for (int k = 0; k < p.x_steps; ++k) xs.push_back(r.x_max_mm * k / (p.x_steps - 1));

  bool first = true;
  for (std::size_t si = 0; si < s.stations.size(); ++si) {
    const Station& st = s.stations[si];
    std::vector<double> thetas;
    for (double th : p.theta_deg)
      if (st.Sees(th)) thetas.push_back(th);
    std::vector<const Sweep*> sweeps;
    for (const Sweep& w : p.sweeps)
      if (st.Sees(w.theta_deg)) {
        // Each sweep runs once: at the first station that sees it.
        bool earlier = false;
        for (std::size_t sj = 0; sj < si; ++sj)
          if (s.stations[sj].Sees(w.theta_deg)) earlier = true;
        if (!earlier) sweeps.push_back(&w);
      }
    if (thetas.empty() && sweeps.empty()) continue;
    station_ = static_cast<int>(si);
    if (!first) {  // relocate the tracker: robot idle, retracted
      relocating_ = true;
      MoveTo(pose_, v_grid, a_grid, p.station_change_s);
      relocating_ = false;
    }
    first = false;
    // Initial dwell at the retracted pose (the tracker locks on).
    MoveTo(pose_, v_grid, a_grid, p.dwell_s);
    for (const Pass& pass : p.passes) {
      payload_ = pass.payload_kg;
      arm_ = pass.arm_id;
      for (double T : p.T_mm)
        for (double th : thetas)
          for (double z : p.z_mm) {
            MoveTo({z, th, 0.0, T}, v_grid, a_grid, p.dwell_s);
            for (std::size_t k = 1; k < xs.size(); ++k) MoveTo({z, th, xs[k], T}, v_grid, a_grid, p.dwell_s);
            for (std::size_t k = xs.size() - 1; k-- > 0;) MoveTo({z, th, xs[k], T}, v_grid, a_grid, p.dwell_s);
          }
    }
    for (const Sweep* w : sweeps) {
      MoveTo({w->z_mm, w->theta_deg, 0.0, w->T_mm}, v_grid, a_grid, p.dwell_s);
      MoveTo({w->z_mm, w->theta_deg, w->x_from_mm, w->T_mm}, v_grid, a_grid, p.dwell_s);
      std::array<double, kNumAxes> vs = v_grid, as = a_grid;
      vs[kAxisX] = w->speed_mm_s;
      as[kAxisX] = w->accel_mm_s2;
      for (int c = 0; c < w->cycles; ++c) {
        MoveTo({w->z_mm, w->theta_deg, w->x_to_mm, w->T_mm}, vs, as, 0.0);
        MoveTo({w->z_mm, w->theta_deg, w->x_from_mm, w->T_mm}, vs, as, c + 1 == w->cycles ? w->dwell_s : 0.0);
      }
      MoveTo({w->z_mm, w->theta_deg, 0.0, w->T_mm}, v_grid, a_grid, p.dwell_s);
    }
  }
}

MotionSample Timeline::At(double t, std::size_t* hint) const noexcept {
  MotionSample m;
  if (segments_.empty()) return m;
  std::size_t i = hint != nullptr ? std::min(*hint, segments_.size() - 1) : 0;
  if (segments_[i].t0_s > t) i = 0;
  if (hint == nullptr || segments_[i].end_s() <= t) {
    // Binary search for the last segment with t0 <= t.
    auto it = std::upper_bound(segments_.begin(), segments_.end(), t,
                               [](double v, const Segment& g) { return v < g.t0_s; });
    i = it == segments_.begin() ? 0 : static_cast<std::size_t>(it - segments_.begin()) - 1;
  }
  if (hint != nullptr) *hint = i;
  const Segment& g = segments_[i];
  const double tau = std::clamp(t - g.t0_s, 0.0, g.move_s + g.dwell_s);
  for (int k = 0; k < kNumAxes; ++k) g.axes[k].At(tau, &m.pos[k], &m.vel[k], &m.acc[k]);
  m.moving = tau < g.move_s;
  if (m.moving) {
    m.since_motion_s = 0.0;
  } else if (g.move_s > 0.0) {
    m.since_motion_s = tau - g.move_s;
  } else {
    m.since_motion_s = t - g.last_motion_end_s;  // a pure dwell
  }
  m.station = g.station;
  m.relocating = g.relocating;
  m.payload_kg = g.payload_kg;
  m.arm_id = g.arm_id;
  m.x_direction = g.x_direction_before;
  const Trapezoid& x = g.axes[kAxisX];
  if (x.p1 != x.p0 && tau > 0.0) m.x_direction = x.p1 > x.p0 ? 1 : -1;
  return m;
}

}  // namespace libfit::sim

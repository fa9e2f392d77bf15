#include "libfit/plan/route.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>

#include "libfit/sim/motion.hpp"

namespace libfit::plan {

namespace {

using sim::AxisArray;
constexpr double kInf = std::numeric_limits<double>::infinity();

AxisArray Axes(const Pose& p) { return {p.z_mm, p.theta_deg, p.x_mm, p.T_mm}; }

struct Motion {
  AxisArray v, a;
  AxisArray overtravel;
  std::array<int, 4> rule;  // per axis: +1 from below, -1 from above, 0 any
  // x step of a revisit: long enough that the controller log (sample rate f)
  // sees the motion, a triangle of >= 4 samples (d >= a (2/f)^2); else the
  // two dwells would merge, the step's ringing inside the second.
  double revisit_step_mm = 0.0;
};

// Where the last move left each axis' direction: +1 up, -1 down, 0 unknown.
using Dirs = std::array<int, 4>;

int Sign(double d) { return d > 0.0 ? 1 : (d < 0.0 ? -1 : 0); }

// The via point before `to` when the direct move from `from` (axis directions
// `dirs` before it) would approach an axis from the wrong side, or would not
// move at all (a revisit of the same pose: the arm steps back and re-approaches,
// so the two dwells are separate measurements); false if none is needed.
bool NeedsVia(const Motion& m, const AxisArray& from, const Dirs& dirs, const AxisArray& to, AxisArray* via) {
  bool need = false;
  *via = to;
  if (from == to) {
    const int rx = m.rule[sim::kAxisX];
    const double x = to[sim::kAxisX], d = m.revisit_step_mm;
    // Away on the side the rule approaches from (not past x = 0), else downward when there is room.
    const int away = rx != 0 ? -rx : (x >= d ? -1 : 1);
    (*via)[sim::kAxisX] = away < 0 ? std::max(0.0, x - d) : x + d;
    return true;
  }
  for (int k = 0; k < 4; ++k) {
    if (m.rule[static_cast<std::size_t>(k)] == 0) continue;
    const int d = Sign(to[static_cast<std::size_t>(k)] - from[static_cast<std::size_t>(k)]);
    const int arrive = d != 0 ? d : dirs[static_cast<std::size_t>(k)];
    if (arrive == m.rule[static_cast<std::size_t>(k)]) continue;
    need = true;
    (*via)[static_cast<std::size_t>(k)] -= m.rule[static_cast<std::size_t>(k)] * m.overtravel[static_cast<std::size_t>(k)];
  }
  return need;
}

double Cost(const Motion& m, const AxisArray& from, const Dirs& dirs, const AxisArray& to) {
  AxisArray via;
  if (!NeedsVia(m, from, dirs, to, &via)) return sim::MoveDuration(from, to, m.v, m.a);
  return sim::MoveDuration(from, via, m.v, m.a) + sim::MoveDuration(via, to, m.v, m.a);
}

// Cost of a tour: start -> t[0] -> ... (no return).
double TourCost(const std::vector<int>& t, const std::vector<double>& c0, const std::vector<std::vector<double>>& c) {
  if (t.empty()) return 0.0;
  double s = c0[static_cast<std::size_t>(t[0])];
  for (std::size_t k = 1; k < t.size(); ++k) s += c[static_cast<std::size_t>(t[k - 1])][static_cast<std::size_t>(t[k])];
  return s;
}

// 2-opt (segment reversal, asymmetric costs by prefix sums) and or-opt
// (moving a run of 1..3) until no move shortens the tour.
void Improve(std::vector<int>* tour, const std::vector<double>& c0, const std::vector<std::vector<double>>& c) {
  std::vector<int>& t = *tour;
  const int n = static_cast<int>(t.size());
  if (n < 3) return;
  auto C = [&](int a, int b) { return a < 0 ? c0[static_cast<std::size_t>(b)] : c[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)]; };
  for (int pass = 0; pass < 50; ++pass) {
    bool better = false;
    // 2-opt: reverse t[i..j].
    std::vector<double> fw(static_cast<std::size_t>(n), 0.0), bw(static_cast<std::size_t>(n), 0.0);
    for (int k = 1; k < n; ++k) {
      fw[static_cast<std::size_t>(k)] = fw[static_cast<std::size_t>(k - 1)] + C(t[static_cast<std::size_t>(k - 1)], t[static_cast<std::size_t>(k)]);
      bw[static_cast<std::size_t>(k)] = bw[static_cast<std::size_t>(k - 1)] + C(t[static_cast<std::size_t>(k)], t[static_cast<std::size_t>(k - 1)]);
    }
    double best = -1e-9;
    int bi = -1, bj = -1;
    for (int i = 0; i < n - 1; ++i) {
      const int prev = i == 0 ? -1 : t[static_cast<std::size_t>(i - 1)];
      for (int j = i + 1; j < n; ++j) {
        const int next = j + 1 < n ? t[static_cast<std::size_t>(j + 1)] : -2;
        const double inner_old = fw[static_cast<std::size_t>(j)] - fw[static_cast<std::size_t>(i)];
        const double inner_new = bw[static_cast<std::size_t>(j)] - bw[static_cast<std::size_t>(i)];
        double d = C(prev, t[static_cast<std::size_t>(j)]) - C(prev, t[static_cast<std::size_t>(i)]) + inner_new - inner_old;
        if (next != -2) d += C(t[static_cast<std::size_t>(i)], next) - C(t[static_cast<std::size_t>(j)], next);
        if (d < best) {
          best = d;
          bi = i;
          bj = j;
        }
      }
    }
    if (bi >= 0) {
      std::reverse(t.begin() + bi, t.begin() + bj + 1);
      better = true;
    }
    // or-opt: move the run t[i..i+len-1] to after position k (k outside the run).
    for (int len = 1; len <= 3 && !better; ++len) {
      double bd = -1e-9;
      int oi = -1, ok = -2;
      for (int i = 0; i + len <= n; ++i) {
        const int prev = i == 0 ? -1 : t[static_cast<std::size_t>(i - 1)];
        const int first = t[static_cast<std::size_t>(i)], last = t[static_cast<std::size_t>(i + len - 1)];
        const int next = i + len < n ? t[static_cast<std::size_t>(i + len)] : -2;
        const double removed = C(prev, first) + (next != -2 ? C(last, next) : 0.0) - (next != -2 ? C(prev, next) : 0.0);
        for (int k = -1; k < n; ++k) {  // insert after t[k] (k = -1: at the start)
          if (k >= i - 1 && k < i + len) continue;
          const int a = k < 0 ? -1 : t[static_cast<std::size_t>(k)];
          const int b = k + 1 < n ? t[static_cast<std::size_t>(k + 1)] : -2;
          const double added = C(a, first) + (b != -2 ? C(last, b) : 0.0) - (b != -2 ? C(a, b) : 0.0);
          const double d = added - removed;
          if (d < bd) {
            bd = d;
            oi = i;
            ok = k;
          }
        }
      }
      if (oi >= 0) {
        std::vector<int> run(t.begin() + oi, t.begin() + oi + len);
        std::vector<int> rest;
        for (int k = 0; k < n; ++k)
          if (k < oi || k >= oi + len) rest.push_back(t[static_cast<std::size_t>(k)]);
        // position of t[ok] in rest
        int at = 0;
        if (ok >= 0) {
          const int anchor = t[static_cast<std::size_t>(ok)];
          at = static_cast<int>(std::find(rest.begin(), rest.end(), anchor) - rest.begin()) + 1;
        }
        rest.insert(rest.begin() + at, run.begin(), run.end());
        t = rest;
        better = true;
      }
    }
    if (!better) break;
  }
}

}  // namespace

Route PlanRoute(const std::vector<Pose>& poses, const PlanRequest& r) {
  const sim::Scenario& s = r.scenario;
  Motion m;
  sim::ProgramLimits(s, &m.v, &m.a);
  m.overtravel = {r.approach.overtravel_mm, r.approach.overtravel_deg, r.approach.overtravel_mm, r.approach.overtravel_mm};
  for (int k = 0; k < 4; ++k) m.rule[static_cast<std::size_t>(k)] = r.approach.direction[k];
  const double period_s = 1.0 / s.program.sample_rate_hz;
  m.revisit_step_mm = std::max({r.approach.overtravel_mm, m.a[sim::kAxisX] * 4.0 * period_s * period_s, 1.0});
  Route out;
  // Groups in execution order: station-major, then load case, the load cases
  // of every second station in reverse, so a station change keeps the load.
  std::vector<std::pair<int, int>> groups;
  for (const Pose& p : poses)
    if (std::find(groups.begin(), groups.end(), std::make_pair(p.station, p.pass)) == groups.end())
      groups.emplace_back(p.station, p.pass);
  std::sort(groups.begin(), groups.end());
  for (std::size_t a = 0, block = 0; a < groups.size(); ++block) {
    std::size_t b = a;
    while (b < groups.size() && groups[b].first == groups[a].first) ++b;
    if (block % 2 == 1) std::reverse(groups.begin() + static_cast<long>(a), groups.begin() + static_cast<long>(b));
    a = b;
  }
  bool started = false;
  AxisArray at{};
  Dirs dirs = {0, 0, -1, 0};  // the program starts retracted, x last moved inward (sim::Timeline)
  int station = -1, pass = -1;
  for (const auto& [gs, gp] : groups) {
    std::vector<int> idx;
    for (int i = 0; i < static_cast<int>(poses.size()); ++i)
      if (poses[static_cast<std::size_t>(i)].station == gs && poses[static_cast<std::size_t>(i)].pass == gp) idx.push_back(i);
    const int n = static_cast<int>(idx.size());
    // Move times: from the group's start (c0) and between its dwells (c).
    // The first group starts retracted at its first dwell's z, theta, T.
    std::vector<double> c0(static_cast<std::size_t>(n));
    std::vector<std::vector<double>> c(static_cast<std::size_t>(n), std::vector<double>(static_cast<std::size_t>(n), 0.0));
    const Dirs settled = {m.rule[0], m.rule[1], m.rule[2], m.rule[3]};
    const bool load_change = started && gp != pass && r.pass_change_s > 0.0;
    for (int a = 0; a < n; ++a) {
      const AxisArray to = Axes(poses[static_cast<std::size_t>(idx[static_cast<std::size_t>(a)])]);
      if (!started) {
        AxisArray from = to;
        from[sim::kAxisX] = 0.0;
        c0[static_cast<std::size_t>(a)] = Cost(m, from, dirs, to);
      } else if (load_change) {
        AxisArray from = at;
        from[sim::kAxisX] = 0.0;
        Dirs d = settled;
        if (at[sim::kAxisX] > 0.0) d[sim::kAxisX] = -1;
        c0[static_cast<std::size_t>(a)] = Cost(m, from, d, to);
      } else {
        c0[static_cast<std::size_t>(a)] = Cost(m, at, dirs, to);
      }
      for (int b = 0; b < n; ++b)
        if (a != b)
          c[static_cast<std::size_t>(a)][static_cast<std::size_t>(b)] =
              Cost(m, to, settled, Axes(poses[static_cast<std::size_t>(idx[static_cast<std::size_t>(b)])]));
    }
    // Starts: nearest neighbour, and sorted by (T, theta, z, x) and (T, theta, x, z).
    std::vector<std::vector<int>> starts;
    {
      std::vector<int> t;
      std::vector<char> used(static_cast<std::size_t>(n), 0);
      int cur = -1;
      for (int k = 0; k < n; ++k) {
        int bj = -1;
        double bc = kInf;
        for (int j = 0; j < n; ++j) {
          if (used[static_cast<std::size_t>(j)]) continue;
          const double cc = cur < 0 ? c0[static_cast<std::size_t>(j)] : c[static_cast<std::size_t>(cur)][static_cast<std::size_t>(j)];
          if (cc < bc) {
            bc = cc;
            bj = j;
          }
        }
        used[static_cast<std::size_t>(bj)] = 1;
        t.push_back(bj);
        cur = bj;
      }
      starts.push_back(t);
    }
    for (int variant = 0; variant < 2; ++variant) {
      std::vector<int> t(static_cast<std::size_t>(n));
      std::iota(t.begin(), t.end(), 0);
      std::sort(t.begin(), t.end(), [&](int a, int b) {
        const Pose& p = poses[static_cast<std::size_t>(idx[static_cast<std::size_t>(a)])];
        const Pose& q = poses[static_cast<std::size_t>(idx[static_cast<std::size_t>(b)])];
        const std::array<double, 4> ka = {p.T_mm, p.theta_deg, variant == 0 ? p.z_mm : p.x_mm, variant == 0 ? p.x_mm : p.z_mm};
        const std::array<double, 4> kb = {q.T_mm, q.theta_deg, variant == 0 ? q.z_mm : q.x_mm, variant == 0 ? q.x_mm : q.z_mm};
        return ka < kb;
      });
      starts.push_back(t);
    }
    std::vector<int> best;
    double best_cost = kInf;
    for (auto& t : starts) {
      Improve(&t, c0, c);
      const double tc = TourCost(t, c0, c);
      if (tc < best_cost) {
        best_cost = tc;
        best = t;
      }
    }
    // Emit the stops, tracking position and axis directions as sim::Timeline does.
    auto emit = [&](const AxisArray& to, double dwell, int pose, bool measure, double* bucket) {
      if (!started) {  // the program starts retracted at the first stop's z, theta, T
        at = to;
        at[sim::kAxisX] = 0.0;
        started = true;
      }
      out.move_s += sim::MoveDuration(at, to, m.v, m.a);
      for (int k = 0; k < 4; ++k) {
        const int d = Sign(to[static_cast<std::size_t>(k)] - at[static_cast<std::size_t>(k)]);
        if (d != 0) dirs[static_cast<std::size_t>(k)] = d;
      }
      at = to;
      sim::Stop st;
      st.z_mm = to[sim::kAxisZ];
      st.theta_deg = to[sim::kAxisTheta];
      st.x_mm = to[sim::kAxisX];
      st.T_mm = to[sim::kAxisT];
      st.dwell_s = dwell;
      st.station = gs;
      st.payload_kg = r.passes[static_cast<std::size_t>(gp)].payload_kg;
      st.arm_id = r.passes[static_cast<std::size_t>(gp)].arm_id;
      st.measure = measure;
      out.stops.push_back(st);
      out.pose_of_stop.push_back(pose);
      *bucket += dwell;
    };
    if (station >= 0 && gs != station) out.station_change_s += s.program.station_change_s;
    if (load_change) {
      AxisArray to = at;
      to[sim::kAxisX] = 0.0;
      emit(to, r.pass_change_s, -1, false, &out.pass_change_s);
    }
    station = gs;
    pass = gp;
    for (int k : best) {
      const Pose& p = poses[static_cast<std::size_t>(idx[static_cast<std::size_t>(k)])];
      const AxisArray to = Axes(p);
      AxisArray from = at, via;
      if (!started) {
        // The tracker locks on before the first move: its first samples
        // (a re-lock, possibly off) are never a dwell of their own.
        from = {to[0], to[1], 0.0, to[3]};
        emit(from, kLockOnS, -1, false, &out.lock_s);
      }
      if (NeedsVia(m, from, dirs, to, &via)) {
        emit(via, 0.0, -1, true, &out.dwell_s);
        ++out.via_points;
      }
      out.poses.push_back(p);
      emit(to, p.dwell_s, static_cast<int>(out.poses.size()) - 1, true, &out.dwell_s);
    }
  }
  return out;
}

std::string ApproachLabel(const Route& route, std::size_t k, const Approach& a) {
  const sim::Stop& st = route.stops[k];
  if (!st.measure) return "wait";
  if (route.pose_of_stop[k] < 0) return "via";
  static const char* names[4] = {"z", "theta", "x", "T"};
  std::string s;
  for (int i : {2, 0, 1, 3}) {
    if (a.direction[i] == 0) continue;
    if (!s.empty()) s += ' ';
    s += std::string(names[i]) + (a.direction[i] > 0 ? "+" : "-");
  }
  return s.empty() ? "-" : s;
}

}  // namespace libfit::plan

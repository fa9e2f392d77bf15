#include "libfit/prep/merge.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <random>
#include <stdexcept>
#include <vector>

#include <Eigen/Dense>
#include <unsupported/Eigen/FFT>

#include "libfit/prep/derived.hpp"
#include "libfit/io/error.hpp"
#include "libfit/model/kinematics.hpp"

namespace libfit::prep {

using io::Log;
using io::Channel;
using io::InputError;
using io::kTimeOriginKey;
bool MergeOptions::IsValid(std::string* error) const {
  auto bad = [error](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (std::isinf(offset_s)) return bad("MergeOptions::offset_s must be finite or NaN");
  if (std::isnan(offset_min_s) || std::isnan(offset_max_s) || !(offset_min_s < offset_max_s))
    return bad("MergeOptions: need offset_min_s < offset_max_s");
  if (!(min_overlap > 0 && min_overlap <= 1)) return bad("MergeOptions::min_overlap must be in (0, 1]");
  if (!(min_correlation >= -1 && min_correlation < 1)) return bad("MergeOptions::min_correlation must be in [-1, 1)");
  if (!(grid_dt_s >= 0) || !std::isfinite(grid_dt_s)) return bad("MergeOptions::grid_dt_s must be finite and >= 0");
  if (!(gap_factor > 1) || !std::isfinite(gap_factor)) return bad("MergeOptions::gap_factor must be finite and > 1");
  if (!std::isfinite(r0_mm) || !std::isfinite(e_mm)) return bad("MergeOptions: r0_mm, e_mm must be finite");
  if (bootstrap_blocks < 2) return bad("MergeOptions::bootstrap_blocks must be >= 2");
  if (bootstrap_samples < 10) return bad("MergeOptions::bootstrap_samples must be >= 10");
  return true;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void CheckInputs(const Log& tr, const Log& ct, const MergeOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  if (tr.size() < 2 || tr.X_mm.size() != tr.size() || tr.Y_mm.size() != tr.size() || tr.Z_mm.size() != tr.size() ||
      tr.valid.size() != tr.size() || tr.station.size() != tr.size())
    throw InputError(tr.path, 0, 0, "not a tracker log (needs t_s, X_mm, Y_mm, Z_mm and at least 2 rows)");
  if (ct.size() < 2 || ct.Find("z_mm") == nullptr || ct.Find("theta_deg") == nullptr || ct.Find("x_mm") == nullptr ||
      ct.Find("T_mm") == nullptr)
    throw InputError(ct.path, 0, 0, "not a controller log (needs t_s, z_mm, theta_deg, x_mm and at least 2 rows)");
}

// Controller reflector positions (docs/model.md, sag ignored), mm.
struct Path {
  std::vector<double> t, x, y, z;
};

Path ControllerPath(const Log& c, double r0_mm, double e_mm) {
  Path p;
  p.t = c.t_s;
  const std::vector<double> th = UnwrapDeg(c.theta_deg);
  const std::size_t n = c.size();
  p.x.resize(n), p.y.resize(n), p.z.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double a = th[i] * M_PI / 180.0;
    double P[3];
    model::ReflectorPosition(c.T_mm[i], c.x_mm[i], std::cos(a), std::sin(a), c.z_mm[i], r0_mm, e_mm, 0.0, P);
    p.x[i] = P[0], p.y[i] = P[1], p.z[i] = P[2];
  }
  return p;
}

// Raw controller axes as a "path" (x = x_mm, y = theta_rad, z = z_mm) plus T_mm.
struct Axes {
  Path xyz;  // x: x_mm, y: theta (rad, unwrapped), z: z_mm
  Path tt;   // x: T_mm
};

Axes ControllerAxes(const Log& c) {
  Axes a;
  a.xyz.t = a.tt.t = c.t_s;
  a.xyz.x = c.x_mm;
  a.xyz.y = UnwrapDeg(c.theta_deg);
  for (double& v : a.xyz.y) v *= M_PI / 180.0;
  a.xyz.z = c.z_mm;
  a.tt.x = c.T_mm;
  a.tt.y.assign(c.size(), 0.0);
  a.tt.z.assign(c.size(), 0.0);
  return a;
}

// Cubic Hermite interpolation (finite-difference tangents) of the controller
// path at non-decreasing query times: C1, so a controller logging slower than
// the tracker still gives a smooth speed (linear would give a staircase).
class PathCursor {
 public:
  explicit PathCursor(const Path& p) : p_(p) {}
  bool At(double q, double* out) {
    const std::size_t n = p_.t.size();
    if (!(q >= p_.t.front() && q <= p_.t.back())) return false;
    while (j_ + 1 < n - 1 && p_.t[j_ + 1] <= q) ++j_;
    while (j_ > 0 && p_.t[j_] > q) --j_;
    const double t0 = p_.t[j_], t1 = p_.t[j_ + 1], h = t1 - t0;
    const std::vector<double>* v[3] = {&p_.x, &p_.y, &p_.z};
    if (!(h > 0)) {
      for (int k = 0; k < 3; ++k) out[k] = (*v[k])[j_];
      return true;
    }
    const double s = (q - t0) / h, s2 = s * s, s3 = s2 * s;
    const double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    for (int k = 0; k < 3; ++k) {
      const std::vector<double>& y = *v[k];
      out[k] = h00 * y[j_] + h01 * y[j_ + 1] + h * (h10 * Tangent(y, j_) + h11 * Tangent(y, j_ + 1));
    }
    return true;
  }

 private:
  double Tangent(const std::vector<double>& y, std::size_t j) const {
    const std::size_t n = p_.t.size();
    const std::size_t a = j > 0 ? j - 1 : 0, b = j + 1 < n ? j + 1 : n - 1;
    const double dt = p_.t[b] - p_.t[a];
    return dt > 0 ? (y[b] - y[a]) / dt : 0.0;
  }
  const Path& p_;
  std::size_t j_ = 0;
};

// A tracker interval [t0, t1] inside continuous measurement, with its mean
// reflector speed (mm/s), median-filtered over 5 neighbours against outliers.
struct Interval {
  double t0, t1, speed;
};

std::vector<Interval> TrackerIntervals(const Log& tr, double gap, std::size_t* gaps) {
  std::vector<Interval> iv;
  std::vector<std::size_t> run_start{0};
  *gaps = 0;
  bool in_run = false;
  for (std::size_t i = 1; i < tr.size(); ++i) {
    const double dt = tr.t_s[i] - tr.t_s[i - 1];
    const bool ok = tr.measured(i - 1) && tr.measured(i) && tr.station[i] == tr.station[i - 1] && dt <= gap;
    if (!ok) {
      if (in_run) ++*gaps;
      in_run = false;
      continue;
    }
    if (dt <= 0) continue;  // repeated time: no speed, run continues
    if (!in_run) run_start.push_back(iv.size());
    in_run = true;
    const double dx = tr.X_mm[i] - tr.X_mm[i - 1], dy = tr.Y_mm[i] - tr.Y_mm[i - 1],
                 dz = tr.Z_mm[i] - tr.Z_mm[i - 1];
    iv.push_back({tr.t_s[i - 1], tr.t_s[i], std::sqrt(dx * dx + dy * dy + dz * dz) / dt});
  }
  run_start.push_back(iv.size());
  // 5-point median inside each run (runs shorter than 5 are left as they are).
  std::vector<double> filtered(iv.size());
  for (std::size_t r = 0; r + 1 < run_start.size(); ++r) {
    const std::size_t a = run_start[r], b = run_start[r + 1];
    for (std::size_t k = a; k < b; ++k) {
      if (b - a < 5) {
        filtered[k] = iv[k].speed;
        continue;
      }
      std::size_t lo = k < a + 2 ? a : k - 2;
      if (lo + 5 > b) lo = b - 5;
      double w[5];
      for (int m = 0; m < 5; ++m) w[m] = iv[lo + static_cast<std::size_t>(m)].speed;
      std::nth_element(w, w + 2, w + 5);
      filtered[k] = w[2];
    }
  }
  for (std::size_t k = 0; k < iv.size(); ++k) iv[k].speed = filtered[k];
  return iv;
}

struct Sums {
  double n = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0;
  void Add(double x, double y) {
    n += 1, sx += x, sy += y, sxx += x * x, syy += y * y, sxy += x * y;
  }
  void Add(const Sums& o, double w) {
    n += w * o.n, sx += w * o.sx, sy += w * o.sy, sxx += w * o.sxx, syy += w * o.syy, sxy += w * o.sxy;
  }
  double Pearson() const {
    if (n < 3) return -2;
    const double vx = sxx - sx * sx / n, vy = syy - sy * sy / n, cxy = sxy - sx * sy / n;
    if (!(vx > 0) || !(vy > 0)) return -2;
    return cxy / std::sqrt(vx * vy);
  }
};

// Least-squares fit of the reflector offsets r0, e (mm) that make the
// controller's Cartesian speed match the tracker's at `offset`: with
// A = x', B = (r0 + x) theta', C = e theta' the planar speed squared is
//   T'^2 + (A - C)^2 + B^2 + 2 T' ((A - C) cos - B sin)
// = f0 + r0 g1 + (r0^2 + e^2) g2 + e g3, linear in (r0, r0^2 + e^2, e); an
// intercept absorbs the tracker noise bias. False if theta hardly moves.
bool FitReflectorOffsets(const std::vector<Interval>& iv, const Axes& ax, double offset, double* r0, double* e) {
  PathCursor ca(ax.xyz), ct(ax.tt);
  Eigen::Matrix4d N = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  double a0[3], a1[3], T0[3], T1[3];
  std::size_t used = 0;
  for (const Interval& v : iv) {
    if (!ca.At(v.t0 + offset, a0) || !ca.At(v.t1 + offset, a1) || !ct.At(v.t0 + offset, T0) ||
        !ct.At(v.t1 + offset, T1))
      continue;
    const double dt = v.t1 - v.t0;
    const double dx = (a1[0] - a0[0]) / dt, dth = (a1[1] - a0[1]) / dt, dz = (a1[2] - a0[2]) / dt;
    const double dT = (T1[0] - T0[0]) / dt;
    const double x = 0.5 * (a0[0] + a1[0]), th = 0.5 * (a0[1] + a1[1]);
    const double c = std::cos(th), sn = std::sin(th);
    const double f0 = dT * dT + dx * dx + x * x * dth * dth + dz * dz + 2 * dT * dx * c - 2 * dT * x * dth * sn;
    const Eigen::Vector4d g(2 * x * dth * dth - 2 * dT * dth * sn, dth * dth, -2 * dx * dth - 2 * dT * dth * c, 1.0);
    const double y = v.speed * v.speed - f0;
    rhs += g * y;
    N += g * g.transpose();
    ++used;
  }
  if (used < 20 || !(N(1, 1) > 0)) return false;
  // Normal equations, full-pivot LU: refused when a pivot falls below 1e-12 of
  // the largest (theta, x or T never vary enough to separate the terms).
  Eigen::FullPivLU<Eigen::Matrix4d> lu(N);
  lu.setThreshold(1e-12);
  if (!lu.isInvertible()) return false;
  const Eigen::Vector4d sol = lu.solve(rhs);
  if (!std::isfinite(sol[0]) || !std::isfinite(sol[2])) return false;
  *r0 = sol[0];
  *e = sol[2];
  return true;
}

// Per-block correlation sums of tracker interval speed vs controller speed
// over the same interval shifted by `offset`.
std::vector<Sums> BlockSums(const std::vector<Interval>& iv, const Path& path, double offset,
                            const std::vector<std::size_t>& block_start) {
  std::vector<Sums> s(block_start.size() - 1);
  PathCursor c(path);
  double p0[3], p1[3];
  for (std::size_t b = 0; b + 1 < block_start.size(); ++b)
    for (std::size_t k = block_start[b]; k < block_start[b + 1]; ++k) {
      const Interval& v = iv[k];
      if (!c.At(v.t0 + offset, p0) || !c.At(v.t1 + offset, p1)) continue;
      const double dx = p1[0] - p0[0], dy = p1[1] - p0[1], dz = p1[2] - p0[2];
      s[b].Add(v.speed, std::sqrt(dx * dx + dy * dy + dz * dz) / (v.t1 - v.t0));
    }
  return s;
}

// Peak of samples y[j] at x0 + j*h: argmax refined by a parabola through 3 points.
double ParabolicPeak(const std::vector<double>& y, double x0, double h, std::size_t* argmax) {
  std::size_t k = 0;
  for (std::size_t j = 1; j < y.size(); ++j)
    if (y[j] > y[k]) k = j;
  *argmax = k;
  double d = 0;
  if (k > 0 && k + 1 < y.size()) {
    const double a = y[k - 1], b = y[k], c = y[k + 1];
    const double den = a - 2 * b + c;
    if (den < 0) d = std::clamp(0.5 * (a - c) / den, -0.5, 0.5);
  }
  return x0 + (static_cast<double>(k) + d) * h;
}

// Coarse offset: cross-correlation of the two speed signals on a uniform
// grid (FFT), normalised by the energies of the whole signals, not of the
// overlap: a stop-and-go program repeats itself, and a partial overlap of two
// repetitions must not beat the full overlap of the true offset.
// `ambiguity`: best score farther than 1 s from the peak / peak score.
double CoarseOffset(const std::vector<Interval>& iv, const Path& path, double dt, const MergeOptions& o,
                    const std::string& ct_name, double* ambiguity) {
  const double tau0 = iv.front().t0, t0 = path.t.front();
  const auto na = static_cast<std::size_t>(std::floor((iv.back().t1 - tau0) / dt)) + 1;
  const auto nb = static_cast<std::size_t>(std::floor((path.t.back() - t0) / dt)) + 1;
  std::vector<double> a(na, 0.0), ma(na, 0.0), b(nb, 0.0), mb(nb, 0.0);
  for (std::size_t g = 0, k = 0; g < na; ++g) {
    const double tg = tau0 + static_cast<double>(g) * dt;
    while (k < iv.size() && iv[k].t1 < tg) ++k;
    if (k < iv.size() && iv[k].t0 <= tg) a[g] = iv[k].speed, ma[g] = 1;
  }
  PathCursor cur(path);
  double p0[3], p1[3];
  for (std::size_t h = 0; h < nb; ++h) {
    const double th = t0 + static_cast<double>(h) * dt;
    if (cur.At(th - 0.5 * dt, p0) && cur.At(th + 0.5 * dt, p1)) {
      const double dx = p1[0] - p0[0], dy = p1[1] - p0[1], dz = p1[2] - p0[2];
      b[h] = std::sqrt(dx * dx + dy * dy + dz * dz) / dt, mb[h] = 1;
    }
  }
  auto demean = [](std::vector<double>& v, const std::vector<double>& m) {
    double s = 0, n = 0;
    for (std::size_t i = 0; i < v.size(); ++i) s += v[i] * m[i], n += m[i];
    const double mean = n > 0 ? s / n : 0;
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = (v[i] - mean) * m[i];
    return n;
  };
  const double count_a = demean(a, ma), count_b = demean(b, mb);
  std::size_t m = 1;
  while (m < na + nb) m <<= 1;
  using C = std::vector<std::complex<double>>;
  Eigen::FFT<double> fft;  // full spectrum; inv scales by 1/m
  auto fwd = [m, &fft](const std::vector<double>& v) {
    std::vector<double> padded(m, 0.0);
    std::copy(v.begin(), v.end(), padded.begin());
    C f;
    fft.fwd(f, padded);
    return f;
  };
  // corr[k] = sum_g u[g] w[g + k]  via conj(U) W.
  auto corr = [m, &fft](const C& u, const C& w) {
    C f(m), out;
    for (std::size_t i = 0; i < m; ++i) f[i] = std::conj(u[i]) * w[i];
    fft.inv(out, f);
    return out;
  };
  double ea = 0, eb = 0;
  for (double v : a) ea += v * v;
  for (double v : b) eb += v * v;
  if (!(ea > 0) || !(eb > 0))
    throw InputError(ct_name, 0, 0, "cannot estimate the clock offset: no motion in one of the logs");
  const C A = fwd(a), MA = fwd(ma), B = fwd(b), MB = fwd(mb);
  const C num = corr(A, B), ov = corr(MA, MB);
  const double need = o.min_overlap * std::min(count_a, count_b);
  const double norm = 1.0 / std::sqrt(ea * eb);
  std::vector<std::pair<double, double>> scores;  // (offset, score)
  double best = -2, best_off = kNaN;
  for (long k = -static_cast<long>(na) + 1; k < static_cast<long>(nb); ++k) {
    const std::size_t idx = k >= 0 ? static_cast<std::size_t>(k) : m - static_cast<std::size_t>(-k);
    const double off = t0 - tau0 + static_cast<double>(k) * dt;
    if (off < o.offset_min_s || off > o.offset_max_s) continue;
    if (ov[idx].real() < need) continue;
    const double r = num[idx].real() * norm;
    scores.push_back({off, r});
    if (r > best) best = r, best_off = off;
  }
  if (std::isnan(best_off) || !(best > 0))
    throw InputError(ct_name, 0, 0, "cannot estimate the clock offset: the logs' motion does not overlap enough");
  double second = 0;
  for (const auto& [off, r] : scores)
    if (std::abs(off - best_off) > std::max(1.0, 3 * dt)) second = std::max(second, r);
  *ambiguity = second / best;
  return best_off;
}

}  // namespace

double EstimateClockOffset(const Log& tracker, const Log& controller, const MergeOptions& o, MergeSummary* summary) {
  CheckInputs(tracker, controller, o);
  MergeSummary s;
  s.tracker_rows = tracker.size();
  s.controller_rows = controller.size();
  const TimeBase tb = EstimateTimeBase(tracker.t_s, o.gap_factor);
  s.tracker_period_s = tb.period_s;
  s.controller_period_s = EstimateTimeBase(controller.t_s, o.gap_factor).period_s;
  if (!(s.tracker_period_s > 0) || !(s.controller_period_s > 0))
    throw InputError(tracker.path, 0, 0, "cannot estimate the clock offset: a log has no time steps");
  std::vector<Interval> iv = TrackerIntervals(tracker, tb.gap_s, &s.tracker_gaps);
  if (iv.size() < 10)
    throw InputError(tracker.path, 0, 0, "cannot estimate the clock offset: fewer than 10 continuous tracker steps");
  Path path = ControllerPath(controller, o.r0_mm, o.e_mm);

  const double dt = o.grid_dt_s > 0 ? o.grid_dt_s : s.tracker_period_s;
  // Keep the FFT grids at most 2^19 points (memory): coarser grid, refined below.
  const double span = std::max(iv.back().t1 - iv.front().t0, path.t.back() - path.t.front());
  const double dt_c = std::max(dt, span / double(1 << 19));
  double center = CoarseOffset(iv, path, dt_c, o, controller.path, &s.ambiguity);

  // Blocks for the bootstrap: contiguous stretches of equal interval count.
  const std::size_t nb = std::min<std::size_t>(static_cast<std::size_t>(o.bootstrap_blocks), iv.size() / 5);
  std::vector<std::size_t> block_start;
  for (std::size_t b = 0; b <= nb; ++b) block_start.push_back(b * iv.size() / nb);

  // Coarse-to-fine over continuous offsets: 31 points over +-1.5 steps,
  // ending at a step of dt/10.
  const int half = 15;
  double step = 0;
  std::vector<std::vector<Sums>> grid;  // [offset][block]
  double x0 = 0;
  auto refine = [&](double width) {
    for (int level = 0; level < 12; ++level) {
      step = std::max(width / half, dt / 10);
      grid.clear();
      std::vector<double> r;
      x0 = center - half * step;
      for (int j = 0; j <= 2 * half; ++j) {
        grid.push_back(BlockSums(iv, path, x0 + j * step, block_start));
        Sums tot;
        for (const Sums& b : grid.back()) tot.Add(b, 1.0);
        r.push_back(tot.Pearson());
      }
      std::size_t k = 0;
      const double peak = ParabolicPeak(r, x0, step, &k);
      const bool edge = k == 0 || k == r.size() - 1;
      center = std::clamp(peak, o.offset_min_s, o.offset_max_s);
      if (edge) continue;  // the peak is beyond this window: recentre, same step
      if (step <= dt / 10 * (1 + 1e-9)) break;
      width = 1.5 * step;
    }
  };
  refine(1.5 * dt_c);
  // The nominal r0, e bias the speed shape of rotations: fit them at the
  // estimate and refine again (twice: the fit and the offset interact weakly).
  s.r0_mm = o.r0_mm, s.e_mm = o.e_mm;
  const Axes axes = ControllerAxes(controller);
  auto correlation = [&](const Path& p, double offset) {
    Sums tot;
    for (const Sums& b : BlockSums(iv, p, offset, block_start)) tot.Add(b, 1.0);
    return tot.Pearson();
  };
  for (int pass = 0; pass < 2; ++pass) {
    double r0 = 0, e = 0;
    if (!FitReflectorOffsets(iv, axes, center, &r0, &e)) break;
    Path fitted = ControllerPath(controller, r0, e);
    if (!(correlation(fitted, center) >= correlation(path, center))) break;  // ill-conditioned fit: keep
    s.r0_mm = r0, s.e_mm = e, s.offsets_fitted = true;
    path = std::move(fitted);
    refine(3 * dt);
  }
  s.estimated = true;
  s.offset_s = center;
  s.correlation = correlation(path, center);
  // Block bootstrap: resample the blocks, re-find the peak on the final grid.
  std::mt19937_64 rng(o.seed);
  std::uniform_int_distribution<std::size_t> pick(0, nb - 1);
  std::vector<double> w(nb), r(grid.size()), peaks;
  for (int rep = 0; rep < o.bootstrap_samples; ++rep) {
    std::fill(w.begin(), w.end(), 0.0);
    for (std::size_t b = 0; b < nb; ++b) w[pick(rng)] += 1;
    for (std::size_t j = 0; j < grid.size(); ++j) {
      Sums tot;
      for (std::size_t b = 0; b < nb; ++b) tot.Add(grid[j][b], w[b]);
      r[j] = tot.Pearson();
    }
    std::size_t k = 0;
    peaks.push_back(ParabolicPeak(r, x0, step, &k));
  }
  double mean = 0, var = 0;
  for (double p : peaks) mean += p;
  mean /= static_cast<double>(peaks.size());
  for (double p : peaks) var += (p - mean) * (p - mean);
  s.offset_sigma_s = std::sqrt(var / static_cast<double>(peaks.size() - 1));
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "clock offset %.6f s +- %.6f s (correlation %.3f, ambiguity %.2f, %zu tracker steps)", s.offset_s,
                s.offset_sigma_s, s.correlation, s.ambiguity, iv.size());
  s.message = buf;
  if (!(s.correlation >= o.min_correlation)) {
    std::snprintf(buf, sizeof buf,
                  "cannot estimate the clock offset reliably: peak correlation %.3f < %.3f (no common motion?)",
                  s.correlation, o.min_correlation);
    throw InputError(controller.path, 0, 0, buf);
  }
  if (summary) *summary = s;
  return s.offset_s;
}

Log MergeLogs(const Log& tracker, const Log& controller, const MergeOptions& o, MergeSummary* summary) {
  CheckInputs(tracker, controller, o);
  MergeSummary s;
  if (o.points && std::isnan(o.offset_s))
    throw std::invalid_argument("MergeOptions: point mode needs offset_s (EstimatePointClockOffset)");
  if (std::isnan(o.offset_s)) {
    EstimateClockOffset(tracker, controller, o, &s);
  } else {
    s.offset_s = o.offset_s;
    s.tracker_rows = tracker.size();
    s.controller_rows = controller.size();
    s.controller_period_s = EstimateTimeBase(controller.t_s, o.gap_factor).period_s;
    s.message = "clock offset given";
  }
  // Gaps as the classifier sees them (time_base.hpp): rounded stamps are no gap.
  const TimeBase tb = EstimateTimeBase(tracker.t_s, o.gap_factor);
  s.tracker_period_s = tb.period_s;
  if (!s.estimated) TrackerIntervals(tracker, tb.gap_s, &s.tracker_gaps);
  const double gap = tb.gap_s;

  Log out = controller;
  out.derived.clear();
  for (const Channel& c : controller.extra)
    if (c.name == "X_mm" || c.name == "Y_mm" || c.name == "Z_mm" || c.name == "valid" || c.name == "station")
      throw InputError(controller.path, 0, 0, "column '" + c.name + "' belongs in the tracker log");
  for (const Channel& c : tracker.extra)
    if (controller.Find(c.name) != nullptr)
      throw InputError(tracker.path, 0, 0, "channel '" + c.name + "' is in both the tracker and the controller log");
  for (const auto& [key, v] : tracker.metadata) {
    // The tracker's time origin is of its clock, not the controller's.
    const std::string k = key == kTimeOriginKey ? std::string("tracker_") + key : key;
    auto it = out.metadata.find(k);
    if (it != out.metadata.end() && it->second != v)
      throw InputError(tracker.path, 0, 0,
                       "metadata '" + k + "' is '" + v + "' here but '" + it->second + "' in " + controller.path);
    out.metadata[k] = v;
  }
  const std::size_t n = controller.size();
  out.X_mm.assign(n, kNaN), out.Y_mm.assign(n, kNaN), out.Z_mm.assign(n, kNaN);
  out.valid.assign(n, 0);
  out.station.assign(n, 0);
  out.has_valid = true;
  out.has_station = tracker.has_station;
  for (const char* h : {"X_mm", "Y_mm", "Z_mm", "valid"}) out.header.emplace_back(h);
  if (tracker.has_station) out.header.emplace_back("station");
  const std::size_t first_extra = out.extra.size();
  for (const Channel& c : tracker.extra) {
    out.extra.push_back(Channel{c.name, std::vector<double>(n, kNaN)});
    out.header.push_back(c.name);
  }

  // Both sorted: one forward pass. i = last tracker row with t <= tau.
  const std::vector<double>& tt = tracker.t_s;
  const std::size_t m = tracker.size();
  std::size_t i = 0;
  for (std::size_t j = 0; j < n; ++j) {
    const double tau = controller.t_s[j] - s.offset_s;
    while (i + 1 < m && tt[i + 1] <= tau) ++i;
    // Tracker extras: linear between the bracketing rows, held at the ends.
    for (std::size_t e = 0; e < tracker.extra.size(); ++e) {
      const std::vector<double>& v = tracker.extra[e].values;
      double val;
      if (tau <= tt[0]) val = v[0];
      else if (i + 1 >= m) val = v[m - 1];
      else {
        const double w = tt[i + 1] > tt[i] ? (tau - tt[i]) / (tt[i + 1] - tt[i]) : 0.0;
        val = v[i] + w * (v[i + 1] - v[i]);
      }
      out.extra[first_extra + e].values[j] = val;
    }
    if (tau < tt[0] || tau > tt[m - 1]) {
      ++s.missing_outside;
      continue;
    }
    if (o.points) continue;  // placed below
    std::size_t a = i, b = i;
    double w = 0;
    if (tt[i] == tau) {
      if (!tracker.measured(i)) {
        ++s.missing_gap;
        continue;
      }
    } else {
      b = i + 1;  // tt[i] < tau < tt[i + 1]
      if (b >= m || !tracker.measured(a) || !tracker.measured(b) || tracker.station[a] != tracker.station[b] ||
          tt[b] - tt[a] > gap) {
        ++s.missing_gap;
        continue;
      }
      w = (tau - tt[a]) / (tt[b] - tt[a]);
    }
    out.X_mm[j] = tracker.X_mm[a] + w * (tracker.X_mm[b] - tracker.X_mm[a]);
    out.Y_mm[j] = tracker.Y_mm[a] + w * (tracker.Y_mm[b] - tracker.Y_mm[a]);
    out.Z_mm[j] = tracker.Z_mm[a] + w * (tracker.Z_mm[b] - tracker.Z_mm[a]);
    out.valid[j] = 1;
    out.station[j] = tracker.station[a];
    ++s.interpolated;
  }
  if (o.points) {
    // Each measured point to the nearest controller row within one controller period.
    s.point_mode = true;
    const double tol = s.controller_period_s > 0 ? s.controller_period_s : 0.0;
    const std::vector<double>& tc = controller.t_s;
    for (std::size_t k = 0; k < m; ++k) {
      if (!tracker.measured(k)) continue;
      ++s.points;
      const double t = tt[k] + s.offset_s;
      auto it = std::lower_bound(tc.begin(), tc.end(), t);
      std::size_t j = static_cast<std::size_t>(it - tc.begin());
      if (j == n || (j > 0 && t - tc[j - 1] <= tc[j] - t)) j = j == 0 ? 0 : j - 1;
      if (!(std::abs(tc[j] - t) <= tol)) {
        ++s.points_unmatched;
        continue;
      }
      if (out.valid[j]) {
        ++s.points_duplicate;
        continue;
      }
      out.X_mm[j] = tracker.X_mm[k], out.Y_mm[j] = tracker.Y_mm[k], out.Z_mm[j] = tracker.Z_mm[k];
      for (std::size_t e = 0; e < tracker.extra.size(); ++e)  // the point's own channels (u_mm, ...)
        out.extra[first_extra + e].values[j] = tracker.extra[e].values[k];
      out.valid[j] = 1;
      out.station[j] = tracker.station[k];
      ++s.interpolated;
    }
    s.missing_outside = s.missing_gap = 0;
    for (std::size_t j = 0; j < n; ++j) {
      if (out.valid[j]) continue;
      const double tau = tc[j] - s.offset_s;
      ++(tau < tt[0] || tau > tt[m - 1] ? s.missing_outside : s.missing_gap);
    }
  }
  s.rows = n;
  char buf[64];
  out.metadata["tracker_file"] = tracker.path;
  if (o.points) out.metadata["tracker_sampling"] = "points";
  if (!tracker.sha256.empty()) out.metadata["tracker_sha256"] = tracker.sha256;
  std::snprintf(buf, sizeof buf, "%.9g", s.offset_s);
  out.metadata["clock_offset_s"] = buf;
  std::snprintf(buf, sizeof buf, "%.3g", s.offset_sigma_s);
  out.metadata["clock_offset_sigma_s"] = buf;
  if (summary) *summary = s;
  return out;
}

}  // namespace libfit::prep

#include "libfit/fit/problem.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string_view>
#include <tuple>
#include <unordered_map>

#include "libfit/io/channel_levels.hpp"
#include "libfit/io/error.hpp"
#include "libfit/model/basis.hpp"

namespace libfit::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Median(std::vector<double>& v) {
  if (v.empty()) return kNaN;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  double hi = v[m];
  if (v.size() % 2 == 1) return hi;
  const double lo = *std::max_element(v.begin(), v.begin() + static_cast<long>(m));
  return 0.5 * (lo + hi);
}

double ParseMeta(const io::Log& log, const std::string& key) {
  auto it = log.metadata.find(key);
  if (it == log.metadata.end()) return 0.0;
  try {
    return std::stod(it->second);
  } catch (...) {
    throw io::InputError(log.path, 0, 0, "metadata '" + key + "' is not a number: '" + it->second + "'");
  }
}

}  // namespace

bool GroupingOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(pose_tol_mm > 0.0)) return fail("pose_tol_mm must be > 0");
  if (!(theta_tol_deg > 0.0)) return fail("theta_tol_deg must be > 0");
  if (min_samples < 1) return fail("min_samples must be >= 1");
  if (split_integer_levels < 0) return fail("split_integer_levels must be >= 0");
  if (!(trim_k > 1.0)) return fail("trim_k must be > 1");
  if (!(sigma_min_mm > 0.0)) return fail("sigma_min_mm must be > 0");
  if (!(pose_key_tol_mm > 0.0) || !(pose_key_tol_deg > 0.0)) return fail("pose key tolerances must be > 0");
  return true;
}

int FitProblem::FindChannel(const std::string& name) const noexcept {
  for (std::size_t i = 0; i < channel_names.size(); ++i)
    if (channel_names[i] == name) return static_cast<int>(i);
  return -1;
}

FitProblem MakeFitProblem(const std::vector<io::Log>& logs,
                          const std::vector<std::vector<io::SampleClass>>& classes,
                          const GroupingOptions& options, double x_max_mm, double z_max_mm) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("GroupingOptions: " + why);
  if (logs.empty()) throw io::InputError("", 0, 0, "no log given");
  FitProblem p;
  p.channel_names = {"t_s", "z_mm", "x_mm", "theta_deg", "T_mm", "comp_mm", "station"};
  constexpr int kFixed = 7;
  std::unordered_map<std::string, int> channel_index;  // by name: a log of 10^5 columns stays linear
  for (int c = 0; c < kFixed; ++c) channel_index.emplace(p.channel_names[static_cast<std::size_t>(c)], c);
  for (const auto& log : logs) {
    for (const auto* list : {&log.extra, &log.derived})
      for (const auto& ch : *list)
        if (channel_index.emplace(ch.name, static_cast<int>(p.channel_names.size())).second)
          p.channel_names.push_back(ch.name);
  }
  const std::size_t nc = p.channel_names.size();

  double data_x_max = 0.0, data_z_max = 0.0, meta_x = 0.0, meta_z = 0.0;
  struct Source {
    std::string path;
    long line = 0;
  } meta_x_src, meta_z_src, data_x_src, data_z_src;  // where each maximum comes from
  std::vector<double> pooled_std[3];  // per-sample std of groups with >= 3 samples
  std::vector<std::vector<double>> group_ch;
  std::vector<double> group_std[3];
  std::vector<double> group_u[3];  // rms of the instrument's per-sample uncertainty (NaN: none)

  for (std::size_t li = 0; li < logs.size(); ++li) {
    const io::Log& log = logs[li];
    const int session = static_cast<int>(p.sessions.size());
    p.sessions.push_back(log.path.empty() ? ("log" + std::to_string(li + 1)) : log.path);
    auto meta = [&](const char* key, double* m, Source* src) {
      const double v = ParseMeta(log, key);
      if (!(v > *m)) return;
      *m = v;
      const auto it = log.metadata_line.find(key);
      *src = {log.path, it == log.metadata_line.end() ? 0 : it->second};
    };
    meta("x_max_mm", &meta_x, &meta_x_src);
    meta("z_max_mm", &meta_z, &meta_z_src);
    const std::size_t n = log.size();
    p.counts.total += n;
    const std::vector<io::SampleClass>* cls = li < classes.size() && !classes[li].empty() ? &classes[li] : nullptr;
    if (cls && cls->size() != n)
      throw std::invalid_argument("MakeFitProblem: classes of " + log.path + " do not match its rows");

    // Channel column pointers for this log.
    std::vector<const std::vector<double>*> cols(nc, nullptr);
    std::unordered_map<std::string_view, const std::vector<double>*> by_name;  // Log::Find's order: extra, derived
    for (const auto* list : {&log.extra, &log.derived})
      for (const auto& ch : *list) by_name.emplace(ch.name, ch.values.size() == n ? &ch.values : nullptr);
    for (std::size_t c = kFixed; c < nc; ++c) {
      const auto it = by_name.find(p.channel_names[c]);
      cols[c] = it != by_name.end() ? it->second : log.Find(p.channel_names[c]);
    }
    std::vector<int> split_cols;
    std::vector<int> state_cols;  // integer states (of split_cols): another level is >= 1 away
    for (const auto& name : options.split_channels) {
      const int c = p.FindChannel(name);
      if (c >= kFixed) split_cols.push_back(c);
    }
    if (options.split_integer_levels > 0)
      for (const auto& ch : log.extra) {
        const int c = p.FindChannel(ch.name);
        if (c < kFixed || ch.values.size() != n ||
            std::find(split_cols.begin(), split_cols.end(), c) != split_cols.end())
          continue;
        const io::LevelCount lc = io::CountLevels(ch.values, options.split_integer_levels);
        if (lc.integer && lc.distinct >= 2 && lc.distinct <= options.split_integer_levels) {
          split_cols.push_back(c);
          state_cols.push_back(c);
        }
      }
    auto settled = [&](std::size_t i) {
      if (cls) return (*cls)[i] == io::SampleClass::kSettled;
      const bool v = log.valid.empty() || log.valid[i] != 0;
      return v && std::isfinite(log.X_mm[i]) && std::isfinite(log.Y_mm[i]) && std::isfinite(log.Z_mm[i]);
    };
    std::size_t per_class[4] = {0, 0, 0, 0};  // by io::SampleClass value
    for (std::size_t i = 0; i < n; ++i) {
      io::SampleClass c = io::SampleClass::kSettled;
      if (cls) c = (*cls)[i];
      else if (!settled(i)) c = io::SampleClass::kNoMeasurement;
      ++per_class[static_cast<int>(c) & 3];
    }
    for (io::SampleClass c : {io::SampleClass::kSettled, io::SampleClass::kNoMeasurement, io::SampleClass::kDynamic,
                              io::SampleClass::kRelock})
      if (per_class[static_cast<int>(c)] > 0) p.counts.by_class[io::ToString(c)] += per_class[static_cast<int>(c)];
    auto bridges = [&](std::size_t i) {
      if (!cls) return !log.measured(i);
      return (*cls)[i] == io::SampleClass::kNoMeasurement || (*cls)[i] == io::SampleClass::kRelock;
    };
    auto station_of = [&](std::size_t i) { return log.station.empty() ? 0 : log.station[i]; };
    auto T_of = [&](std::size_t i) { return log.T_mm.empty() ? 0.0 : log.T_mm[i]; };
    auto comp_of = [&](std::size_t i) { return log.comp_mm.empty() ? 0.0 : log.comp_mm[i]; };
    auto same_pose = [&](std::size_t a, std::size_t b) {
      if (station_of(a) != station_of(b)) return false;
      if (std::abs(log.z_mm[a] - log.z_mm[b]) > options.pose_tol_mm) return false;
      if (std::abs(log.x_mm[a] - log.x_mm[b]) > options.pose_tol_mm) return false;
      if (std::abs(T_of(a) - T_of(b)) > options.pose_tol_mm) return false;
      if (std::abs(model::WrapDeg(log.theta_deg[a] - log.theta_deg[b])) > options.theta_tol_deg) return false;
      for (int c : split_cols) {
        const double va = (*cols[static_cast<std::size_t>(c)])[a], vb = (*cols[static_cast<std::size_t>(c)])[b];
        const bool state = std::find(state_cols.begin(), state_cols.end(), c) != state_cols.end();
        // NaN (channel off) never splits; a state's levels are integers (io::IsIntegerValue)
        if (std::abs(va - vb) > (state ? 0.5 : 1e-9 * (1.0 + std::abs(va)))) return false;
      }
      return true;
    };

    // The tracker's per-sample standard uncertainty, per axis (mm).
    const std::vector<double>* u_axis[3] = {nullptr, nullptr, nullptr};
    double u_split = 1.0;
    for (int a = 0; a < 3; ++a) u_axis[a] = log.Find(io::kAxisUncertaintyChannels[a]);
    if (!u_axis[0] || !u_axis[1] || !u_axis[2]) {
      const std::vector<double>* u = log.Find(io::kUncertaintyChannel);
      for (auto& ua : u_axis) ua = u;
      u_split = 1.0 / std::sqrt(3.0);  // a 3-D uncertainty spread equally over the axes
    }
    auto it_lev = log.metadata.find(io::kLeveledKey);
    const bool leveled = it_lev != log.metadata.end() && it_lev->second == "true";
    std::map<int, int> station_index;  // log station id -> problem station index
    std::size_t i = 0;
    std::vector<double> ax[3];
    std::vector<std::size_t> rows;
    while (i < n) {
      if (!settled(i)) {
        ++i;
        continue;
      }
      // A dwell: the settled rows at the pose of row i, across rows without a
      // measurement (beam breaks, re-locks) while the pose holds. Its end is
      // the pose changing or the robot moving, not a step in t_s.
      std::size_t j = i + 1, last = i;
      rows.clear();
      rows.push_back(i);
      for (; j < n; ++j) {
        if (!same_pose(i, j)) break;
        if (settled(j)) rows.push_back(j), last = j;
        else if (!bridges(j)) break;
      }
      const double* src[3] = {log.X_mm.data(), log.Y_mm.data(), log.Z_mm.data()};
      double med[3], rs[3];
      for (int a = 0; a < 3; ++a) {
        ax[a].clear();
        for (std::size_t r : rows) ax[a].push_back(src[a][r]);
        std::vector<double> tmp = ax[a];
        med[a] = Median(tmp);
        for (double& v : tmp) v = std::abs(v - med[a]);
        rs[a] = std::max(1.4826 * Median(tmp), options.sigma_min_mm);
      }
      std::vector<std::size_t> kept;
      for (std::size_t k = 0; k < rows.size(); ++k) {
        bool ok = true;
        for (int a = 0; a < 3; ++a)
          if (std::abs(ax[a][k] - med[a]) > options.trim_k * rs[a]) ok = false;
        if (ok) kept.push_back(k);
      }
      const int trimmed = static_cast<int>(rows.size() - kept.size());
      if (static_cast<int>(kept.size()) < options.min_samples) {
        p.counts.small_groups += kept.size();
        p.counts.trimmed += static_cast<std::size_t>(trimmed);
        i = j;
        continue;
      }
      DwellGroup g;
      g.session = session;
      const int sid = station_of(i);
      auto it = station_index.find(sid);
      if (it == station_index.end()) {
        Station st{session, sid, p.sessions.back() + "#" + std::to_string(sid), leveled};
        it = station_index.emplace(sid, static_cast<int>(p.stations.size())).first;
        p.stations.push_back(st);
      }
      g.station = it->second;
      g.count = static_cast<int>(kept.size());
      g.trimmed = trimmed;
      g.first_row = static_cast<long>(i);
      g.last_row = static_cast<long>(last);
      g.first_line = log.line.empty() ? 0 : log.line[i];
      double sd[3];
      for (int a = 0; a < 3; ++a) {
        double s = 0.0;
        for (std::size_t k : kept) s += ax[a][k];
        const double mean = s / static_cast<double>(kept.size());
        double ss = 0.0;
        for (std::size_t k : kept) ss += (ax[a][k] - mean) * (ax[a][k] - mean);
        g.mean_mm[a] = mean;
        sd[a] = kept.size() > 1 ? std::sqrt(ss / static_cast<double>(kept.size() - 1)) : kNaN;
        g.scatter_mm[a] = sd[a];
        g.dev2_mm2[a] = ss;
        for (std::size_t k = 1; k < kept.size(); ++k) g.lag1_mm2[a] += (ax[a][kept[k - 1]] - mean) * (ax[a][kept[k]] - mean);
        group_std[a].push_back(sd[a]);
        double uu = 0.0;
        if (u_axis[a])
          for (std::size_t k : kept) uu += (*u_axis[a])[rows[k]] * (*u_axis[a])[rows[k]];
        const double u = u_axis[a] ? u_split * std::sqrt(uu / static_cast<double>(kept.size())) : kNaN;
        group_u[a].push_back(u > 0.0 ? u : kNaN);
        if (kept.size() >= 3) pooled_std[a].push_back(sd[a]);
      }
      // Axis and channel means over all rows of the group.
      std::vector<double> ch(nc, 0.0);
      const double inv = 1.0 / static_cast<double>(rows.size());
      double st = 0.0, sz = 0.0, sx = 0.0, sT = 0.0, sc = 0.0;
      for (std::size_t r : rows) {
        st += log.t_s[r];
        sz += log.z_mm[r];
        sx += log.x_mm[r];
        sT += T_of(r);
        sc += comp_of(r);
      }
      g.t_s = st * inv;
      g.t_begin_s = log.t_s[i];
      g.t_end_s = log.t_s[last];
      g.z_mm = sz * inv;
      g.x_mm = sx * inv;
      g.theta_deg = log.theta_deg[i];  // constant within tolerance; keep unwrapped value of the first row
      g.T_mm = sT * inv;
      g.comp_mm = sc * inv;
      ch[0] = g.t_s;
      ch[1] = g.z_mm;
      ch[2] = g.x_mm;
      ch[3] = g.theta_deg;
      ch[4] = g.T_mm;
      ch[5] = g.comp_mm;
      ch[6] = sid;
      for (std::size_t c = kFixed; c < nc; ++c) {
        if (!cols[c]) {
          ch[c] = kNaN;
          continue;
        }
        // A channel constant over the group keeps its exact value: a categorical
        // level (arm id 2) must not become 1.9999999999999998 through sum * (1/n).
        const std::vector<double>& col = *cols[c];
        bool constant = true;
        double s = 0.0;
        for (std::size_t r : rows) {
          s += col[r];
          constant = constant && col[r] == col[rows.front()];
        }
        ch[c] = constant ? col[rows.front()] : s * inv;
      }
      if (std::abs(g.x_mm) > data_x_max) data_x_max = std::abs(g.x_mm), data_x_src = {p.sessions.back(), g.first_line};
      if (std::abs(g.z_mm) > data_z_max) data_z_max = std::abs(g.z_mm), data_z_src = {p.sessions.back(), g.first_line};
      p.counts.used += kept.size();
      p.counts.trimmed += static_cast<std::size_t>(trimmed);
      p.groups.push_back(g);
      group_ch.push_back(std::move(ch));
      i = j;
    }
  }
  if (p.groups.empty()) throw io::InputError(p.sessions.front(), 0, 0, "no settled samples with a measurement");

  // Standard errors: per-group std shrunk towards the pooled std (few
  // samples give noisy stds, and 1/sigma^2 weights from them would bias).
  constexpr double kPrior = 5.0;  // pseudo-samples of the pooled std
  for (int a = 0; a < 3; ++a) {
    std::vector<double> tmp = pooled_std[a];
    double pooled = tmp.empty() ? options.sigma_min_mm : Median(tmp);
    pooled = std::max(pooled, options.sigma_min_mm);
    for (std::size_t gi = 0; gi < p.groups.size(); ++gi) {
      auto& g = p.groups[gi];
      const double n = g.count;
      const double s = group_std[a][gi];
      // Prior per-sample std: the instrument's stated uncertainty where the log has it.
      const double prior = std::isfinite(group_u[a][gi]) ? group_u[a][gi] : pooled;
      double var = prior * prior;
      if (n > 1 && std::isfinite(s)) var = ((n - 1.0) * s * s + kPrior * prior * prior) / (n - 1.0 + kPrior);
      g.sigma_mm[a] = std::max(std::sqrt(var / n), options.sigma_min_mm / std::sqrt(n));
    }
  }
  // Sweeps: runs of consecutive groups at the same session, station, theta, z and T.
  for (std::size_t gi = 0; gi < p.groups.size(); ++gi) {
    auto& g = p.groups[gi];
    if (gi == 0) continue;
    const auto& h = p.groups[gi - 1];
    const bool same = g.session == h.session && g.station == h.station &&
                      std::abs(model::WrapDeg(g.theta_deg - h.theta_deg)) <= options.pose_key_tol_deg &&
                      std::abs(g.z_mm - h.z_mm) <= options.pose_key_tol_mm && std::abs(g.T_mm - h.T_mm) <= options.pose_key_tol_mm;
    g.sweep = h.sweep + (same ? 0 : 1);
  }
  // Pass numbering: k-th visit of the same pose (session, station, z, x, theta, T).
  std::map<std::tuple<int, long, long, long, long>, int> visits;
  for (auto& g : p.groups) {
    const auto key = std::make_tuple(g.station, std::lround(g.z_mm / options.pose_key_tol_mm),
                                     std::lround(g.x_mm / options.pose_key_tol_mm),
                                     std::lround(model::WrapDeg(g.theta_deg) / options.pose_key_tol_deg),
                                     std::lround(g.T_mm / options.pose_key_tol_mm));
    g.pass = visits[key]++;
  }
  p.channels.reserve(p.groups.size() * nc);
  for (auto& ch : group_ch) p.channels.insert(p.channels.end(), ch.begin(), ch.end());
  for (std::size_t c = 0; c < nc; ++c) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (std::size_t gi = 0; gi < p.groups.size(); ++gi) {
      const double v = p.channels[gi * nc + c];
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
    }
    if (lo <= hi) p.ranges[p.channel_names[c]] = {lo, hi};
  }
  // A metadata stroke is meant to be the axis' full travel: settled data
  // beyond it (by more than kStrokeSlack) suggests a wrong value or unit. The
  // stroke only normalises the model, so the fit goes on, warned. Given strokes win.
  constexpr double kStrokeSlack = 1e-3;
  auto check_stroke = [&p](const char* key, const char* flag, double meta, const Source& ms, double data,
                           const Source& ds) {
    if (!(meta > 0.0) || !(data > meta * (1.0 + kStrokeSlack))) return;
    char msg[512];
    std::snprintf(msg, sizeof msg,
                  "%s: metadata %s %g mm is smaller than the data: a settled pose at %g mm (%s:%ld); "
                  "check the value and its unit, or give %s",
                  io::FormatLocation(ms.path, ms.line, 0).c_str(), key, meta, data, ds.path.c_str(), ds.line, flag);
    p.warnings.emplace_back(msg);
  };
  if (!(x_max_mm > 0.0)) check_stroke("x_max_mm", "--x-max", meta_x, meta_x_src, data_x_max, data_x_src);
  if (!(z_max_mm > 0.0)) check_stroke("z_max_mm", "--z-max", meta_z, meta_z_src, data_z_max, data_z_src);
  p.x_max_mm = x_max_mm > 0.0 ? x_max_mm : (meta_x > 0.0 ? meta_x : data_x_max);
  p.z_max_mm = z_max_mm > 0.0 ? z_max_mm : (meta_z > 0.0 ? meta_z : data_z_max);
  if (!(p.x_max_mm > 0.0)) throw io::InputError(p.sessions.front(), 0, 0, "x stroke is zero: no settled sample with x != 0");
  if (!(p.z_max_mm > 0.0)) p.z_max_mm = 1.0;  // only z = 0 measured; z bases are then refused
  return p;
}

namespace {

std::string G(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4g", v);
  return b;
}

}  // namespace

void SetClassification(FitProblem* p, std::vector<prep::ClassifySummary> summaries) {
  p->counts.classification = std::move(summaries);
  p->counts.warnings.clear();
  for (std::size_t si = 0; si < p->counts.classification.size(); ++si) {
    const prep::ClassifySummary& c = p->counts.classification[si];
    for (const std::string& w : c.warnings) p->counts.warnings.push_back(w);
    const std::string name = si < p->sessions.size() ? p->sessions[si] : "log" + std::to_string(si + 1);
    const prep::TimeBase& tb = c.time_base;
    const std::string base = "sample period " + G(tb.period_s) + " s (" + G(tb.rate_hz()) + " Hz), time-stamp quantum " +
                             (tb.quantum_s > 0 ? G(tb.quantum_s) + " s" : std::string("none")) + ", gap above " +
                             G(tb.gap_s) + " s";
    const std::size_t measured = c.total - c.no_measurement;
    if (measured > 0 && static_cast<double>(c.relock) > kMaxRelockFraction * static_cast<double>(measured))
      p->counts.warnings.push_back(name + ": " + std::to_string(c.relock) + " of " + std::to_string(measured) +
                                   " measured rows (" + G(100.0 * static_cast<double>(c.relock) / static_cast<double>(measured)) +
                                   " %) are re-lock rows after " + std::to_string(c.beam_breaks) + " breaks (" +
                                   std::to_string(c.time_gaps) + " gaps in t_s); " + base);
    std::vector<double> dur;
    for (const DwellGroup& g : p->groups)
      if (g.session == static_cast<int>(si)) dur.push_back(g.t_end_s - g.t_begin_s + tb.period_s);
    if (dur.empty()) continue;
    const double med = Median(dur);
    const double settle = c.settle.window_s;
    if (settle > 0 && med < kMinGroupPerSettle * settle)
      p->counts.warnings.push_back(name + ": the median dwell group lasts " + G(med) + " s, much shorter than the settle window " +
                                   G(settle) + " s: groups are split; " + base);
    const double stops = static_cast<double>(c.motion_segments) + 1.0;
    if (static_cast<double>(dur.size()) > kMaxGroupsPerStop * stops)
      p->counts.warnings.push_back(name + ": " + std::to_string(dur.size()) + " dwell groups from " +
                                   std::to_string(c.motion_segments) + " motions: groups are split; " + base);
  }
}

}  // namespace libfit::fit

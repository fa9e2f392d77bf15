#include "libfit/fit/noise.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace libfit::fit {

NoiseFloor EstimateNoiseFloor(const FitProblem& p, const FitResult& fit) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  NoiseFloor out;
  out.method = "within-dwell scatter of the settled samples per station, lag-1 autocorrelation corrected, projected on the vertical";
  const int S = static_cast<int>(p.stations.size());
  // Pooled per station and axis: lag-1 autocorrelation and per-sample variance.
  std::vector<Eigen::Vector3d> lag(S, Eigen::Vector3d::Zero()), dev(S, Eigen::Vector3d::Zero()), dof(S, Eigen::Vector3d::Zero());
  for (int g = 0; g < p.num_groups(); ++g) {
    const auto& gr = p.groups[static_cast<std::size_t>(g)];
    if (!fit.residuals.empty() && !fit.residuals[static_cast<std::size_t>(g)].active) continue;
    if (gr.count < 2) continue;
    lag[gr.station] += gr.lag1_mm2;
    dev[gr.station] += gr.dev2_mm2;
    dof[gr.station] += Eigen::Vector3d::Constant(gr.count - 1.0);
  }
  std::vector<Eigen::Vector3d> rho(S), pooled_var(S);
  for (int s = 0; s < S; ++s)
    for (int a = 0; a < 3; ++a) {
      rho[s][a] = dev[s][a] > 0 ? std::clamp(lag[s][a] / dev[s][a], 0.0, 0.99) : 0.0;
      pooled_var[s][a] = dof[s][a] > 0 ? dev[s][a] / dof[s][a] : kNaN;
    }
  std::vector<double> var_v;  // per group: vertical variance of the mean
  double neff_dof = 0.0;
  std::vector<double> st_ss(S, 0.0), st_scatter(S, 0.0);
  std::vector<int> st_n(S, 0);
  for (int g = 0; g < p.num_groups(); ++g) {
    const auto& gr = p.groups[static_cast<std::size_t>(g)];
    if (fit.residuals.empty() || !fit.residuals[static_cast<std::size_t>(g)].active) continue;
    const auto& pose = fit.poses[static_cast<std::size_t>(gr.station)];
    if (!pose.observed) continue;
    const Eigen::Vector3d up = pose.q.toRotationMatrix().col(2);  // robot +Z in the tracker frame
    double v = 0.0, sv = 0.0;
    bool ok = true;
    for (int a = 0; a < 3; ++a) {
      const double s2 = gr.count >= 2 && std::isfinite(gr.scatter_mm[a]) ? gr.scatter_mm[a] * gr.scatter_mm[a]
                                                                           : pooled_var[gr.station][a];
      if (!std::isfinite(s2)) ok = false;
      const double r = rho[gr.station][a];
      const double neff = std::clamp(gr.count * (1.0 - r) / (1.0 + r), 1.0, static_cast<double>(gr.count));
      v += up[a] * up[a] * s2 / neff;
      sv += up[a] * up[a] * s2;
      if (a == 2) neff_dof += std::max(neff - 1.0, 0.0);
    }
    if (!ok) continue;
    var_v.push_back(v);
    st_ss[gr.station] += v;
    st_scatter[gr.station] += sv;
    st_n[gr.station] += 1;
  }
  out.groups = static_cast<int>(var_v.size());
  for (int s = 0; s < S; ++s) {
    if (!fit.poses[static_cast<std::size_t>(s)].observed || st_n[s] == 0) continue;
    StationNoise sn;
    sn.label = p.stations[static_cast<std::size_t>(s)].label;
    sn.groups = st_n[s];
    sn.floor_mm = std::sqrt(st_ss[s] / st_n[s]);
    sn.sample_scatter_mm = std::sqrt(st_scatter[s] / st_n[s]);
    for (int a = 0; a < 3; ++a) sn.lag1[a] = rho[s][a];
    out.stations.push_back(sn);
  }
  if (var_v.empty()) {
    out.floor_mm = out.floor_se_mm = kNaN;
    return out;
  }
  double mean = 0.0;
  for (double v : var_v) mean += v;
  mean /= static_cast<double>(var_v.size());
  double sd = 0.0;
  for (double v : var_v) sd += (v - mean) * (v - mean);
  sd = var_v.size() > 1 ? std::sqrt(sd / static_cast<double>(var_v.size() - 1)) : 0.0;
  out.floor_mm = std::sqrt(mean);
  // Relative variance of the mean variance: spread over the groups, plus the
  // sampling error of the scatter estimates (chi-square, 2 / dof).
  const double rel2 = (mean > 0 ? (sd / mean) * (sd / mean) / static_cast<double>(var_v.size()) : 0.0) +
                      (neff_dof > 0 ? 2.0 / neff_dof : 0.0);
  out.floor_se_mm = 0.5 * out.floor_mm * std::sqrt(rel2);
  return out;
}

}  // namespace libfit::fit

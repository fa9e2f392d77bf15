// Fit() stages 3 and 6: residuals, parameter names and dof at the solution;
// the readable estimates once the covariance is known.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "fit_state.hpp"

namespace libfit::fit::internal {

void Residuals(FitState& st) {
  const FitProblem& problem = st.problem;
  const FitOptions& options = st.options;
  FitResult& res = st.res;
  const int G = st.G, nv = st.nv, S = st.S;
  const double threshold = st.threshold;

  // Residuals for every group whose station has a pose.
  res.residuals.assign(static_cast<std::size_t>(G), GroupResidual{});
  std::vector<char> is_active(static_cast<std::size_t>(G), 0);
  for (int g : st.active) is_active[static_cast<std::size_t>(g)] = 1;
  double ss = 0.0, mx = 0.0, chi2 = 0.0;
  int down = 0;
  for (int g = 0; g < G; ++g) {
    const auto& gr = problem.groups[static_cast<std::size_t>(g)];
    auto& rr = res.residuals[static_cast<std::size_t>(g)];
    const auto& pose = res.poses[static_cast<std::size_t>(gr.station)];
    rr.active = is_active[static_cast<std::size_t>(g)] != 0;
    rr.has_pose = pose.observed;
    if (!pose.observed) {
      rr.vertical_mm = rr.sag_mm = rr.measured_sag_mm = kNaN;
      continue;
    }
    bool finite = true;
    for (int k = 0; k < nv; ++k) finite = finite && std::isfinite(st.in_of(g)[k]);
    rr.sag_mm = finite ? st.sag_of(g, st.coef->data()) : kNaN;
    const Eigen::Vector3d P = st.P_of(g, res.r0_mm, res.e_mm, st.coef->data(), rr.sag_mm);
    rr.r_tracker_mm = gr.mean_mm - (pose.q * P + pose.t_mm);
    const Eigen::Vector3d Pm = pose.q.conjugate() * (gr.mean_mm - pose.t_mm);
    rr.vertical_mm = Pm.z() - P.z();
    rr.measured_sag_mm = gr.z_mm - Pm.z();
    if (rr.active) {
      const double n = rr.r_tracker_mm.cwiseQuotient(gr.sigma_mm).norm();
      if (threshold > 0.0 && n > threshold) {
        ++down;
        rr.weight = options.loss == LossKind::kHuber ? threshold / n : 1.0 / (1.0 + (n * n) / (threshold * threshold));
      } else {
        chi2 += n * n;
      }
      ss += rr.vertical_mm * rr.vertical_mm;
      mx = std::max(mx, std::abs(rr.vertical_mm));
    }
  }
  res.summary.downweighted_groups = down;
  res.rms_vertical_mm = std::sqrt(ss / static_cast<double>(st.active.size()));
  res.max_abs_vertical_mm = mx;

  // Parameter names in tangent order.
  for (int s = 0; s < S; ++s) {
    if (!res.poses[static_cast<std::size_t>(s)].observed) continue;
    std::string p = "station[";
    p += problem.stations[static_cast<std::size_t>(s)].label;
    p += "].";
    for (const char* n : {"rot_x", "rot_y", "rot_z", "t_x_mm", "t_y_mm", "t_z_mm"}) res.parameter_names.push_back(p + n);
  }
  if (!st.leveled.empty()) {
    res.parameter_names.push_back("gravity_x");
    res.parameter_names.push_back("gravity_y");
  }
  if (options.fit_offsets) {
    res.parameter_names.push_back("r0_mm");
    res.parameter_names.push_back("e_mm");
  }
  std::vector<std::string> coef_names;
  for (const auto& b : res.model.blocks())
    for (int k = 0; k < b.size; ++k)
      coef_names.push_back(b.name == "paper" && b.size == 12
                               ? "delta_" + std::to_string(k / 4 + 1) + std::to_string(k % 4 + 1) + "_mm"
                               : b.name + "[" + std::to_string(k) + "]");
  st.tangent_names = st.ties->TangentNames(res.model, coef_names);
  st.nt = static_cast<int>(st.tangent_names.size());  // free coefficient parameters
  if (options.fit_model)
    for (const auto& n : st.tangent_names) res.parameter_names.push_back(n);
  st.np = static_cast<int>(res.parameter_names.size());
  res.summary.chi2 = chi2;
  res.summary.dof = 3 * static_cast<int>(st.active.size()) + 2 * static_cast<int>(st.leveled.size()) - st.np;
  res.summary.reduced_chi2 = res.summary.dof > 0 ? 2.0 * st.last.final_cost / res.summary.dof : kNaN;
}

void Estimates(FitState& st) {
  const FitOptions& options = st.options;
  FitResult& res = st.res;
  const int np = st.np, nt = st.nt;
  const std::vector<double>& coef = *st.coef;
  auto sd = [&](int i) {
    return res.covariance.rows() == np && i >= 0 && i < np && res.covariance(i, i) >= 0 ? std::sqrt(res.covariance(i, i))
                                                                                         : kNaN;
  };
  int base = 0;
  for (int s = 0; s < st.S; ++s) {
    const auto& pose = res.poses[static_cast<std::size_t>(s)];
    if (!pose.observed) continue;
    std::string p = "station[";
    p += st.problem.stations[static_cast<std::size_t>(s)].label;
    p += "].";
    const Eigen::AngleAxisd aa(pose.q);
    const Eigen::Vector3d rv = aa.axis() * aa.angle() * kRadToDeg;
    const Eigen::Vector3d c = pose.c_mm();
    // c = -R^T t; left perturbation R' = Exp(2 delta) R: dc/ddelta = -2 R^T [t]x, dc/dt = -R^T.
    Eigen::Vector3d csd = Eigen::Vector3d::Constant(kNaN);
    if (res.covariance.rows() == np) {
      const Eigen::Matrix3d Rt = pose.q.toRotationMatrix().transpose();
      Eigen::Matrix3d tx;
      const Eigen::Vector3d& t = pose.t_mm;
      tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
      Eigen::Matrix<double, 3, 6> J;
      J.leftCols<3>() = -2.0 * Rt * tx;
      J.rightCols<3>() = -Rt;
      const Eigen::Matrix3d Cc = J * res.covariance.block(base, base, 6, 6) * J.transpose();
      csd = Cc.diagonal().cwiseMax(0.0).cwiseSqrt();
    }
    const char* ax[3] = {"x", "y", "z"};
    for (int a = 0; a < 3; ++a)
      res.estimates.push_back({p + "rotvec_" + ax[a] + "_deg", rv[a], 2.0 * sd(base + a) * kRadToDeg});
    for (int a = 0; a < 3; ++a) res.estimates.push_back({p + "c_" + std::string(ax[a]) + "_mm", c[a], csd[a]});
    base += 6;
  }
  if (!st.leveled.empty()) {
    auto& rt = res.robot_tilt;
    rt.slope_x_std_mm_per_m = sd(base) * 1e3;
    rt.slope_y_std_mm_per_m = sd(base + 1) * 1e3;
    res.estimates.push_back({"robot_slope_x_mm_per_m", rt.slope_x_mm_per_m, rt.slope_x_std_mm_per_m});
    res.estimates.push_back({"robot_slope_y_mm_per_m", rt.slope_y_mm_per_m, rt.slope_y_std_mm_per_m});
    base += 2;
  }
  if (options.fit_offsets) {
    res.estimates.push_back({"r0_mm", res.r0_mm, sd(base)});
    res.estimates.push_back({"e_mm", res.e_mm, sd(base + 1)});
    base += 2;
  } else {
    res.estimates.push_back({"r0_mm", res.r0_mm, kNaN});
    res.estimates.push_back({"e_mm", res.e_mm, kNaN});
  }
  const Eigen::VectorXd scales = st.ties->Scales(coef.data());
  for (int k = 0; k < nt; ++k) {
    const int a = st.ties->AmbientOf(k);
    const double v = a >= 0 ? coef[static_cast<std::size_t>(a)] : scales[k - (nt - static_cast<int>(scales.size()))];
    res.estimates.push_back({st.tangent_names[static_cast<std::size_t>(k)], v, options.fit_model ? sd(base + k) : kNaN});
  }
}

}  // namespace libfit::fit::internal

// Fit() stage 2: the Ceres solve over all parameters with a robust loss
// whose scale comes from the data (refitted once when the start misjudged it).
#include <ceres/manifold.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "fit_state.hpp"
#include "libfit/io/progress.hpp"

namespace libfit::fit::internal {
namespace {

double MedianOf(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  return v[m];
}

class ProgressCallback final : public ceres::IterationCallback {
 public:
  ProgressCallback(std::vector<IterationRecord>* trace, bool show)
      : trace_(trace), progress_(show ? std::make_unique<io::Progress>("fit: solver", 0) : nullptr) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    trace_->push_back({s.iteration, s.cost, s.gradient_max_norm, s.step_norm});
    if (progress_) {
      std::ostringstream os;
      os << "iteration " << s.iteration << " cost " << s.cost;
      progress_->Message(os.str());
      progress_->Update(static_cast<std::size_t>(s.iteration));
    }
    return ceres::SOLVER_CONTINUE;
  }

 private:
  std::vector<IterationRecord>* trace_;
  std::unique_ptr<io::Progress> progress_;
};

// 1.4826 MAD of the whitened residual components at the current parameters.
double RobustSigma(FitState& st) {
  std::vector<double> comps;
  comps.reserve(st.active.size() * 3);
  for (int g : st.active) {
    const auto& gr = st.problem.groups[static_cast<std::size_t>(g)];
    const auto& qa = st.qs[static_cast<std::size_t>(gr.station)];
    const auto& ta = st.ts[static_cast<std::size_t>(gr.station)];
    const Eigen::Quaterniond q(qa[3], qa[0], qa[1], qa[2]);
    const Eigen::Vector3d P = st.P_of(g, st.off[0], st.off[1], st.coef->data(), st.sag_of(g, st.coef->data()));
    const Eigen::Vector3d r = (gr.mean_mm - q.normalized() * P - Eigen::Vector3d(ta[0], ta[1], ta[2])).cwiseQuotient(gr.sigma_mm);
    for (int a = 0; a < 3; ++a) comps.push_back(std::abs(r[a]));
  }
  return std::max(1.4826 * MedianOf(comps), 1e-12);
}

void MakeLoss(FitState& st, double a) {
  st.threshold = a;
  if (st.options.loss == LossKind::kHuber) st.loss = std::make_unique<ceres::HuberLoss>(a);
  else if (st.options.loss == LossKind::kCauchy) st.loss = std::make_unique<ceres::CauchyLoss>(a);
  else {
    st.loss.reset();
    st.threshold = 0.0;
  }
}

// A new Ceres problem over the current parameter blocks (st.blocks: the free ones, in tangent order).
void BuildProblem(FitState& st) {
  const FitOptions& options = st.options;
  const int nc = st.nc, nv = st.nv;
  std::vector<double>& coef = *st.coef;
  ceres::Problem::Options popt;
  popt.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  popt.manifold_ownership = ceres::TAKE_OWNERSHIP;
  st.cp = std::make_unique<ceres::Problem>(popt);
  ceres::Problem* cp = st.cp.get();
  st.blocks.clear();
  for (int s = 0; s < st.S; ++s) {
    if (!st.res.poses[static_cast<std::size_t>(s)].observed) continue;
    cp->AddParameterBlock(st.qs[static_cast<std::size_t>(s)].data(), 4, new ceres::EigenQuaternionManifold);
    cp->AddParameterBlock(st.ts[static_cast<std::size_t>(s)].data(), 3);
    st.blocks.push_back(st.qs[static_cast<std::size_t>(s)].data());
    st.blocks.push_back(st.ts[static_cast<std::size_t>(s)].data());
  }
  if (!st.leveled.empty()) {
    cp->AddParameterBlock(st.grav.data(), 2);
    for (int k = 0; k < 2; ++k) {  // |g_xy| < 1 keeps g_z real; tilts are far smaller
      cp->SetParameterLowerBound(st.grav.data(), k, -0.5);
      cp->SetParameterUpperBound(st.grav.data(), k, 0.5);
    }
    st.blocks.push_back(st.grav.data());
    for (int s : st.leveled)
      cp->AddResidualBlock(MakeLevelPrior(st.level_sigma_rad), nullptr, st.qs[static_cast<std::size_t>(s)].data(),
                           st.grav.data());
  }
  cp->AddParameterBlock(st.off.data(), 2);
  if (!options.fit_offsets) cp->SetParameterBlockConstant(st.off.data());
  else st.blocks.push_back(st.off.data());
  if (nc > 0) {
    cp->AddParameterBlock(coef.data(), nc);
    if (st.ties->any()) cp->SetManifold(coef.data(), st.ties->NewManifold());
    if (!options.fit_model) cp->SetParameterBlockConstant(coef.data());
    else st.blocks.push_back(coef.data());
  }
  for (int g : st.active) {
    const auto& gr = st.problem.groups[static_cast<std::size_t>(g)];
    std::vector<double> in(st.in_of(g), st.in_of(g) + nv);
    auto* cost = new GroupCost(&st.res.model, std::move(in), gr.T_mm, gr.x_mm, gr.theta_deg, gr.mean_mm,
                               gr.sigma_mm.cwiseInverse(), options.implicit_sag);
    std::vector<double*> pb = {st.qs[static_cast<std::size_t>(gr.station)].data(),
                               st.ts[static_cast<std::size_t>(gr.station)].data(), st.off.data()};
    if (nc > 0) pb.push_back(coef.data());
    cp->AddResidualBlock(cost, st.loss.get(), pb);
  }
}

// The solution back into res: poses, offsets, the robot's tilt.
void WriteBack(FitState& st) {
  FitResult& res = st.res;
  for (int s = 0; s < st.S; ++s) {
    auto& p = res.poses[static_cast<std::size_t>(s)];
    const auto& qa = st.qs[static_cast<std::size_t>(s)];
    p.q = Eigen::Quaterniond(qa[3], qa[0], qa[1], qa[2]).normalized();
    p.t_mm = Eigen::Vector3d(st.ts[static_cast<std::size_t>(s)][0], st.ts[static_cast<std::size_t>(s)][1],
                             st.ts[static_cast<std::size_t>(s)][2]);
  }
  res.r0_mm = st.off[0];
  res.e_mm = st.off[1];
  if (!st.leveled.empty()) {
    const auto& grav = st.grav;
    res.robot_tilt.estimated = true;
    res.robot_tilt.leveled_stations = static_cast<int>(st.leveled.size());
    res.robot_tilt.level_sigma_arcsec = st.options.level_sigma_arcsec;
    res.robot_tilt.slope_x_mm_per_m = grav[0] * 1e3;
    res.robot_tilt.slope_y_mm_per_m = grav[1] * 1e3;
    const Eigen::Vector3d g(grav[0], grav[1], std::sqrt(std::max(0.0, 1.0 - grav[0] * grav[0] - grav[1] * grav[1])));
    for (int s : st.leveled) {
      const Eigen::Vector3d u = res.poses[static_cast<std::size_t>(s)].q * g;
      res.robot_tilt.stations.push_back(s);
      res.robot_tilt.level_residual_arcsec.push_back(std::atan2(u.head<2>().norm(), u.z()) * kRadToDeg * 3600.0);
    }
  }
}

}  // namespace

void Solve(FitState& st) {
  const FitOptions& options = st.options;
  FitResult& res = st.res;
  st.qs.resize(static_cast<std::size_t>(st.S));
  st.ts.resize(static_cast<std::size_t>(st.S));
  st.off = {res.r0_mm, res.e_mm};
  for (int s = 0; s < st.S; ++s) {
    const auto& p = res.poses[static_cast<std::size_t>(s)];
    st.qs[static_cast<std::size_t>(s)] = {p.q.x(), p.q.y(), p.q.z(), p.q.w()};
    st.ts[static_cast<std::size_t>(s)] = {p.t_mm.x(), p.t_mm.y(), p.t_mm.z()};
  }
  MakeLoss(st, options.loss_scale > 0.0 ? options.loss_scale : options.loss_threshold_sigmas * RobustSigma(st));

  const int passes = (options.loss != LossKind::kNone && options.loss_scale <= 0.0) ? 2 : 1;
  for (int pass = 0; pass < passes; ++pass) {
    BuildProblem(st);
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    so.max_num_iterations = options.max_iterations;
    so.function_tolerance = options.function_tolerance;
    so.gradient_tolerance = options.gradient_tolerance;
    so.parameter_tolerance = options.parameter_tolerance;
    so.num_threads = options.num_threads;
    so.logging_type = ceres::SILENT;
    so.minimizer_progress_to_stdout = false;
    ProgressCallback cb(&res.summary.trace, options.progress && io::Progress::Enabled());
    so.callbacks.push_back(&cb);
    ceres::Solve(so, st.cp.get(), &st.last);
    if (pass == 0 && passes > 1) {
      const double a = options.loss_threshold_sigmas * RobustSigma(st);
      if (std::abs(a - st.threshold) <= 0.25 * st.threshold) break;
      MakeLoss(st, a);  // the start residuals misjudged the scale: refit with the scale at the solution
    }
  }
  const ceres::Solver::Summary& last = st.last;
  res.summary.termination = ceres::TerminationTypeToString(last.termination_type);
  res.summary.message = last.message;
  res.summary.iterations = static_cast<int>(res.summary.trace.size());
  res.summary.initial_cost = last.initial_cost;
  res.summary.final_cost = last.final_cost;
  res.summary.usable = (last.termination_type == ceres::CONVERGENCE || last.termination_type == ceres::NO_CONVERGENCE ||
                        last.termination_type == ceres::USER_SUCCESS) &&
                       std::isfinite(last.final_cost);
  res.summary.loss_scale = st.threshold;
  WriteBack(st);
}

}  // namespace libfit::fit::internal

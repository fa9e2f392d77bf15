#include "libfit/fit/fit.hpp"

#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/manifold.h>
#include <glog/logging.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "libfit/fit/cost.hpp"
#include "libfit/fit/ties.hpp"
#include "libfit/io/progress.hpp"
#include "libfit/model/kinematics.hpp"

namespace libfit::fit {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / M_PI;

double MedianOf(std::vector<double> v) {
  if (v.empty()) return kNaN;
  const std::size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(m), v.end());
  return v[m];
}

// Position of the reflector of group g (model/kinematics.hpp) for given offsets and sag.
Eigen::Vector3d NominalP(const DwellGroup& g, double r0, double e, double sag) {
  const double th = g.theta_deg * M_PI / 180.0;
  Eigen::Vector3d P;
  model::ReflectorPosition(g.T_mm, g.x_mm, std::cos(th), std::sin(th), g.z_mm, r0, e, sag, P.data());
  return P;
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

std::string Fmt(double v) {
  std::ostringstream os;
  os.precision(2);
  os << std::fixed << v;
  return os.str();
}

}  // namespace

void SetSolverLogging(bool verbose) noexcept {
  FLAGS_logtostderr = true;
  FLAGS_minloglevel = verbose ? google::GLOG_INFO : google::GLOG_ERROR;
}

const char* ToString(LossKind k) noexcept {
  switch (k) {
    case LossKind::kNone: return "none";
    case LossKind::kHuber: return "huber";
    case LossKind::kCauchy: return "cauchy";
  }
  return "?";
}

bool FitOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error) *error = m;
    return false;
  };
  if (!(loss_threshold_sigmas > 0.0)) return fail("loss_threshold_sigmas must be > 0");
  if (!(loss_scale >= 0.0)) return fail("loss_scale must be >= 0");
  if (max_iterations < 0) return fail("max_iterations must be >= 0");
  if (!(function_tolerance > 0.0) || !(gradient_tolerance > 0.0) || !(parameter_tolerance > 0.0))
    return fail("tolerances must be > 0");
  if (!(null_space_rel_tol > 0.0 && null_space_rel_tol < 1.0)) return fail("null_space_rel_tol must be in (0, 1)");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  if (!(level_sigma_arcsec >= 0.0) || !std::isfinite(level_sigma_arcsec)) return fail("level_sigma_arcsec must be finite and >= 0");
  return true;
}

double RobotTilt::angle_deg() const noexcept {
  const double s = std::hypot(slope_x_mm_per_m, slope_y_mm_per_m) * 1e-3;
  return std::asin(std::min(s, 1.0)) * kRadToDeg;
}

bool Kabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
            Eigen::Quaterniond* R, Eigen::Vector3d* t) {
  const std::size_t n = src.size();
  if (n < 3 || dst.size() != n) return false;
  Eigen::Matrix3Xd S(3, static_cast<Eigen::Index>(n)), D(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    S.col(static_cast<Eigen::Index>(i)) = src[i];
    D.col(static_cast<Eigen::Index>(i)) = dst[i];
  }
  // Collinear points leave the rotation about their line free: the second
  // singular value of the cross-covariance vanishes.
  const Eigen::Matrix3d H = (S.colwise() - S.rowwise().mean()) * (D.colwise() - D.rowwise().mean()).transpose();
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(H).singularValues();
  if (!(sv[1] > 1e-9 * std::max(sv[0], 1e-300))) return false;
  const Eigen::Matrix4d T = Eigen::umeyama(S, D, false);  // Kabsch with the reflection guard
  *R = Eigen::Quaterniond(Eigen::Matrix3d(T.topLeftCorner<3, 3>())).normalized();
  *t = T.topRightCorner<3, 1>();
  return true;
}

std::vector<int> ModelChannelMap(const FitProblem& problem, const model::Model& model) {
  std::vector<int> map(static_cast<std::size_t>(model.num_variables()), -1);
  for (int k = 0; k < model.num_variables(); ++k) {
    const std::string& name = model.variables()[static_cast<std::size_t>(k)];
    const int c = problem.FindChannel(name);
    if (c < 0) throw std::invalid_argument("model variable '" + name + "' is not a channel of the logs");
    map[static_cast<std::size_t>(k)] = c;
  }
  return map;
}

double FitResult::DzSigma(const double* in) const {
  const int n = model.num_coefficients();
  if (coefficient_covariance.rows() != n || n == 0) return n == 0 ? 0.0 : kNaN;
  Eigen::VectorXd row(n);
  model.DesignRow(in, row.data());
  const double v = row.dot(coefficient_covariance * row);
  return v >= 0.0 ? std::sqrt(v) : kNaN;
}

double FitResult::CoefficientStdError(int k) const {
  if (k < 0 || k >= coefficient_covariance.rows()) return kNaN;
  const double v = coefficient_covariance(k, k);
  return v >= 0.0 ? std::sqrt(v) : kNaN;
}

FitResult Fit(const FitProblem& problem, const model::Model& spec, const FitOptions& options,
              const FitResult* warm_start, const std::vector<char>* mask) {
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("FitOptions: " + why);
  const int G = problem.num_groups();
  if (mask && static_cast<int>(mask->size()) != G) throw std::invalid_argument("Fit: mask size differs from groups");
  const auto t_start = std::chrono::steady_clock::now();
  const std::vector<int> chmap = ModelChannelMap(problem, spec);
  const int nv = spec.num_variables();
  const int nc = spec.num_coefficients();
  const int S = static_cast<int>(problem.stations.size());

  FitResult res;
  res.model = spec;
  res.poses.assign(static_cast<std::size_t>(S), StationPose{});
  std::vector<double>& coef = res.model.coefficients();
  bool have_start = false;
  if (warm_start) {
    if (warm_start->poses.size() == res.poses.size()) {
      res.poses = warm_start->poses;
      have_start = true;
    }
    res.r0_mm = warm_start->r0_mm;
    res.e_mm = warm_start->e_mm;
    // Coefficients of blocks with the same name and size.
    for (const auto& b : res.model.blocks())
      for (const auto& wb : warm_start->model.blocks())
        if (wb.name == b.name && wb.size == b.size)
          for (int k = 0; k < b.size; ++k)
            coef[static_cast<std::size_t>(b.offset + k)] =
                warm_start->model.coefficients()[static_cast<std::size_t>(wb.offset + k)];
  }
  if (options.fit_model && !warm_start) std::fill(coef.begin(), coef.end(), 0.0);
  // Scaling blocks: their coefficients are k (x) their base block's (ties.hpp).
  const CoefficientTies ties(res.model);
  const Eigen::VectorXd start_scales = ties.Scales(coef.data());
  if (ties.any()) ties.Apply(start_scales, coef.data());

  // Model inputs per group (z slot: motor z).
  std::vector<double> inputs(static_cast<std::size_t>(G) * static_cast<std::size_t>(nv));
  for (int g = 0; g < G; ++g)
    for (int k = 0; k < nv; ++k)
      inputs[static_cast<std::size_t>(g * nv + k)] = problem.channel(g, chmap[static_cast<std::size_t>(k)]);
  auto in_of = [&](int g) { return inputs.data() + static_cast<std::size_t>(g) * static_cast<std::size_t>(nv); };
  std::vector<int> active;
  std::vector<int> per_station(static_cast<std::size_t>(S), 0);
  for (int g = 0; g < G; ++g) {
    if (mask && !(*mask)[static_cast<std::size_t>(g)]) continue;
    bool finite = true;
    for (int k = 0; k < nv; ++k) finite = finite && std::isfinite(in_of(g)[k]);
    if (!finite) continue;  // a channel the model needs is missing in this group's log
    active.push_back(g);
    per_station[static_cast<std::size_t>(problem.groups[static_cast<std::size_t>(g)].station)]++;
  }
  res.summary.groups = static_cast<int>(active.size());
  std::vector<double> scratch;
  auto sag_of = [&](int g, const double* c) { return nc > 0 ? SagOf(res.model, in_of(g), c, nullptr, &scratch, options.implicit_sag) : 0.0; };

  // 1. Closed-form registration per station on the current kinematics
  //    (nominal: sag from the start coefficients, r0 = e = 0 unless warm).
  for (int s = 0; s < S; ++s) {
    auto& pose = res.poses[static_cast<std::size_t>(s)];
    pose.observed = per_station[static_cast<std::size_t>(s)] > 0;
    if (!pose.observed || (have_start && warm_start->poses[static_cast<std::size_t>(s)].observed)) continue;
    std::vector<Eigen::Vector3d> src, dst;
    for (int g : active) {
      const auto& gr = problem.groups[static_cast<std::size_t>(g)];
      if (gr.station != s) continue;
      src.push_back(NominalP(gr, res.r0_mm, res.e_mm, sag_of(g, coef.data())));
      dst.push_back(gr.mean_mm);
    }
      if (!Kabsch(src, dst, &pose.q, &pose.t_mm)) {
      res.summary.termination = "FAILURE";
      res.summary.message = "station " + problem.stations[static_cast<std::size_t>(s)].label +
                            ": fewer than 3 non-collinear poses, its registration is not determined";
      return res;
    }
  }
  if (active.empty()) {
    res.summary.termination = "FAILURE";
    res.summary.message = "no groups to fit";
    return res;
  }

  // 2. Linear solve with rotations fixed: t_s, r0, e and the coefficients
  //    (sag at the motor z: linear; the Ceres solve refines the implicit form).
  const bool warm_full = have_start && options.fit_model == false;
  if (!warm_start || !warm_full) {
    std::vector<int> col_t(static_cast<std::size_t>(S), -1);
    int ncol = 0;
    for (int s = 0; s < S; ++s)
      if (res.poses[static_cast<std::size_t>(s)].observed) {
        col_t[static_cast<std::size_t>(s)] = ncol;
        ncol += 3;
      }
    const int col_off = options.fit_offsets ? ncol : -1;
    if (options.fit_offsets) ncol += 2;
    const int col_c = options.fit_model && nc > 0 ? ncol : -1;
    if (col_c >= 0) ncol += nc;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(ncol, ncol);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(ncol);
    Eigen::MatrixXd Jg(3, ncol);
    std::vector<double> row(static_cast<std::size_t>(std::max(nc, 1)));
    for (int g : active) {
      const auto& gr = problem.groups[static_cast<std::size_t>(g)];
      const auto& pose = res.poses[static_cast<std::size_t>(gr.station)];
      const Eigen::Matrix3d R = pose.q.toRotationMatrix();
      const double sag0 = col_c >= 0 ? 0.0 : sag_of(g, coef.data());
      const double r0 = options.fit_offsets ? 0.0 : res.r0_mm, e = options.fit_offsets ? 0.0 : res.e_mm;
      const Eigen::Vector3d y = gr.mean_mm - R * NominalP(gr, r0, e, sag0);
      Jg.setZero();
      Jg.block<3, 3>(0, col_t[static_cast<std::size_t>(gr.station)]) = Eigen::Matrix3d::Identity();
      const double th = gr.theta_deg * M_PI / 180.0;
      if (col_off >= 0) {
        Jg.col(col_off) = R * Eigen::Vector3d(std::cos(th), std::sin(th), 0.0);
        Jg.col(col_off + 1) = R * Eigen::Vector3d(-std::sin(th), std::cos(th), 0.0);
      }
      if (col_c >= 0) {
        res.model.DesignRow(in_of(g), row.data());
        if (ties.any()) ties.FoldTiedRow(start_scales, row.data());  // scales held; tied columns zero
        for (int k = 0; k < nc; ++k) Jg.col(col_c + k) = -R.col(2) * row[static_cast<std::size_t>(k)];
      }
      const Eigen::Vector3d w = gr.sigma_mm.cwiseInverse();
      const Eigen::MatrixXd Jw = w.asDiagonal() * Jg;
      A.selfadjointView<Eigen::Lower>().rankUpdate(Jw.transpose());
      b += Jw.transpose() * w.cwiseProduct(y);
    }
    A.triangularView<Eigen::Upper>() = A.transpose();
    // Pseudo-inverse on the column-scaled normal equations (rank-deficient
    // models stay finite; Ceres and the observability report then tell).
    // Columns no data touch (d = 0) stay at zero.
    Eigen::VectorXd d(ncol);
    for (int k = 0; k < ncol; ++k) d[k] = A(k, k) > 0.0 ? 1.0 / std::sqrt(A(k, k)) : 0.0;
    const Eigen::MatrixXd As = d.asDiagonal() * A * d.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(As);
    const double lmax = es.eigenvalues().cwiseAbs().maxCoeff();
    Eigen::VectorXd inv = es.eigenvalues();
    for (int k = 0; k < inv.size(); ++k) inv[k] = inv[k] > 1e-12 * lmax ? 1.0 / inv[k] : 0.0;
    const Eigen::VectorXd x = d.asDiagonal() * (es.eigenvectors() * (inv.asDiagonal() * (es.eigenvectors().transpose() * (d.asDiagonal() * b))));
    for (int s = 0; s < S; ++s)
      if (col_t[static_cast<std::size_t>(s)] >= 0)
        res.poses[static_cast<std::size_t>(s)].t_mm += x.segment<3>(col_t[static_cast<std::size_t>(s)]);
    if (col_off >= 0) {
      res.r0_mm = x[col_off];
      res.e_mm = x[col_off + 1];
    }
    if (col_c >= 0) {
      for (int k = 0; k < nc; ++k) coef[static_cast<std::size_t>(k)] = x[col_c + k];
      if (ties.any()) ties.Apply(start_scales, coef.data());
    }
  }

  // Leveled stations: the gravity up direction in the robot frame (g_x, g_y),
  // started at the mean of their registrations' view of the tracker's Z.
  std::vector<int> leveled;
  if (options.level_sigma_arcsec > 0.0)
    for (int s = 0; s < S; ++s)
      if (problem.stations[static_cast<std::size_t>(s)].leveled && res.poses[static_cast<std::size_t>(s)].observed)
        leveled.push_back(s);
  std::array<double, 2> grav{0.0, 0.0};
  if (!leveled.empty()) {
    if (warm_start && warm_start->robot_tilt.estimated) {
      grav = {warm_start->robot_tilt.slope_x_mm_per_m * 1e-3, warm_start->robot_tilt.slope_y_mm_per_m * 1e-3};
    } else {
      Eigen::Vector3d up = Eigen::Vector3d::Zero();
      for (int s : leveled) up += res.poses[static_cast<std::size_t>(s)].q.conjugate() * Eigen::Vector3d::UnitZ();
      up.normalize();
      grav = {up.x(), up.y()};
    }
  }
  const double level_sigma_rad = options.level_sigma_arcsec / 3600.0 / kRadToDeg;

  // 3. Ceres: all parameters, robust loss.
  ceres::Problem::Options popt;
  popt.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  popt.manifold_ownership = ceres::TAKE_OWNERSHIP;
  std::vector<std::array<double, 4>> qs(static_cast<std::size_t>(S));
  std::vector<std::array<double, 3>> ts(static_cast<std::size_t>(S));
  std::array<double, 2> off{res.r0_mm, res.e_mm};
  for (int s = 0; s < S; ++s) {
    const auto& p = res.poses[static_cast<std::size_t>(s)];
    qs[static_cast<std::size_t>(s)] = {p.q.x(), p.q.y(), p.q.z(), p.q.w()};
    ts[static_cast<std::size_t>(s)] = {p.t_mm.x(), p.t_mm.y(), p.t_mm.z()};
  }
  auto whitened = [&](int g, Eigen::Vector3d* r) {
    const auto& gr = problem.groups[static_cast<std::size_t>(g)];
    const auto& qa = qs[static_cast<std::size_t>(gr.station)];
    const auto& ta = ts[static_cast<std::size_t>(gr.station)];
    const Eigen::Quaterniond q(qa[3], qa[0], qa[1], qa[2]);
    const Eigen::Vector3d P = NominalP(gr, off[0], off[1], sag_of(g, coef.data()));
    *r = (gr.mean_mm - q.normalized() * P - Eigen::Vector3d(ta[0], ta[1], ta[2])).cwiseQuotient(gr.sigma_mm);
  };
  auto robust_sigma = [&]() {
    std::vector<double> comps;
    comps.reserve(active.size() * 3);
    Eigen::Vector3d r;
    for (int g : active) {
      whitened(g, &r);
      for (int a = 0; a < 3; ++a) comps.push_back(std::abs(r[a]));
    }
    return std::max(1.4826 * MedianOf(comps), 1e-12);
  };

  std::unique_ptr<ceres::LossFunction> loss;
  double threshold = 0.0;
  auto make_loss = [&](double a) {
    threshold = a;
    if (options.loss == LossKind::kHuber) loss = std::make_unique<ceres::HuberLoss>(a);
    else if (options.loss == LossKind::kCauchy) loss = std::make_unique<ceres::CauchyLoss>(a);
    else {
      loss.reset();
      threshold = 0.0;
    }
  };
  make_loss(options.loss_scale > 0.0 ? options.loss_scale : options.loss_threshold_sigmas * robust_sigma());

  ceres::Solver::Summary last;
  std::vector<double*> blocks;  // order of covariance / observability
  const int passes = (options.loss != LossKind::kNone && options.loss_scale <= 0.0) ? 2 : 1;
  std::unique_ptr<ceres::Problem> cp;
  for (int pass = 0; pass < passes; ++pass) {
    cp = std::make_unique<ceres::Problem>(popt);
    blocks.clear();
    for (int s = 0; s < S; ++s) {
      if (!res.poses[static_cast<std::size_t>(s)].observed) continue;
      cp->AddParameterBlock(qs[static_cast<std::size_t>(s)].data(), 4, new ceres::EigenQuaternionManifold);
      cp->AddParameterBlock(ts[static_cast<std::size_t>(s)].data(), 3);
      blocks.push_back(qs[static_cast<std::size_t>(s)].data());
      blocks.push_back(ts[static_cast<std::size_t>(s)].data());
    }
    if (!leveled.empty()) {
      cp->AddParameterBlock(grav.data(), 2);
      for (int k = 0; k < 2; ++k) {  // |g_xy| < 1 keeps g_z real; tilts are far smaller
        cp->SetParameterLowerBound(grav.data(), k, -0.5);
        cp->SetParameterUpperBound(grav.data(), k, 0.5);
      }
      blocks.push_back(grav.data());
      for (int s : leveled)
        cp->AddResidualBlock(MakeLevelPrior(level_sigma_rad), nullptr, qs[static_cast<std::size_t>(s)].data(), grav.data());
    }
    cp->AddParameterBlock(off.data(), 2);
    if (!options.fit_offsets) cp->SetParameterBlockConstant(off.data());
    else blocks.push_back(off.data());
    if (nc > 0) {
      cp->AddParameterBlock(coef.data(), nc);
      if (ties.any()) cp->SetManifold(coef.data(), ties.NewManifold());
      if (!options.fit_model) cp->SetParameterBlockConstant(coef.data());
      else blocks.push_back(coef.data());
    }
    for (int g : active) {
      const auto& gr = problem.groups[static_cast<std::size_t>(g)];
      std::vector<double> in(in_of(g), in_of(g) + nv);
      auto* cost = new GroupCost(&res.model, std::move(in), gr.T_mm, gr.x_mm, gr.theta_deg, gr.mean_mm,
                                 gr.sigma_mm.cwiseInverse(), options.implicit_sag);
      std::vector<double*> pb = {qs[static_cast<std::size_t>(gr.station)].data(),
                                 ts[static_cast<std::size_t>(gr.station)].data(), off.data()};
      if (nc > 0) pb.push_back(coef.data());
      cp->AddResidualBlock(cost, loss.get(), pb);
    }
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
    ceres::Solve(so, cp.get(), &last);
    if (pass == 0 && passes > 1) {
      const double a = options.loss_threshold_sigmas * robust_sigma();
      if (std::abs(a - threshold) <= 0.25 * threshold) break;
      make_loss(a);  // the start residuals misjudged the scale: refit with the scale at the solution
    }
  }
  res.summary.termination = ceres::TerminationTypeToString(last.termination_type);
  res.summary.message = last.message;
  res.summary.iterations = static_cast<int>(res.summary.trace.size());
  res.summary.initial_cost = last.initial_cost;
  res.summary.final_cost = last.final_cost;
  res.summary.usable = (last.termination_type == ceres::CONVERGENCE || last.termination_type == ceres::NO_CONVERGENCE ||
                        last.termination_type == ceres::USER_SUCCESS) &&
                       std::isfinite(last.final_cost);
  res.summary.loss_scale = threshold;
  for (int s = 0; s < S; ++s) {
    auto& p = res.poses[static_cast<std::size_t>(s)];
    const auto& qa = qs[static_cast<std::size_t>(s)];
    p.q = Eigen::Quaterniond(qa[3], qa[0], qa[1], qa[2]).normalized();
    p.t_mm = Eigen::Vector3d(ts[static_cast<std::size_t>(s)][0], ts[static_cast<std::size_t>(s)][1],
                             ts[static_cast<std::size_t>(s)][2]);
  }
  res.r0_mm = off[0];
  res.e_mm = off[1];
  if (!leveled.empty()) {
    res.robot_tilt.estimated = true;
    res.robot_tilt.leveled_stations = static_cast<int>(leveled.size());
    res.robot_tilt.level_sigma_arcsec = options.level_sigma_arcsec;
    res.robot_tilt.slope_x_mm_per_m = grav[0] * 1e3;
    res.robot_tilt.slope_y_mm_per_m = grav[1] * 1e3;
    const Eigen::Vector3d g(grav[0], grav[1], std::sqrt(std::max(0.0, 1.0 - grav[0] * grav[0] - grav[1] * grav[1])));
    for (int s : leveled) {
      const Eigen::Vector3d u = res.poses[static_cast<std::size_t>(s)].q * g;
      res.robot_tilt.stations.push_back(s);
      res.robot_tilt.level_residual_arcsec.push_back(std::atan2(u.head<2>().norm(), u.z()) * kRadToDeg * 3600.0);
    }
  }

  // Residuals for every group whose station has a pose.
  res.residuals.assign(static_cast<std::size_t>(G), GroupResidual{});
  std::vector<char> is_active(static_cast<std::size_t>(G), 0);
  for (int g : active) is_active[static_cast<std::size_t>(g)] = 1;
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
    for (int k = 0; k < nv; ++k) finite = finite && std::isfinite(in_of(g)[k]);
    rr.sag_mm = finite ? sag_of(g, coef.data()) : kNaN;
    const Eigen::Vector3d P = NominalP(gr, res.r0_mm, res.e_mm, rr.sag_mm);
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
  res.rms_vertical_mm = std::sqrt(ss / static_cast<double>(active.size()));
  res.max_abs_vertical_mm = mx;

  // Parameter names in tangent order.
  for (int s = 0; s < S; ++s) {
    if (!res.poses[static_cast<std::size_t>(s)].observed) continue;
    const std::string p = "station[" + problem.stations[static_cast<std::size_t>(s)].label + "].";
    for (const char* n : {"rot_x", "rot_y", "rot_z", "t_x_mm", "t_y_mm", "t_z_mm"}) res.parameter_names.push_back(p + n);
  }
  if (!leveled.empty()) {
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
  const std::vector<std::string> tangent_names = ties.TangentNames(res.model, coef_names);
  const int nt = static_cast<int>(tangent_names.size());  // free coefficient parameters
  if (options.fit_model)
    for (const auto& n : tangent_names) res.parameter_names.push_back(n);
  const int np = static_cast<int>(res.parameter_names.size());
  res.summary.chi2 = chi2;
  res.summary.dof = 3 * static_cast<int>(active.size()) + 2 * static_cast<int>(leveled.size()) - np;
  res.summary.reduced_chi2 = res.summary.dof > 0 ? 2.0 * last.final_cost / res.summary.dof : kNaN;

  // Observability: the weighted Jacobian in the tangent space, columns scaled to unit norm.
  if (options.compute_observability && np > 0) {
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = blocks;
    eo.apply_loss_function = true;
    eo.num_threads = options.num_threads;
    ceres::CRSMatrix crs;
    double cost = 0.0;
    cp->Evaluate(eo, &cost, nullptr, nullptr, &crs);
    Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(crs.num_cols, crs.num_cols);
    Eigen::VectorXd rowv = Eigen::VectorXd::Zero(crs.num_cols);
    for (int r = 0; r < crs.num_rows; ++r) {
      std::vector<std::pair<int, double>> nz;
      for (int k = crs.rows[static_cast<std::size_t>(r)]; k < crs.rows[static_cast<std::size_t>(r) + 1]; ++k)
        nz.emplace_back(crs.cols[static_cast<std::size_t>(k)], crs.values[static_cast<std::size_t>(k)]);
      for (const auto& [i, vi] : nz)
        for (const auto& [j, vj] : nz) JtJ(i, j) += vi * vj;
    }
    if (crs.num_cols == np) {
      Eigen::VectorXd d(np);
      for (int k = 0; k < np; ++k) d[k] = JtJ(k, k) > 0.0 ? 1.0 / std::sqrt(JtJ(k, k)) : 0.0;
      const Eigen::MatrixXd S2 = d.asDiagonal() * JtJ * d.asDiagonal();
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S2);
      const Eigen::VectorXd ev = es.eigenvalues();  // ascending
      const double lmax = std::max(ev.maxCoeff(), 1e-300);
      auto& ob = res.observability;
      for (int k = np - 1; k >= 0; --k) ob.singular_values.push_back(std::sqrt(std::max(ev[k], 0.0)));
      const double smin = ob.singular_values.back();
      ob.condition_number = smin > 0.0 ? ob.singular_values.front() / smin : std::numeric_limits<double>::infinity();
      ob.rank = 0;
      for (int k = 0; k < np; ++k) {
        if (ev[k] > options.null_space_rel_tol * lmax) {
          ++ob.rank;
          continue;
        }
        std::ostringstream os;
        os << "null direction " << (np - 1 - k) << ":";
        const Eigen::VectorXd v = es.eigenvectors().col(k);
        std::vector<int> idx(static_cast<std::size_t>(np));
        for (int i = 0; i < np; ++i) idx[static_cast<std::size_t>(i)] = i;
        std::sort(idx.begin(), idx.end(), [&](int a, int b) { return std::abs(v[a]) > std::abs(v[b]); });
        for (int i = 0; i < np && i < 4; ++i) {
          const int j = idx[static_cast<std::size_t>(i)];
          if (std::abs(v[j]) < 0.2) break;
          os << " " << (v[j] >= 0 ? "+" : "-") << Fmt(std::abs(v[j])) << " " << res.parameter_names[static_cast<std::size_t>(j)];
        }
        ob.non_identifiable.push_back(os.str());
      }
      for (int k = 0; k < np; ++k)
        if (d[k] == 0.0)
          ob.non_identifiable.push_back("no data constrains " + res.parameter_names[static_cast<std::size_t>(k)]);
    }
  }

  // Covariance (Ceres): SPARSE_QR, DENSE_SVD (pseudo-inverse) when rank-deficient.
  if (options.compute_covariance && np > 0 && res.summary.dof > 0 && res.summary.usable) {
    std::vector<std::pair<const double*, const double*>> pairs;
    for (std::size_t i = 0; i < blocks.size(); ++i)
      for (std::size_t j = i; j < blocks.size(); ++j) pairs.emplace_back(blocks[i], blocks[j]);
    std::vector<const double*> cblocks(blocks.begin(), blocks.end());
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(np, np);
    bool ok = false;
    const bool deficient = res.observability.rank > 0 && res.observability.rank < np;
    if (!deficient) {
      ceres::Covariance::Options co;
      co.algorithm_type = ceres::SPARSE_QR;
      co.num_threads = options.num_threads;
      ceres::Covariance cov(co);
      ok = cov.Compute(pairs, cp.get()) && cov.GetCovarianceMatrixInTangentSpace(cblocks, C.data());
      if (ok) res.summary.covariance_algorithm = "SPARSE_QR";
    }
    if (!ok) {
      ceres::Covariance::Options co;
      co.algorithm_type = ceres::DENSE_SVD;
      co.null_space_rank = -1;
      co.min_reciprocal_condition_number = options.null_space_rel_tol;
      co.num_threads = options.num_threads;
      ceres::Covariance cov(co);
      ok = cov.Compute(pairs, cp.get()) && cov.GetCovarianceMatrixInTangentSpace(cblocks, C.data());
      if (ok) {
        res.summary.covariance_algorithm = "DENSE_SVD";
        if (deficient)
          res.summary.covariance_message = "rank-deficient: pseudo-inverse; non-identifiable directions carry no variance";
      }
    }
    if (ok) {
      const double scale = options.scale_covariance && std::isfinite(res.summary.reduced_chi2) ? res.summary.reduced_chi2 : 1.0;
      res.covariance = C * scale;
      if (options.fit_model && nc > 0) {
        // Tangent to model coefficients: C_c = P C_t P^T (P = I without ties).
        const Eigen::MatrixXd P = ties.PlusJacobian(coef.data());
        res.coefficient_covariance = P * res.covariance.bottomRightCorner(nt, nt) * P.transpose();
      }
    } else {
      res.summary.covariance_message = "covariance could not be computed";
    }
  }

  // Readable estimates.
  auto sd = [&](int i) {
    return res.covariance.rows() == np && i >= 0 && i < np && res.covariance(i, i) >= 0 ? std::sqrt(res.covariance(i, i))
                                                                                         : kNaN;
  };
  int base = 0;
  for (int s = 0; s < S; ++s) {
    const auto& pose = res.poses[static_cast<std::size_t>(s)];
    if (!pose.observed) continue;
    const std::string p = "station[" + problem.stations[static_cast<std::size_t>(s)].label + "].";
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
  if (!leveled.empty()) {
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
  const Eigen::VectorXd scales = ties.Scales(coef.data());
  for (int k = 0; k < nt; ++k) {
    const int a = ties.AmbientOf(k);
    const double v = a >= 0 ? coef[static_cast<std::size_t>(a)] : scales[k - (nt - static_cast<int>(scales.size()))];
    res.estimates.push_back({tangent_names[static_cast<std::size_t>(k)], v, options.fit_model ? sd(base + k) : kNaN});
  }
  res.summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace libfit::fit

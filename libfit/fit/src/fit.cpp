#include "libfit/fit/fit.hpp"

#include <glog/logging.h>

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "fit_state.hpp"

namespace libfit::fit {
using internal::kNaN;
using internal::kRadToDeg;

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
  if (mask && static_cast<int>(mask->size()) != problem.num_groups())
    throw std::invalid_argument("Fit: mask size differs from groups");
  const auto t_start = std::chrono::steady_clock::now();
  FitResult res;
  internal::FitState st(problem, options, warm_start, mask, res);
  if (!internal::StartValues(spec, st)) return res;
  internal::Solve(st);
  internal::Residuals(st);
  internal::Observability(st);
  internal::Covariance(st);
  internal::Estimates(st);
  res.summary.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace libfit::fit

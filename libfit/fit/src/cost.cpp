#include "libfit/fit/cost.hpp"

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Geometry>
#include <cmath>

#include "libfit/model/kinematics.hpp"

namespace libfit::fit {

namespace {
constexpr int kSagIterations = 5;   // fixed point z_r = z - dz(z_r): contraction |d dz/dz| << 1
constexpr double kDzStepMm = 1e-2;  // central difference of dz in z_r (exact for quadratics)
}  // namespace

double SagOf(const model::Model& model, const double* in, const double* c, double* ds_dc,
             std::vector<double>* scratch, bool implicit) {
  const int n = model.num_coefficients();
  const int nv = model.num_variables();
  if (n == 0) return 0.0;
  scratch->resize(static_cast<std::size_t>(n + nv));
  double* row = scratch->data();
  double* v = row + n;
  for (int k = 0; k < nv; ++k) v[k] = in[k];
  const double z = in[model::kSlotZ];
  auto dz_at = [&](double zr) {
    v[model::kSlotZ] = zr;
    model.DesignRow(v, row);
    double s = 0.0;
    for (int k = 0; k < n; ++k) s += row[k] * c[k];
    return s;
  };
  double sag = dz_at(z);
  if (!implicit) {
    if (ds_dc)
      for (int k = 0; k < n; ++k) ds_dc[k] = row[k];
    return sag;
  }
  for (int it = 0; it < kSagIterations; ++it) sag = dz_at(z - sag);
  if (ds_dc) {
    const double zr = z - sag;
    const double dp = dz_at(zr + kDzStepMm), dm = dz_at(zr - kDzStepMm);
    const double jz = (dp - dm) / (2.0 * kDzStepMm);
    dz_at(zr);
    const double f = 1.0 / (1.0 + jz);
    for (int k = 0; k < n; ++k) ds_dc[k] = row[k] * f;
  }
  return sag;
}

std::array<double, 2> HorizontalOf(const model::Model& model, const double* in, const double* c, double* dh_dc,
                                   std::vector<double>* scratch) {
  const int n = model.num_coefficients();
  if (!model.HasHorizontal()) {
    if (dh_dc)
      for (int k = 0; k < 2 * n; ++k) dh_dc[k] = 0.0;
    return {0.0, 0.0};
  }
  scratch->resize(static_cast<std::size_t>(n));
  std::array<double, 2> h{0.0, 0.0};
  for (int a = 0; a < 2; ++a) {
    double* row = dh_dc ? dh_dc + a * n : scratch->data();
    model.DesignRow(in, row, nullptr, a == 0 ? model::kAxisX : model::kAxisY);
    for (int k = 0; k < n; ++k) h[static_cast<std::size_t>(a)] += row[k] * c[k];
  }
  return h;
}

GroupCost::GroupCost(const model::Model* model, std::vector<double> in, double T_mm, double x_mm,
                     double theta_deg, const Eigen::Vector3d& measured_mm, const Eigen::Vector3d& inv_sigma, bool implicit_sag)
    : model_(model), in_(std::move(in)), T_(T_mm), x_(x_mm), m_(measured_mm), w_(inv_sigma), implicit_(implicit_sag) {
  const double th = theta_deg * M_PI / 180.0;
  cth_ = std::cos(th);
  sth_ = std::sin(th);
  nc_ = model_->num_coefficients();
  set_num_residuals(3);
  auto* sizes = mutable_parameter_block_sizes();
  sizes->push_back(4);
  sizes->push_back(3);
  sizes->push_back(2);
  if (nc_ > 0) sizes->push_back(nc_);
}

bool GroupCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Eigen::Quaterniond> q(parameters[0]);
  const Eigen::Map<const Eigen::Vector3d> t(parameters[1]);
  const double r0 = parameters[2][0], e = parameters[2][1];
  thread_local std::vector<double> scratch, ds_dc;
  const bool want_dc = jacobians && nc_ > 0 && jacobians[3];
  if (want_dc) ds_dc.resize(static_cast<std::size_t>(nc_));
  const double sag = nc_ > 0 ? SagOf(*model_, in_.data(), parameters[3], want_dc ? ds_dc.data() : nullptr, &scratch, implicit_)
                             : 0.0;
  Eigen::Vector3d P;
  model::ReflectorPosition(T_, x_, cth_, sth_, in_[model::kSlotZ], r0, e, sag, P.data());
  thread_local std::vector<double> dh_dc;
  const bool horizontal = nc_ > 0 && model_->HasHorizontal();
  if (horizontal) {
    if (want_dc) dh_dc.resize(2 * static_cast<std::size_t>(nc_));
    const auto h = HorizontalOf(*model_, in_.data(), parameters[3], want_dc ? dh_dc.data() : nullptr, &scratch);
    P.x() += h[0];
    P.y() += h[1];
  }
  // Unit-quaternion rotation f(q) = p + 2w (v x p) + 2 v x (v x p); its
  // derivative on R^4 agrees with the normalised one in the tangent space.
  const Eigen::Vector3d v(q.x(), q.y(), q.z());
  const double w = q.w();
  const Eigen::Vector3d vxp = v.cross(P);
  const Eigen::Vector3d RP = P + 2.0 * w * vxp + 2.0 * v.cross(vxp);
  const Eigen::Vector3d r = (m_ - RP - t).cwiseProduct(w_);
  residuals[0] = r[0];
  residuals[1] = r[1];
  residuals[2] = r[2];
  if (!jacobians) return std::isfinite(r[0]) && std::isfinite(r[1]) && std::isfinite(r[2]);
  const Eigen::Matrix3d R = q.toRotationMatrix();
  const Eigen::Matrix3d W = w_.asDiagonal();
  if (jacobians[0]) {
    Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> J(jacobians[0]);
    Eigen::Matrix3d px;
    px << 0, -P.z(), P.y(), P.z(), 0, -P.x(), -P.y(), P.x(), 0;
    const Eigen::Matrix3d dv =
        -2.0 * w * px + 2.0 * (v * P.transpose() + v.dot(P) * Eigen::Matrix3d::Identity() - 2.0 * P * v.transpose());
    J.leftCols<3>() = -W * dv;
    J.col(3) = -W * (2.0 * vxp);
  }
  if (jacobians[1]) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[1]);
    J = -W;
  }
  if (jacobians[2]) {
    Eigen::Map<Eigen::Matrix<double, 3, 2, Eigen::RowMajor>> J(jacobians[2]);
    double dP[3][model::kReflectorParams];
    model::ReflectorJacobian(x_, cth_, sth_, r0, e, dP);
    J.col(0) = -W * (R * Eigen::Vector3d(dP[0][model::kReflectorR0], dP[1][model::kReflectorR0], dP[2][model::kReflectorR0]));
    J.col(1) = -W * (R * Eigen::Vector3d(dP[0][model::kReflectorE], dP[1][model::kReflectorE], dP[2][model::kReflectorE]));
  }
  if (want_dc) {
    // dP_z/dc = -ds/dc  ->  dr/dc = +W R e_z ds/dc^T
    Eigen::Map<Eigen::Matrix<double, 3, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[3], 3, nc_);
    const Eigen::Vector3d col = W * R.col(2);
    for (int k = 0; k < nc_; ++k) J.col(k) = col * ds_dc[static_cast<std::size_t>(k)];
    if (horizontal) {  // dP_xy/dc = dh/dc  ->  dr/dc -= W R (e_x dh_x + e_y dh_y)
      const Eigen::Vector3d cx = W * R.col(0), cy = W * R.col(1);
      for (int k = 0; k < nc_; ++k)
        J.col(k) -= cx * dh_dc[static_cast<std::size_t>(k)] + cy * dh_dc[static_cast<std::size_t>(nc_ + k)];
    }
  }
  return std::isfinite(r[0]) && std::isfinite(r[1]) && std::isfinite(r[2]);
}

namespace {
struct LevelPrior {
  double inv_sigma;
  template <typename T>
  bool operator()(const T* q, const T* g2, T* r) const {
    using std::sqrt;
    const T n = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    const T v[3] = {q[0] / n, q[1] / n, q[2] / n}, w = q[3] / n;
    const T g[3] = {g2[0], g2[1], sqrt(T(1) - g2[0] * g2[0] - g2[1] * g2[1])};
    // u = R g = g + 2 w (v x g) + 2 v x (v x g)
    const T c[3] = {v[1] * g[2] - v[2] * g[1], v[2] * g[0] - v[0] * g[2], v[0] * g[1] - v[1] * g[0]};
    const T cc[3] = {v[1] * c[2] - v[2] * c[1], v[2] * c[0] - v[0] * c[2], v[0] * c[1] - v[1] * c[0]};
    for (int k = 0; k < 2; ++k) r[k] = (g[k] + T(2) * (w * c[k] + cc[k])) * inv_sigma;
    return true;
  }
};
}  // namespace

ceres::CostFunction* MakeLevelPrior(double sigma_rad) {
  return new ceres::AutoDiffCostFunction<LevelPrior, 2, 4, 2>(new LevelPrior{1.0 / sigma_rad});
}

}  // namespace libfit::fit

// The residual of one dwell group (fit.hpp measurement model) as an analytic
// Ceres cost function. Exposed for the gradient check in tests/fit.
//
// Parameter blocks: q (4, Eigen order x, y, z, w; EigenQuaternionManifold),
// t (3, mm), offsets (2: r0_mm, e_mm), then the model coefficients
// (num_coefficients, omitted when the model has none).
// Residuals (3): (M - R P - t) / sigma per axis; P includes the horizontal
// blocks' displacement (HorizontalOf).
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <array>
#include <vector>

#include "libfit/model/model.hpp"

namespace libfit::fit {

// Sag (mm) at motor position z = in[kSlotZ] for coefficients c.
// implicit == false (docs/model.md): sag = dz(z; c), ds/dc = row(z).
// implicit == true: the root of z = z_r + dz(z_r; c), sag = z - z_r, and
// ds/dc = row(z_r) / (1 + d(dz)/d(z_r)). scratch: reused buffer.
double SagOf(const model::Model& model, const double* in, const double* c, double* ds_dc,
             std::vector<double>* scratch, bool implicit = false);

// Horizontal displacement (mm, robot base frame X and Y) of the model's
// horizontal blocks (model::Block::axis) at in, for coefficients c; {0, 0}
// without such blocks. dh_dc (may be null): 2 x num_coefficients, row-major,
// the X row then the Y row. At the motor z (a tilt's lateral part is
// micrometres; the sag's z shift does not move it measurably).
std::array<double, 2> HorizontalOf(const model::Model& model, const double* in, const double* c, double* dh_dc,
                                   std::vector<double>* scratch);

class GroupCost final : public ceres::CostFunction {
 public:
  // in: model input vector (z slot = motor z_mm); T_mm, x_mm, theta_deg the
  // group's axis values; measured and inv_sigma in the tracker frame.
  GroupCost(const model::Model* model, std::vector<double> in, double T_mm, double x_mm, double theta_deg,
            const Eigen::Vector3d& measured_mm, const Eigen::Vector3d& inv_sigma, bool implicit_sag = false);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  const model::Model* model_;
  std::vector<double> in_;
  double T_, x_, cth_, sth_;
  Eigen::Vector3d m_, w_;
  int nc_;
  bool implicit_;
};

// Level prior of a leveled station (tracker Z up, against gravity): the
// gravity up direction g in the robot frame (parameter block of 2: g_x, g_y;
// g_z = sqrt(1 - g_x^2 - g_y^2)) seen from the tracker, R_s g, is (0, 0, 1)
// within the tracker's level accuracy. Residuals (R_s g)_x / sigma and
// (R_s g)_y / sigma (sigma in rad, small angles). Parameter blocks: q (4,
// Eigen order x, y, z, w), g (2).
ceres::CostFunction* MakeLevelPrior(double sigma_rad);

}  // namespace libfit::fit

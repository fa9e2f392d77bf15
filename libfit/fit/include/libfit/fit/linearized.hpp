// The fit linearised at its solution, for what must be cheap: the hold-out
// refit of every fold and the screening of candidate terms.
//
// Residual of active group g (tracker frame, whitened): r_g = W_g (M_g - R_s P_g - t_s),
// W_g = diag(1 / sigma_g). Parameters, in FitResult::parameter_names order:
// per observed station the rotation vector omega (rad, left: R' = Exp(omega) R)
// and the translation t (mm); r0, e (mm); the model's free coefficients and
// the scales of scaling blocks (fit/ties.hpp). A fold's
// refit is one Gauss-Newton step from the full solution without the fold's
// groups: exact in t, r0, e and the coefficients (the residual is linear in
// them), first order in the rotations, whose change between folds is
// micro-radians. FitResult's robust weights are held fixed.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

#include "libfit/fit/fit.hpp"

namespace libfit::fit {

enum class WeightMode : int {
  kRobust = 0,  // the fit's robust weights (GroupResidual::weight)
  kUnit = 1,    // every group at full weight (misfit is not an outlier)
};

struct Linearization {
  std::vector<int> groups;                   // active groups (FitProblem indices), row blocks of J
  // Rows: 3 per group (whitened, times sqrt(weight)), then 2 per leveled
  // station (its level prior), which every fold keeps.
  Eigen::MatrixXd J;                         // rows x parameters
  Eigen::VectorXd r;                         // residual at the solution
  Eigen::VectorXd sqrt_weight;               // per group
  // Per group: maps the 3 unweighted whitened residual rows to the vertical
  // residual in the robot frame (mm, + = fork higher than the model):
  // e_z^T R_s^T W_g^-1.
  std::vector<Eigen::RowVector3d> to_vertical;
  std::vector<int> param_station;            // per parameter: station index, or -1
  std::vector<std::string> parameter_names;  // as FitResult::parameter_names
  int coef_offset = 0;                       // first model coefficient column
  Eigen::VectorXd coefficients;              // the model coefficients at the solution
  // Column of model coefficient k relative to coef_offset, or -1 when it is
  // tied (a scaling block's; its parameters are the scales, after the free
  // coefficients: fit/ties.hpp).
  std::vector<int> tangent_of_coefficient;
  int num_params() const noexcept { return static_cast<int>(J.cols()); }
  int num_groups() const noexcept { return static_cast<int>(groups.size()); }
};

// Throws std::invalid_argument when the fit has no solution to linearise at.
Linearization Linearize(const FitProblem& problem, const FitResult& fit, const FitOptions& options,
                        WeightMode weights = WeightMode::kRobust);

// Columns of extra sag terms, the blocks first_block.. of `model`, on the
// linearisation's rows: d r_g / d c = sqrt(w) W_g R_s e_z row_g (sag in mm per
// unit coefficient at the motor z), coefficient order; a scaling block
// (Block::scales) gives one column per scale function, its base block's sag
// (model's coefficients) times the function; a horizontal block
// (model::Block::axis) gives -sqrt(w) W_g R_s e_axis row_g; a linked
// coefficient (Block::links) gives none, its column times the weight is
// added to its source's (dropped when the source is before first_block). Rows whose term inputs are not
// finite are NaN. Throws std::invalid_argument if a variable is not a channel.
Eigen::MatrixXd SagColumns(const FitProblem& problem, const FitResult& fit, const Linearization& lin,
                           const model::Model& model, int first_block = 0);

// Columns of extra 3-D displacement terms of the reflector, given per group
// in the robot base frame as dP/dc (3 x m per group, lin.groups order, mm per
// unit coefficient):
// d r_g / d c = -sqrt(w) W_g R_s dP/dc.
Eigen::MatrixXd DisplacementColumns(const FitProblem& problem, const FitResult& fit, const Linearization& lin,
                                    const std::vector<Eigen::Matrix<double, 3, Eigen::Dynamic>>& dP_dc);

}  // namespace libfit::fit

// Internal to Fit() (fit.cpp): the state its stages share, and the stages.
// Fit() runs them in order: StartValues, Solve, Residuals, Observability,
// Covariance, Estimates; each reads what the earlier ones left in FitState.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "libfit/fit/cost.hpp"
#include "libfit/fit/fit.hpp"
#include "libfit/fit/ties.hpp"
#include "libfit/model/kinematics.hpp"

namespace libfit::fit::internal {

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
inline constexpr double kRadToDeg = 180.0 / M_PI;

// Position of the reflector of group g (model/kinematics.hpp) for given offsets and sag.
inline Eigen::Vector3d NominalP(const DwellGroup& g, double r0, double e, double sag) {
  const double th = g.theta_deg * M_PI / 180.0;
  Eigen::Vector3d P;
  model::ReflectorPosition(g.T_mm, g.x_mm, std::cos(th), std::sin(th), g.z_mm, r0, e, sag, P.data());
  return P;
}

struct FitState {
  FitState(const FitProblem& problem, const FitOptions& options, const FitResult* warm_start,
           const std::vector<char>* mask, FitResult& res)
      : problem(problem), options(options), warm_start(warm_start), mask(mask), res(res) {}

  const FitProblem& problem;
  const FitOptions& options;
  const FitResult* warm_start;    // may be null
  const std::vector<char>* mask;  // may be null
  FitResult& res;                 // Fit()'s result, filled stage by stage

  // Sizes: groups, model variables, model coefficients, stations.
  int G = 0, nv = 0, nc = 0, S = 0;
  std::vector<double>* coef = nullptr;  // res.model's coefficients (taken once: marks the model stale)
  std::optional<CoefficientTies> ties;  // scaling blocks (ties.hpp)
  Eigen::VectorXd start_scales;
  bool have_start = false;              // poses from warm_start

  std::vector<double> inputs;  // model inputs per group (G x nv; z slot: motor z)
  std::vector<int> active;     // groups fitted (mask, finite inputs)
  std::vector<int> per_station;
  std::vector<double> scratch;

  // Leveled stations and the gravity up direction in the robot frame (g_x, g_y).
  std::vector<int> leveled;
  std::array<double, 2> grav{0.0, 0.0};
  double level_sigma_rad = 0.0;

  // Ceres parameter blocks: per station q (x, y, z, w) and t; r0, e.
  std::vector<std::array<double, 4>> qs;
  std::vector<std::array<double, 3>> ts;
  std::array<double, 2> off{0.0, 0.0};
  std::unique_ptr<ceres::LossFunction> loss;
  double threshold = 0.0;      // robust threshold (whitened units), 0 without loss
  ceres::Solver::Summary last;  // the last pass
  std::vector<double*> blocks;  // order of covariance / observability
  std::unique_ptr<ceres::Problem> cp;

  // Parameter bookkeeping (Residuals): free coefficient names, their count, all parameters.
  std::vector<std::string> tangent_names;
  int nt = 0, np = 0;
  // Observability: the non-identifiable directions (tangent units) and their
  // eigenvalues of the column-scaled J^T J (whitened residual units^2).
  std::vector<Eigen::VectorXd> null_directions;
  std::vector<double> null_eigenvalues;

  const double* in_of(int g) const { return inputs.data() + static_cast<std::size_t>(g) * static_cast<std::size_t>(nv); }
  double sag_of(int g, const double* c) {
    return nc > 0 ? SagOf(res.model, in_of(g), c, nullptr, &scratch, options.implicit_sag) : 0.0;
  }
  // The reflector of group g for offsets r0, e (mm) and coefficients c: the
  // sag and the horizontal blocks' displacement (cost.hpp HorizontalOf).
  Eigen::Vector3d P_of(int g, double r0, double e, const double* c, double sag) {
    Eigen::Vector3d P = NominalP(problem.groups[static_cast<std::size_t>(g)], r0, e, sag);
    if (nc > 0 && res.model.HasHorizontal()) {
      const auto h = HorizontalOf(res.model, in_of(g), c, nullptr, &scratch);
      P.x() += h[0];
      P.y() += h[1];
    }
    return P;
  }
};

// Sizes, model and warm-start values, inputs and active groups, then the
// start: closed-form registration, linear solve, gravity. False (with
// res.summary's termination and message) when the fit cannot start.
bool StartValues(const model::Model& spec, FitState& st);
// Ceres over all parameters with the robust loss; writes the solution back to res.
void Solve(FitState& st);
// Per-group residuals, chi^2, parameter names and dof.
void Residuals(FitState& st);
// res.observability from the weighted Jacobian at the solution.
void Observability(FitState& st);
// res.covariance (and coefficient_covariance) from Ceres.
void Covariance(FitState& st);
// res.estimates: readable values with standard deviations.
void Estimates(FitState& st);

}  // namespace libfit::fit::internal

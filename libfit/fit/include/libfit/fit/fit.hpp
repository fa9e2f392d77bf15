// Joint tracker registration and deflection fit (docs/model.md).
//
// Measurement model per dwell group g at station s:
//   P = [T + (r0 + x) cos th - e sin th, (r0 + x) sin th + e cos th, z - sag]
//   M_g ~ R_s P + t_s            (so P_tracker = R_s (P - c_s), c_s = -R_s^T t_s)
// with sag = dz(z, x, th, ...) at the motor position z (the z_mm column), as
// the contract and the simulator define it. Option implicit_sag instead
// solves z = z_r + dz(z_r) (the fork sits at the model's forward kinematics,
// paper Eq. 9-17), the form for which z' = z_r + dz(z_r) compensates exactly;
// the two differ by about dz * d(dz)/dz (~0.1 mm on the paper's robot). Unknowns: R_s (unit quaternion on a
// Ceres manifold), t_s, r0, e and the model's coefficients. The gauge is fixed
// by the convention (theta axis = Z, theta = 0 along +X, z = T = 0 at the
// origin); a model block that can represent a constant sag is refused (it is
// confounded with the stations' vertical offsets), see identify.hpp.
//
// Residuals: (M_g - R_s P - t_s) / sigma_g per axis, a robust loss on the
// 3-D whitened residual with a scale estimated from the data.
//
// Leveled stations (Station::leveled: the tracker's Z is up): R_s maps the
// robot frame to a frame whose Z is gravity's, so R_s = Rz(yaw) R_level
// R_robot, R_level the tracker's leveling error, R_robot the robot's tilt
// from gravity. Two more unknowns, the gravity up direction g in the robot
// frame (shared by all stations: one robot), and per leveled station a prior
// residual (R_s g)_xy / sigma_level (cost.hpp MakeLevelPrior). One leveled
// station makes the robot's tilt observable to within sigma_level; a
// non-leveled station's R_s absorbs it (no prior, no g). Start values
// come from a closed-form registration (Kabsch, no scale) on the nominal
// kinematics and a linear solve; no manual values.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>
#include <string>
#include <vector>

#include "libfit/fit/problem.hpp"
#include "libfit/model/model.hpp"

namespace libfit::fit {

enum class LossKind : int { kNone = 0, kHuber = 1, kCauchy = 2 };
const char* ToString(LossKind k) noexcept;

struct FitOptions {
  LossKind loss = LossKind::kHuber;
  // Robust threshold on the norm of a group's whitened 3-D residual, in
  // robust sigmas (1.4826 MAD of the start residuals). 3.5: about 1 % of
  // clean groups (chi^2 with 3 dof) are down-weighted, mildly.
  double loss_threshold_sigmas = 3.5;
  double loss_scale = 0.0;          // > 0: use this threshold (whitened units) instead of estimating
  int max_iterations = 100;
  double function_tolerance = 1e-12;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  bool fit_model = true;            // false: model coefficients held at the given values
  bool fit_offsets = true;          // false: r0, e held at start values
  bool implicit_sag = false;        // see the header comment
  bool compute_covariance = true;
  bool compute_observability = true;
  // Covariance scaled by the reduced chi^2 (the group sigmas only carry the
  // within-dwell scatter; visit-to-visit scatter shows in chi^2).
  bool scale_covariance = true;
  double null_space_rel_tol = 1e-10;  // eigenvalue / max of the scaled J^T J below this: not identifiable
  int num_threads = 2;
  bool progress = false;            // solver iterations on stderr (terminal only)
  // 1-sigma of a leveled tracker's level (its Z axis against gravity), arc
  // seconds; 0: leveled stations are fitted like any other. Default: 2 arcsec
  // (~10 urad, 0.01 mm/m), of the order of a laser tracker's built-in level
  // (set it from the instrument's data sheet).
  double level_sigma_arcsec = 2.0;

  bool IsValid(std::string* error) const;
};

// Tracker pose: P_tracker = R P + t (t = -R c).
struct StationPose {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();
  bool observed = false;            // the fit had groups of this station
  Eigen::Vector3d c_mm() const { return -(q.conjugate() * t_mm); }
};

struct IterationRecord {
  int iteration = 0;
  double cost = 0.0, gradient_max_norm = 0.0, step_norm = 0.0;
};

struct FitSummary {
  bool usable = false;              // converged or no-progress with a finite cost
  std::string termination;          // CONVERGENCE, NO_CONVERGENCE, FAILURE, USER_SUCCESS, ...
  std::string message;
  int iterations = 0;
  double initial_cost = 0.0, final_cost = 0.0;  // Ceres cost (robust), whitened units
  double time_s = 0.0;
  std::vector<IterationRecord> trace;
  int groups = 0;                   // active groups
  int downweighted_groups = 0;      // beyond the robust threshold at the solution
  double loss_scale = 0.0;          // threshold used (whitened units; 0: no loss)
  double chi2 = 0.0;                // sum of squared whitened residuals of inliers
  int dof = 0;                      // 3 * groups - free parameters
  double reduced_chi2 = 0.0;
  std::string covariance_algorithm;  // SPARSE_QR, DENSE_SVD, or "" when not computed
  std::string covariance_message;
};

struct Estimate {
  std::string name;                 // e.g. "r0_mm", "paper[3]", "station[a.csv#0].c_x_mm"
  double value = 0.0;
  double std_error = 0.0;           // NaN when not available / not identifiable
};

struct Observability {
  std::vector<double> singular_values;   // of the column-scaled weighted Jacobian, descending
  double condition_number = 0.0;
  int rank = 0;
  std::vector<std::string> non_identifiable;  // "direction k: 0.71 paper[0] - 0.70 r0_mm"
};

// Per group, at the solution (every group of the problem, active or not,
// when its station's pose is known).
struct GroupResidual {
  Eigen::Vector3d r_tracker_mm = Eigen::Vector3d::Zero();  // measured - predicted (tracker frame)
  double vertical_mm = 0.0;   // measured - predicted height in the robot frame (+: fork higher than model)
  double sag_mm = 0.0;        // model sag at the group (z - z_r)
  double measured_sag_mm = 0.0;  // z - measured height (the uncompensated error, sign: low > 0)
  double weight = 1.0;        // robust weight (1 = full)
  bool active = false;        // in the fit
  bool has_pose = false;      // station pose known; residuals meaningful
};

// The robot's tilt from gravity (leveled stations only) as the rise of the
// robot's XY plane: a point at robot (X, Y, 0) is (X sx + Y sy) / 1000 mm
// higher than the origin, in the gravity frame.
struct RobotTilt {
  bool estimated = false;           // at least one leveled station was fitted
  int leveled_stations = 0;
  double level_sigma_arcsec = 0.0;  // the prior used
  double slope_x_mm_per_m = 0.0, slope_y_mm_per_m = 0.0;
  double slope_x_std_mm_per_m = std::numeric_limits<double>::quiet_NaN();
  double slope_y_std_mm_per_m = std::numeric_limits<double>::quiet_NaN();
  // Per leveled station (FitProblem order): the angle between its Z axis and
  // the fitted gravity direction (arcsec), its prior's residual; many level
  // sigmas mean the station was not leveled as its log says, or moved.
  std::vector<int> stations;
  std::vector<double> level_residual_arcsec;
  double angle_deg() const noexcept;  // tilt of the theta axis from vertical
};

struct FitResult {
  model::Model model;                     // fitted coefficients
  std::vector<StationPose> poses;         // per FitProblem::stations
  double r0_mm = 0.0, e_mm = 0.0;
  RobotTilt robot_tilt;
  FitSummary summary;
  // Parameter order of covariance/observability (tangent space): per station
  // rot_x, rot_y, rot_z, t_x, t_y, t_z (mm); with
  // leveled stations gravity_x, gravity_y (rad); r0, e; model coefficients.
  // Fixed parameters are left out.
  // Rotation tangent rot_x..z = d (rad; Ceres EigenQuaternionManifold, q stored
  // x, y, z, w): q' = [cos|d|, sin|d| d/|d|] * q, a left (tracker-frame)
  // perturbation, d HALF the rotation vector (not Ceres' angle-axis): the
  // rotvec_*_deg estimates (angle-axis of q) carry sd 2 sd(d).
  std::vector<std::string> parameter_names;
  Eigen::MatrixXd covariance;             // scaled; empty when not computed
  std::vector<Estimate> estimates;        // readable: rotations in deg, c_s in mm, r0, e, coefficients
  Eigen::MatrixXd coefficient_covariance;  // model coefficients only (num_coefficients^2), mm^2
  // The directions the covariance leaves out (rank-deficient fits: the
  // pseudo-inverse gives them no variance), in model coefficients: each
  // column is the change of the coefficients along one non-identifiable
  // direction that moves the whitened residuals by one unit, scaled like
  // the covariance (inf when nothing constrains it). Add (row . column)^2 to
  // a prediction's variance; empty when the fit has full rank.
  Eigen::MatrixXd coefficient_null_directions;
  Observability observability;
  std::vector<GroupResidual> residuals;   // per FitProblem::groups
  double rms_vertical_mm = 0.0, max_abs_vertical_mm = 0.0;  // over active groups

  // Predicted dz (mm) and its standard deviation at a model input vector
  // (Model slots: z_r, x, theta, channels). NaN sigma without covariance.
  double Dz(const double* in) const noexcept { return model.Evaluate(in); }
  double DzSigma(const double* in) const;
  double CoefficientStdError(int k) const;
};

// The solver's own messages (Ceres, through glog) go to stderr only when
// verbose; otherwise errors only. Process-wide; call before fitting.
void SetSolverLogging(bool verbose) noexcept;

// Fits problem with the model structure of spec (its coefficients are the
// start when warm_start is null and fit_model is false). mask (may be null):
// groups with mask[g] == 0 are left out (hold-out). warm_start: start values
// (poses, r0, e, and coefficients of the blocks with the same name and size).
// Never throws on data: a failed fit has summary.usable == false and a message.
// Throws std::invalid_argument on invalid options, a model variable that no
// channel provides, or a mask of the wrong size.
FitResult Fit(const FitProblem& problem, const model::Model& spec, const FitOptions& options,
              const FitResult* warm_start = nullptr, const std::vector<char>* mask = nullptr);

// The model input vector of group g for model (z slot = z_mm of the group,
// i.e. the motor position; use with model.Forward). Variables map to
// FitProblem channels by name. Throws std::invalid_argument if one is missing.
std::vector<int> ModelChannelMap(const FitProblem& problem, const model::Model& model);

// Closed-form rigid registration (Kabsch, no scale; Eigen::umeyama): R, t minimising
// sum |dst - (R src + t)|^2. Returns false for fewer than 3 or collinear points.
bool Kabsch(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
            Eigen::Quaterniond* R, Eigen::Vector3d* t);

}  // namespace libfit::fit

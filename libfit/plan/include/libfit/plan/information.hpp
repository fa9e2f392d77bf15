// The information a set of tracker dwells carries about the deflection model:
// the fit's measurement model (fit/fit.hpp) linearised at the nominal
// kinematics, with every nuisance the fit estimates beside the model.
//
// Per dwell at station s (robot frame; the tracker frame differs by a
// rotation, which leaves isotropic noise isotropic):
//   P   = [T + (r0 + x) cos th - e sin th, (r0 + x) sin th + e cos th, z - dz]
//   dP  = w_s x P + dt_s + dP/dr0 dr0 + dP/de de - e_z sum_k f_k(z, x, th, ...) dc_k
// with w_s, t_s the station's small rotation (rad) and translation (mm), r0, e
// the reflector offsets (mm) and f_k = Model::DesignRow, each of the three
// axes whitened by the dwell's standard error
//   sigma = sqrt((point_um + point_um_per_m * |P - c_s|)^2 / n + dwell_um^2) / 1000 mm,
//   n = floor((dwell_s - settle_s) * sample_rate_hz) settled samples.
// Information M = sum J^T J; the coefficients' covariance is the block of
// M^-1 (the station poses and r0, e profiled out), var dz(v) = f(v)^T C f(v).
#pragma once

#include <Eigen/Core>

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "libfit/model/model.hpp"
#include "libfit/plan/request.hpp"
#include "libfit/sim/scenario.hpp"

namespace libfit::plan {

// A dwell the tracker measures (or an envelope point: station, dwell unused).
struct Pose {
  double z_mm = 0.0, x_mm = 0.0, theta_deg = 0.0, T_mm = 0.0;
  int station = 0;
  int pass = 0;          // index into the load cases (PassSpec)
  double dwell_s = 4.0;
};

class InformationModel {
 public:
  // Throws std::invalid_argument when a model variable is neither z_mm,
  // x_mm, theta_deg, T_mm, payload_kg nor arm_id.
  InformationModel(model::Model m, const sim::Scenario& s, std::vector<PassSpec> passes, const Noise& noise);

  int num_stations() const noexcept { return static_cast<int>(stations_.size()); }
  int num_nuisance() const noexcept { return 6 * num_stations() + 2; }
  int num_coefficients() const noexcept { return model_.num_coefficients(); }
  int num_parameters() const noexcept { return num_nuisance() + num_coefficients(); }
  // Order: per station rot_x, rot_y, rot_z (rad), t_x, t_y, t_z (mm); r0_mm, e_mm; coefficients.
  const std::vector<std::string>& parameter_names() const noexcept { return names_; }
  const model::Model& model() const noexcept { return model_; }
  const std::vector<PassSpec>& passes() const noexcept { return passes_; }

  // Model input slots of a pose.
  void Inputs(const Pose& p, double* in) const;
  // Settled samples of a dwell and the standard error per axis of its mean (mm).
  int Samples(const Pose& p) const;
  double SigmaMm(const Pose& p) const;
  // Whitened Jacobian of one dwell, 3 x num_parameters().
  Eigen::MatrixXd Block(const Pose& p) const;
  // f(v): d(dz)/d(coefficients) at a pose, num_coefficients().
  Eigen::VectorXd DzRow(const Pose& p) const;
  // sum over poses of Block^T Block.
  Eigen::MatrixXd Information(const std::vector<Pose>& poses) const;

 private:
  model::Model model_;
  std::vector<sim::Station> stations_;
  std::vector<PassSpec> passes_;
  Noise noise_;
  double r0_mm_ = 0.0, e_mm_ = 0.0, rate_hz_ = 10.0;
  std::vector<int> slot_kind_;  // per model slot: 0 z, 1 x, 2 theta, 3 T, 4 payload, 5 arm
  std::vector<std::string> names_;
};

// The envelope the prediction is judged over: a grid, row-major, last axis
// fastest (as the truth grid of `deflect simulate`).
struct EnvelopeGrid {
  std::vector<std::pair<std::string, std::vector<double>>> axes;  // z_mm, x_mm, theta_deg [, T_mm] [, pass]
  std::vector<Pose> points;
};
// T_mm is an axis when the model reads it, pass when it reads payload_kg or arm_id.
EnvelopeGrid MakeEnvelope(const GridSpec& g, const InformationModel& im);
// (1 / N) sum f f^T over the envelope points (num_coefficients^2).
Eigen::MatrixXd EnvelopeMoment(const InformationModel& im, const EnvelopeGrid& env);

struct Prediction {
  bool identifiable = false;
  int parameters = 0;                    // of the stations that have dwells, r0, e and the coefficients
  int rank = 0;                          // of their information (column-scaled, eigenvalues > 1e-10 of the largest)
  std::vector<std::string> null_directions;  // what the dwells leave undetermined
  std::vector<double> sigma_mm;          // predicted sd of dz per envelope point (NaN when not identifiable)
  double max_sigma_mm = std::numeric_limits<double>::quiet_NaN();
  double rms_sigma_mm = std::numeric_limits<double>::quiet_NaN();
  Eigen::MatrixXd coefficient_covariance;  // mm^2
};

// The prediction of a set of dwells (no regularisation).
Prediction Predict(const InformationModel& im, const std::vector<Pose>& poses, const EnvelopeGrid& env);

}  // namespace libfit::plan

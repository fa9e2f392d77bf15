// The simulated robot's true static deflection: the paper's model (Eq. 5-8,
// via model::PaperModel) plus the effects beyond it (scenario.hpp, Effects).
//
//   fork   = (paper(z, x, theta) + c3 (x/xm)^3 + c4 (x/xm)^4) * (1 + k payload) * scale[arm]
//   static = fork + rail(T) + z_error(z) + drift(t) + backlash(x direction)
//
// dz is the downward sag in mm (docs/model.md). "Compensable" is the part
// a controller can know from its channels (fork + rail + z_error); drift and
// backlash are nuisances. The fork part passes through the vibration mode in
// the simulator; the rest acts on the measured point directly.
#pragma once

#include "libfit/model/model.hpp"
#include "libfit/sim/scenario.hpp"

namespace libfit::sim {

struct RobotState {
  double t_s = 0.0;          // time since the start of the program
  double z_mm = 0.0, theta_deg = 0.0, x_mm = 0.0, T_mm = 0.0;
  double payload_kg = 0.0;
  int arm_id = 0;
  int x_direction = -1;      // sign of the last nonzero x velocity (+1 outward)
};

struct SagParts {
  double paper_mm = 0.0;     // the paper's model alone
  double bending_mm = 0.0;   // c3 (x/xm)^3 + c4 (x/xm)^4, before scaling
  double fork_scale = 1.0;   // (1 + k payload) * scale[arm]
  double fork_mm = 0.0;      // (paper + bending) * fork_scale
  double rail_mm = 0.0, z_error_mm = 0.0, drift_mm = 0.0, backlash_mm = 0.0;
  double compensable_mm() const noexcept { return fork_mm + rail_mm + z_error_mm; }
  double total_mm() const noexcept { return compensable_mm() + drift_mm + backlash_mm; }
};

class TrueDeflection {
 public:
  explicit TrueDeflection(const Scenario& s);
  SagParts Evaluate(const RobotState& st) const noexcept;
  // Structure temperature (drives the drift) and the lagged sensor reading
  // without noise (first-order lag, closed form), degC at time t (s from start).
  double StructureTempC(double t_s) const noexcept;
  double SensorTempC(double t_s) const noexcept;
  const model::Model& paper() const noexcept { return paper_; }

 private:
  Scenario s_;
  model::Model paper_;
};

}  // namespace libfit::sim

// Compensation in the loop: the commanded z' for the reference z_r every tick
// (the runtime's default solves z' - dz(z') = z_r; paper Eq. 9 is an option). interp does not depend on libfit::runtime at build time: a controller
// adapts its runtime compensation object to this interface.
#pragma once

namespace libfit::interp {

class ZCompensator {
 public:
  virtual ~ZCompensator() = default;
  // Commanded z' for the reference z_r at arm stroke x and rotation theta.
  // Real-time: noexcept, no allocation; false when it cannot (non-finite,
  // out of envelope): the interpolator then reports kCompensationFailed.
  virtual bool Inverse(double z_r_mm, double x_mm, double theta_deg, double* z_cmd_mm) noexcept = 0;
  // What Inverse would answer for this pose, leaving the state alone (a rate
  // limiter's memory): Interpolator::Load's dry run and start setpoint call
  // this, so loading a program changes nothing a later Inverse returns.
  virtual bool Preview(double z_r_mm, double x_mm, double theta_deg, double* z_cmd_mm) const noexcept = 0;
};

}  // namespace libfit::interp

// Adapter: libfit::runtime::Compensator -> libfit::interp::ZCompensator, the
// compensator in the interpolation loop (docs/runtime.md). Header-only and
// self-contained so that a controller can copy it; libfit::interp itself does
// not depend on libfit::runtime. Real time: Inverse() is noexcept and
// allocates nothing. Preview() (Interpolator::Load's dry run) runs on a copy
// of the compensator taken at construction (construct it after loading),
// with the running compensator's lag states.
#pragma once

#include <array>

#include "libfit/interp/compensator.hpp"
#include "libfit/runtime/compensator.hpp"

namespace deflect {

class LoopCompensator final : public libfit::interp::ZCompensator {
 public:
  static constexpr int kMaxChannels = libfit::runtime::Compensator::kMaxChannels;

  explicit LoopCompensator(libfit::runtime::Compensator* comp) : comp_(comp), probe_(*comp) {}

  // Extra channel k (the order of Compensator::channel_names()), e.g. payload_kg;
  // under LagFilter::kCompensator a lagged channel's slot takes the raw reading.
  void SetChannel(int k, double value) noexcept {
    if (k >= 0 && k < kMaxChannels) channels_[static_cast<std::size_t>(k)] = value;
  }

  // LagFilter::kCompensator: once per control cycle before Interpolator::Tick,
  // dt_s [s] since the previous Step, the readings set with SetChannel.
  libfit::runtime::StepResult Step(double dt_s) noexcept { return comp_->Step(dt_s, channels_.data()); }

  // false (-> interp Status::kCompensationFailed, z_cmd = z_r) for a runtime status < 0.
  bool Inverse(double z_r_mm, double x_mm, double theta_deg, double* z_cmd_mm) noexcept override {
    last_ = comp_->Inverse(z_r_mm, x_mm, theta_deg, channels_.data());
    last_x_mm_ = x_mm;
    last_theta_deg_ = theta_deg;
    if (static_cast<int>(last_.status) < 0) return false;
    *z_cmd_mm = last_.z_cmd_mm;
    return true;
  }

  // Inverse on the copy with a fresh rate limiter and *comp's lag states:
  // *comp keeps its state.
  bool Preview(double z_r_mm, double x_mm, double theta_deg, double* z_cmd_mm) const noexcept override {
    probe_.Reset();
    probe_.CopyLagStates(*comp_);
    const libfit::runtime::InverseResult r = probe_.Inverse(z_r_mm, x_mm, theta_deg, channels_.data());
    if (static_cast<int>(r.status) < 0) return false;
    *z_cmd_mm = r.z_cmd_mm;
    return true;
  }

  // The result of the last Inverse call and the model inputs it was given.
  const libfit::runtime::InverseResult& last() const noexcept { return last_; }
  double last_x_mm() const noexcept { return last_x_mm_; }
  double last_theta_deg() const noexcept { return last_theta_deg_; }
  // dz the interpolator applied on the last call: 0 when it fell back to z_r.
  double applied_dz_mm() const noexcept { return static_cast<int>(last_.status) < 0 ? 0.0 : last_.dz_mm; }

 private:
  libfit::runtime::Compensator* comp_;
  mutable libfit::runtime::Compensator probe_;  // Preview's copy
  std::array<double, kMaxChannels> channels_{};
  libfit::runtime::InverseResult last_{};
  double last_x_mm_ = 0.0, last_theta_deg_ = 0.0;
};

}  // namespace deflect

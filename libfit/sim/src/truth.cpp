#include "libfit/sim/truth.hpp"

#include <cmath>
#include <numbers>

namespace libfit::sim {

namespace {
double SineSum(const std::vector<SineTerm>& terms, double v) noexcept {
  double s = 0.0;
  for (const SineTerm& t : terms)
    s += t.amplitude_mm * std::sin(2.0 * std::numbers::pi * v / t.period_mm + t.phase_deg * std::numbers::pi / 180.0);
  return s;
}
}  // namespace

TrueDeflection::TrueDeflection(const Scenario& s)
    : s_(s), paper_(model::PaperModel(s.robot.x_max_mm, s.robot.z_max_mm, s.robot.deltas_mm)) {}

SagParts TrueDeflection::Evaluate(const RobotState& st) const noexcept {
  const Effects& e = s_.effects;
  SagParts p;
  const double in[3] = {st.z_mm, st.x_mm, st.theta_deg};
  p.paper_mm = paper_.Evaluate(in);
  const double u = st.x_mm / s_.robot.x_max_mm;
  if (e.bending.enabled) p.bending_mm = e.bending.c3_mm * u * u * u + e.bending.c4_mm * u * u * u * u;
  double scale = 1.0;
  if (e.payload.enabled) scale *= 1.0 + e.payload.k_per_kg * st.payload_kg;
  if (e.arm.enabled && st.arm_id >= 0 && st.arm_id < static_cast<int>(e.arm.scale.size())) scale *= e.arm.scale[st.arm_id];
  p.fork_scale = scale;
  p.fork_mm = (p.paper_mm + p.bending_mm) * scale;
  if (e.rail_T.enabled) p.rail_mm = SineSum(e.rail_T.terms, st.T_mm);
  if (e.z_error.enabled) p.z_error_mm = SineSum(e.z_error.terms, st.z_mm);
  if (e.drift.enabled) p.drift_mm = e.drift.mm_per_C * (StructureTempC(st.t_s) - e.drift.ambient_C);
  if (e.backlash.enabled) p.backlash_mm = (st.x_direction > 0 ? 0.5 : -0.5) * e.backlash.delta_mm;
  return p;
}

double TrueDeflection::StructureTempC(double t) const noexcept {
  const auto& d = s_.effects.drift;
  if (t <= 0.0) return d.ambient_C;
  return d.ambient_C + d.rise_C * (1.0 - std::exp(-t / d.tau_s));
}

double TrueDeflection::SensorTempC(double t) const noexcept {
  // y' = (Ts - y) / L, y(0) = ambient, Ts = A + R (1 - exp(-t/tau)):
  // y = A + R [1 - (tau e^{-t/tau} - L e^{-t/L}) / (tau - L)]  (L -> tau: 1 - (1 + t/tau) e^{-t/tau}).
  const auto& d = s_.effects.drift;
  if (t <= 0.0) return d.ambient_C;
  const double tau = d.tau_s, L = d.sensor_lag_s;
  if (L <= 0.0) return StructureTempC(t);
  double g;
  if (std::abs(tau - L) < 1e-9 * tau) {
    g = 1.0 - (1.0 + t / tau) * std::exp(-t / tau);
  } else {
    g = 1.0 - (tau * std::exp(-t / tau) - L * std::exp(-t / L)) / (tau - L);
  }
  return d.ambient_C + d.rise_C * g;
}

}  // namespace libfit::sim

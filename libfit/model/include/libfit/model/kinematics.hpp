// The reflector's position in the robot base frame, written once for every
// caller (fit, diagnosis, simulator, merge) and templated for Ceres jets:
//
//   P = [T + (r0 + x) cos th - e sin th,  (r0 + x) sin th + e cos th,  z - sag]
//
// Base frame: origin on the theta axis at T = 0 and z = 0, +Z up, theta about
// +Z from +X, the traverse along +X. T, x, z, r0, e, sag in mm; theta in rad
// (given as its cosine and sine). r0 is the reflector's radial offset at
// x = 0, e its lateral offset, sag the downward deflection (+ = fork low).
#pragma once

namespace libfit::model {

// Lever arms of the reflector about the carriage (mm): u = rho cos th - e sin th
// (along X relative to the rail carriage) and v = rho sin th + e cos th (= P_y),
// rho = r0 + x. An angular error motion reaches the vertical through them
// (roll about X: EA * v; pitch about Y: -EB * u).
template <typename S>
struct LeverArms {
  S u_mm, v_mm, rho_mm;
};

template <typename S>
inline LeverArms<S> ReflectorLevers(const S& x_mm, const S& cos_th, const S& sin_th, const S& r0_mm,
                                    const S& e_mm) {
  const S rho = r0_mm + x_mm;
  return {rho * cos_th - e_mm * sin_th, rho * sin_th + e_mm * cos_th, rho};
}

// P (3 values, mm) of the contract's kinematics.
template <typename S>
inline void ReflectorPosition(const S& T_mm, const S& x_mm, const S& cos_th, const S& sin_th, const S& z_mm,
                              const S& r0_mm, const S& e_mm, const S& sag_mm, S* P) {
  const LeverArms<S> l = ReflectorLevers(x_mm, cos_th, sin_th, r0_mm, e_mm);
  P[0] = T_mm + l.u_mm;
  P[1] = l.v_mm;
  P[2] = z_mm - sag_mm;
}

}  // namespace libfit::model

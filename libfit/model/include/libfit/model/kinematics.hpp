// The reflector's position in the robot base frame, written once for every
// caller (fit cost and registration, simulator, merge, planner, the
// interpolator's cylindrical kinematics) and templated for Ceres jets:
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

// dP/dq (mm per unit of q) for q = (T, x, theta [rad], z, r0, e, sag), as
// columns J[i][k] = dP_i/dq_k; tests/fit/kinematics_test.cpp checks it
// against Ceres jets and central differences.
inline constexpr int kReflectorT = 0, kReflectorX = 1, kReflectorTheta = 2, kReflectorZ = 3, kReflectorR0 = 4,
                     kReflectorE = 5, kReflectorSag = 6, kReflectorParams = 7;
template <typename S>
inline void ReflectorJacobian(const S& x_mm, const S& cos_th, const S& sin_th, const S& r0_mm, const S& e_mm,
                              S J[3][kReflectorParams]) {
  const LeverArms<S> l = ReflectorLevers(x_mm, cos_th, sin_th, r0_mm, e_mm);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < kReflectorParams; ++k) J[i][k] = S(0);
  J[0][kReflectorT] = S(1);
  J[0][kReflectorX] = J[0][kReflectorR0] = cos_th;
  J[1][kReflectorX] = J[1][kReflectorR0] = sin_th;
  J[0][kReflectorTheta] = -l.v_mm;
  J[1][kReflectorTheta] = l.u_mm;
  J[2][kReflectorZ] = S(1);
  J[0][kReflectorE] = -sin_th;
  J[1][kReflectorE] = cos_th;
  J[2][kReflectorSag] = S(-1);
}

}  // namespace libfit::model

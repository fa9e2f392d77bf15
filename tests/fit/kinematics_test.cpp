// The reflector kinematics (contract section 2, libfit/model/kinematics.hpp),
// the one formula every module calls: its Jacobian against Ceres jets
// through the templated ReflectorPosition and against central differences.
#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "libfit/model/kinematics.hpp"
#include "sweep.hpp"

namespace libfit::model {
namespace {

using Jet = ceres::Jet<double, kReflectorParams>;

// P(q) for q = (T, x, theta [rad], z, r0, e, sag), mm.
template <typename S>
void PositionOf(const S* q, S* P) {
  using std::cos;
  using std::sin;
  ReflectorPosition(q[kReflectorT], q[kReflectorX], cos(q[kReflectorTheta]), sin(q[kReflectorTheta]), q[kReflectorZ],
                    q[kReflectorR0], q[kReflectorE], q[kReflectorSag], P);
}

TEST(ReflectorKinematics, PositionAtKnownPoses) {
  // theta = 90 deg: the arm along +Y, the lateral offset along -X.
  const double q[kReflectorParams] = {100.0, 50.0, M_PI / 2, 200.0, 300.0, 10.0, 0.5};
  double P[3];
  PositionOf(q, P);
  EXPECT_NEAR(P[0], 100.0 - 10.0, 1e-12);
  EXPECT_NEAR(P[1], 350.0, 1e-12);
  EXPECT_DOUBLE_EQ(P[2], 199.5);
}

TEST(ReflectorKinematics, JacobianMatchesJetsAndDifferences) {
  std::mt19937_64 rng(libfit::test::Seed());
  std::uniform_real_distribution<double> mm(-2000.0, 2000.0), ang(-4.0, 4.0), small(-50.0, 50.0);
  for (int sweep = 0; sweep < libfit::test::Sweeps(); ++sweep) {
    const double q[kReflectorParams] = {mm(rng), mm(rng), ang(rng), mm(rng), small(rng) + 300.0, small(rng), small(rng) / 10};
    double J[3][kReflectorParams];
    ReflectorJacobian(q[kReflectorX], std::cos(q[kReflectorTheta]), std::sin(q[kReflectorTheta]), q[kReflectorR0],
                      q[kReflectorE], J);
    Jet qj[kReflectorParams], Pj[3];
    for (int k = 0; k < kReflectorParams; ++k) qj[k] = Jet(q[k], k);
    PositionOf(qj, Pj);
    double P[3];
    PositionOf(q, P);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(Pj[i].a, P[i], 1e-9) << "jet and double values differ, row " << i;
      for (int k = 0; k < kReflectorParams; ++k) {
        EXPECT_NEAR(J[i][k], Pj[i].v[k], 1e-9 * (1.0 + std::fabs(J[i][k]))) << "row " << i << " column " << k;
        double qp[kReflectorParams], qm[kReflectorParams], Pp[3], Pm[3];
        const double h = k == kReflectorTheta ? 1e-6 : 1e-4;
        for (int m = 0; m < kReflectorParams; ++m) qp[m] = qm[m] = q[m];
        qp[k] += h;
        qm[k] -= h;
        PositionOf(qp, Pp);
        PositionOf(qm, Pm);
        EXPECT_NEAR(J[i][k], (Pp[i] - Pm[i]) / (2 * h), 1e-5 * (1.0 + std::fabs(J[i][k]))) << "row " << i << " column " << k;
      }
    }
  }
}

}  // namespace
}  // namespace libfit::model

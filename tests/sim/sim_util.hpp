// Shared helpers of the simulator tests: small fast scenarios and an
// independent reconstruction of the sag from the tracker measurement.
#pragma once

#include <array>
#include <cmath>
#include <numbers>
#include <vector>

#include "libfit/io/log.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/sim/scenario.hpp"
#include "libfit/sim/simulator.hpp"

namespace simtest {

// A short program: 3 z levels, 4 x stops, 2.5 s dwell, 20 Hz, two stations.
inline libfit::sim::Scenario Small() {
  libfit::sim::Scenario s = libfit::sim::ParseScenario(nlohmann::json::object(), "<test>");
  s.program.sample_rate_hz = 20.0;
  s.program.z_mm = {0.0, 1200.0, 2400.0};
  s.program.x_steps = 4;
  s.program.dwell_s = 3.5;
  s.program.station_change_s = 5.0;
  return s;
}

inline libfit::sim::Scenario Quiet(libfit::sim::Scenario s) {
  s.tracker.noise_um = 0.0;
  s.tracker.noise_um_per_m = 0.0;
  s.tracker.beam_breaks_per_min = 0.0;
  s.tracker.outlier_rate = 0.0;
  s.tracker.relock_samples = 0;
  return s;
}

// Base-frame point from a tracker measurement with the truth pose: P = R^T P_t + c.
inline std::array<double, 3> BaseFromTracker(const libfit::sim::Station& st, double X, double Y, double Z) {
  const auto R = st.Rotation();
  const double Pt[3] = {X, Y, Z};
  std::array<double, 3> P{};
  for (int i = 0; i < 3; ++i) P[i] = R[0][i] * Pt[0] + R[1][i] * Pt[1] + R[2][i] * Pt[2] + st.position_mm[i];
  return P;
}

// Measured sag of row i (z - P_z); NaN if no measurement.
inline double MeasuredSag(const libfit::sim::Scenario& s, const libfit::io::Log& log, std::size_t i) {
  if (log.valid[i] == 0 || !std::isfinite(log.Z_mm[i])) return std::nan("");
  const auto P = BaseFromTracker(s.stations[static_cast<std::size_t>(log.station[i])], log.X_mm[i], log.Y_mm[i], log.Z_mm[i]);
  return log.z_mm[i] - P[2];
}

// The paper model (Eq. 5-8) evaluated without model::Model/Basis: the closed
// form sextic per z node row (paper.hpp), quadratic Lagrange in z, (x/x_m)^2.
inline double PaperIndependent(const libfit::sim::Scenario& s, double z, double x, double theta_deg) {
  const double pi = std::numbers::pi;
  double th = std::fmod(theta_deg + 180.0, 360.0);
  if (th < 0) th += 360.0;
  th = (th - 180.0) * pi / 180.0;  // [-pi, pi)
  double f[3];
  for (int i = 0; i < 3; ++i) {
    std::array<double, 4> d{};
    for (int j = 0; j < 4; ++j) d[j] = s.robot.deltas_mm[i][j];
    f[i] = libfit::model::EvaluateSextic(libfit::model::PaperSexticCoefficients(d), th);
  }
  const double zm = s.robot.z_max_mm, z1 = 0.0, z2 = zm / 2, z3 = zm;
  const double L1 = (z - z2) * (z - z3) / ((z1 - z2) * (z1 - z3));
  const double L2 = (z - z1) * (z - z3) / ((z2 - z1) * (z2 - z3));
  const double L3 = (z - z1) * (z - z2) / ((z3 - z1) * (z3 - z2));
  const double u = x / s.robot.x_max_mm;
  return u * u * (L1 * f[0] + L2 * f[1] + L3 * f[2]);
}

inline double SineSum(const std::vector<libfit::sim::SineTerm>& terms, double v) {
  double r = 0.0;
  for (const auto& t : terms) r += t.amplitude_mm * std::sin(2 * std::numbers::pi * v / t.period_mm + t.phase_deg * std::numbers::pi / 180);
  return r;
}

// Least squares y ~ X b (columns of X), normal equations with Gaussian elimination.
inline std::vector<double> LeastSquares(const std::vector<std::vector<double>>& X, const std::vector<double>& y) {
  const std::size_t p = X.size();
  std::vector<std::vector<double>> A(p, std::vector<double>(p + 1, 0.0));
  for (std::size_t a = 0; a < p; ++a) {
    for (std::size_t b = 0; b < p; ++b)
      for (std::size_t i = 0; i < y.size(); ++i) A[a][b] += X[a][i] * X[b][i];
    for (std::size_t i = 0; i < y.size(); ++i) A[a][p] += X[a][i] * y[i];
  }
  for (std::size_t c = 0; c < p; ++c) {
    std::size_t piv = c;
    for (std::size_t r = c + 1; r < p; ++r)
      if (std::abs(A[r][c]) > std::abs(A[piv][c])) piv = r;
    std::swap(A[c], A[piv]);
    for (std::size_t r = 0; r < p; ++r) {
      if (r == c) continue;
      const double m = A[r][c] / A[c][c];
      for (std::size_t k = c; k <= p; ++k) A[r][k] -= m * A[c][k];
    }
  }
  std::vector<double> b(p);
  for (std::size_t c = 0; c < p; ++c) b[c] = A[c][p] / A[c][c];
  return b;
}

}  // namespace simtest

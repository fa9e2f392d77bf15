// `deflect simulate`: what a field engineer records with a laser tracker on
// the robot, with its ground truth.
//
// Physics per sample at time t (program time, s):
//   fork sag y(t): y'' + 2 zeta w y' + w^2 y = w^2 u(t), u = fork(t) (1 + a_z/g)
//                  + coupling a_x (x/xm)   (RK4, steps <= 1 ms; y = u when vibration is off)
//   sag(t)       = y(t) + rail + z_error + drift + backlash           (truth.hpp)
//   P            = [T + (r0+x) cos th - e sin th, (r0+x) sin th + e cos th, z - sag]
//   P_tracker    = R_s (P - c_s) + noise (sigma = noise_um + noise_um_per_m * |P - c_s|, per axis)
//                  + re-lock glitch on the first samples after a gap + sparse gross outliers.
// No measurement while the station cannot see theta, during beam breaks and
// while the tracker is relocated between stations.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libfit/io/log.hpp"
#include "libfit/sim/scenario.hpp"

namespace libfit::sim {

// Per-row ground truth (one per row of SimOutput::log).
struct TruthRow {
  double t_s = 0.0;
  io::SampleClass sample_class = io::SampleClass::kSettled;
  bool outlier = false;
  int station = 0;
  int x_direction = -1;
  double sag_static_mm = 0.0;  // static sag, every term (compensable + drift + backlash)
  double sag_mm = 0.0;         // actual sag at t (fork through the vibration mode)
  double compensable_mm = 0.0; // fork + rail + z_error (the truth grid's quantity)
  double paper_mm = 0.0, fork_mm = 0.0, rail_mm = 0.0, z_error_mm = 0.0, drift_mm = 0.0, backlash_mm = 0.0;
  double temp_struct_C = 0.0;
  double X_true_mm = 0.0, Y_true_mm = 0.0, Z_true_mm = 0.0;  // noise-free tracker frame
  double sigma_mm = 0.0;       // configured noise sigma per axis at this distance
  double glitch_mm = 0.0;      // magnitude of the re-lock glitch (0 if none)
};

struct SimOptions {
  bool split = false;  // also build tracker_log and controller_log
};

struct SimOutput {
  io::Log log;             // combined log (docs/formats.md)
  io::Log tracker_log;     // split: t_s, X/Y/Z, valid, station (tracker clock = t_s + clock_offset_s when written)
  io::Log controller_log;  // split: t_s, axes, channels, at the controller's own sample instants
  double clock_offset_s = 0.0;
  std::vector<TruthRow> rows;
  nlohmann::json truth;    // the truth file (format deflect-truth/1)
};

SimOutput Simulate(const Scenario& s, std::uint64_t seed, const SimOptions& options = {});

// The truth grid of the compensable static sag (JSON "grid" of the truth file):
// axes z_mm, x_mm, theta_deg [, T_mm] [, payload_kg] [, arm_id]; dz row-major, last axis fastest.
nlohmann::json TruthGrid(const Scenario& s);

// Per-row truth as CSV (all numeric; `class` is the io::SampleClass code:
// 0 settled, 1 no measurement, 2 dynamic, 3 re-lock).
void WriteTruthRows(std::ostream& out, const std::vector<TruthRow>& rows);
void WriteTruthRowsFile(const std::string& path, const std::vector<TruthRow>& rows);

}  // namespace libfit::sim

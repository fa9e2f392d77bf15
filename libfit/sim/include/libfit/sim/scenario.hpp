// A simulation scenario (`deflect simulate SCENARIO.json`): robot, motion
// program, tracker stations and effects beyond the paper's model. Every field
// has a default (the paper's LTR-AD7FL1, Table 3); a scenario file overrides
// any subset. Unknown keys, wrong types and out-of-range values are errors.
// See data/README.md for the file format with an example.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libfit/model/paper.hpp"

namespace libfit::sim {

struct AxisLimits {
  double v_max = 0.0;  // per second, axis units (mm or deg)
  double a_max = 0.0;  // per second^2
};

struct Vibration {
  bool enabled = true;
  double freq_hz = 3.0;      // undamped natural frequency of the fork's vertical mode
  double damping = 0.1;      // damping ratio zeta (lightly damped: envelope 15 % after 1 s at 3 Hz)
  // Inertial load of the arm acceleration on the fork, mm per m/s^2 at full stroke.
  double accel_coupling_mm_per_m_s2 = 0.3;
};

struct Robot {
  std::string id = "LTR-AD7FL1";
  double x_max_mm = 3697.0, z_max_mm = 2400.0, T_max_mm = 7000.0;
  double theta_min_deg = -180.0, theta_max_deg = 270.0;  // allowed commanded range
  double r0_mm = 850.0, e_mm = 35.0;                      // reflector offsets (docs/model.md)
  model::Deltas deltas_mm = {{{19.0, 18.2, 17.5, 18.6},   // z = 0,    theta = -90, 0, 90, 180
                              {15.6, 14.9, 14.2, 15.2},   // z = z_m/2
                              {8.9, 9.6, 8.2, 9.1}}};     // z = z_m
  AxisLimits z{1100.0, 2000.0}, theta{180.0, 270.0}, x{3200.0, 6400.0}, T{1500.0, 1500.0};
  Vibration vibration;
};

struct Pass {
  double payload_kg = 0.0;
  int arm_id = 0;
};

// Fast back-and-forth arm sweeps (paper Section 4.2: 3.2 m/s over 3.12 m).
struct Sweep {
  double z_mm = 0.0, theta_deg = 0.0, T_mm = 0.0;
  double x_from_mm = 300.0, x_to_mm = 3420.0;
  double speed_mm_s = 3200.0, accel_mm_s2 = 6400.0;
  int cycles = 2;
  double dwell_s = 4.0;  // after the sweeps, before retracting
};

// One stop of an explicit program (Program::poses): move there (every axis a
// trapezoid, all starting together), then hold for dwell_s. A stop with
// dwell_s = 0 is a via point (e.g. the approach from one side).
struct Stop {
  double z_mm = 0.0, x_mm = 0.0, theta_deg = 0.0, T_mm = 0.0;
  double dwell_s = 0.0;
  int station = 0;             // the tracker station measuring (a change relocates it first)
  double payload_kg = 0.0;
  int arm_id = 0;
  bool measure = true;         // false: no tracker measurement during this stop (e.g. loading glass)
};

struct Program {
  double sample_rate_hz = 50.0;
  double start_time_s = 0.0;
  std::vector<double> theta_deg = {-90.0, 0.0, 90.0, 180.0};
  std::vector<double> z_mm = {0.0, 600.0, 1200.0, 1800.0, 2400.0};
  std::vector<double> T_mm = {0.0};
  int x_steps = 5;              // stop positions 0 .. x_max (inclusive), extend then retract
  double dwell_s = 4.0;         // at each stop
  double speed_fraction = 0.5;  // of v_max for the stop-and-go grid
  double station_change_s = 30.0;  // tracker relocation between stations (no measurement)
  std::vector<Pass> passes = {Pass{}};
  std::vector<Sweep> sweeps;    // default none
  // Explicit program (e.g. from `deflect plan`): when not empty, the program
  // is these stops in order, and the grid keys above (theta_deg, z_mm, T_mm,
  // x_steps, passes) and sweeps are not used. It starts retracted (x = 0) at
  // the first stop's z, theta, T.
  std::vector<Stop> poses;

  // T positions (grid: T_mm; sweeps not included) and load cases the program
  // visits (grid: passes), in first-visit order.
  std::vector<double> VisitedT() const;
  std::vector<Pass> VisitedPasses() const;
};

struct Station {
  std::array<double, 3> position_mm{0.0, 0.0, 0.0};  // c_s in the robot base frame
  // R_s = Rx(roll) * Ry(pitch) * Rz(yaw): P_tracker = R_s (P - c_s) (docs/model.md).
  double yaw_deg = 0.0, pitch_deg = 0.0, roll_deg = 0.0;
  // Line of sight: the station sees the reflector while the wrapped
  // theta - center is within +-half_width (the robot body hides the rest).
  double sector_center_deg = 0.0, sector_half_width_deg = 180.0;

  std::array<std::array<double, 3>, 3> Rotation() const;
  bool Sees(double theta_deg) const;
};

struct Tracker {
  double noise_um = 10.0, noise_um_per_m = 3.0;  // sigma per axis = noise_um + noise_um_per_m * distance
  double beam_breaks_per_min = 0.5;
  double beam_break_min_s = 0.2, beam_break_max_s = 2.0;
  int relock_samples = 3;                        // glitched samples after each re-lock
  double relock_error_min_mm = 0.05, relock_error_max_mm = 0.5;
  double outlier_rate = 0.0005;                  // per measured sample
  double outlier_min_mm = 1.0, outlier_max_mm = 20.0;
};

struct SineTerm {
  double amplitude_mm = 0.0, period_mm = 1000.0, phase_deg = 0.0;
};

struct Effects {
  struct Bending {  // dz += (c3 (x/xm)^3 + c4 (x/xm)^4) * fork scale
    bool enabled = false;
    double c3_mm = 1.5, c4_mm = 0.0;
  } bending;
  struct Payload {  // fork sag *= 1 + k payload_kg (channel payload_kg)
    bool enabled = false;
    double k_per_kg = 0.003;
  } payload;
  struct Rail {  // dz += sum a sin(2 pi T / period + phase) (channel T_mm)
    bool enabled = false;
    std::vector<SineTerm> terms = {{0.3, 5000.0, 20.0}, {0.12, 1700.0, 70.0}};
  } rail_T;
  struct Drift {  // dz += mm_per_C (Ts(t) - ambient); Ts = ambient + rise (1 - exp(-t/tau)); temp_C lags Ts
    bool enabled = false;
    double mm_per_C = 0.06, rise_C = 6.0, tau_s = 600.0, sensor_lag_s = 60.0;
    double ambient_C = 21.0, sensor_noise_C = 0.02;
  } drift;
  struct Backlash {  // dz += +delta/2 after x moved outward, -delta/2 after inward
    bool enabled = false;
    double delta_mm = 0.3;
  } backlash;
  struct Arm {  // fork sag *= scale[arm_id] (channel arm_id)
    bool enabled = false;
    std::vector<double> scale = {1.0, 1.06};
  } arm;
  struct ZError {  // dz += sum a sin(2 pi z / period + phase), independent of x
    bool enabled = false;
    std::vector<SineTerm> terms = {{0.25, 1600.0, 30.0}, {0.1, 700.0, 0.0}};
  } z_error;
};

struct Classes {
  double settle_s = 2.0;  // truth class "dynamic" until this long after motion
};

struct Split {
  double clock_offset_s = 12.3456;     // tracker clock = controller clock + offset
  double controller_rate_hz = 0.0;     // 0: same as the tracker
  double controller_phase_s = 0.0137;  // controller sample instants: start + phase + k / rate
};

struct Scenario {
  Robot robot;
  Program program;
  std::vector<Station> stations;  // default: two stations (DefaultStations())
  Tracker tracker;
  Effects effects;
  Classes classes;
  Split split;
  std::vector<std::string> write_channels;  // extra channels written even when no effect uses them

  // Channels the log carries beyond the contract's columns.
  bool WritesPayload() const;
  bool WritesArm() const;
  bool WritesTemperature() const;
};

std::vector<Station> DefaultStations();

// Parses a scenario; `file` names the source in errors (InputError with the
// JSON pointer of the offending key in the message; no line/column: no text).
Scenario ParseScenario(const nlohmann::json& j, const std::string& file);
// As ParseScenario, errors also carry the line:column of the offending value.
Scenario ReadScenarioFile(const std::string& path);
// Every field, defaults included (echoed in the truth file); parses back to the same scenario.
nlohmann::json ToJson(const Scenario& s);

}  // namespace libfit::sim

// A calibration-run planning request (`deflect plan`, format
// deflect-plan-request/1, docs/formats.md): the robot, its stations and the
// tracker (a scenario, sim/scenario.hpp), the model class to calibrate, the
// candidate poses, the envelope the predicted dz uncertainty is judged over,
// the tracker noise and the time budget. Every key is optional; unknown keys,
// wrong types and out-of-range values are InputErrors naming the JSON pointer.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "libfit/model/model.hpp"
#include "libfit/sim/scenario.hpp"

namespace libfit::io {
class LocatedJson;
}

namespace libfit::plan {

enum class Criterion : int {
  kI = 0,  // I-optimal: least mean predicted var(dz) over the envelope grid
  kD = 1,  // Ds-optimal: largest det of the model coefficients' information (station poses, r0, e profiled out)
};
const char* ToString(Criterion c) noexcept;

enum class ExchangeMode : int {
  kAuto = 0,        // Fedorov when the candidate set is small enough, else coordinate exchange
  kFedorov = 1,     // every candidate is tried against every design pose
  kCoordinate = 2,  // candidates differing from the design pose in one coordinate (z, x, theta, T, station, pass)
};
const char* ToString(ExchangeMode m) noexcept;

// One model block to calibrate (the model is their sum). Names follow the
// blocks the fit and the diagnosis use.
struct BlockSpec {
  std::string kind = "paper";  // paper | general | bending | rail_T | z_error | payload | arm
  // general: (x/x_m)^x_powers (x) (z/z_m)^z_powers (x) theta basis; bending: (x/x_m)^x_powers.
  std::vector<int> x_powers = {2};
  std::vector<int> z_powers = {0, 1, 2};
  std::string theta_basis = "fourier";  // general: fourier | periodic_spline | paper_sextic
  int theta_order = 2;                  // fourier: harmonics; periodic_spline: nodes
  int functions = 3;                    // rail_T, z_error: v/v_max (x) Chebyshev with this many functions
};

struct Approach {
  // Per axis (sim::Axis order z, theta, x, T): +1 every measured pose is
  // approached from below (the axis moves up into it), -1 from above, 0 any.
  int direction[4] = {0, 0, +1, 0};
  double overtravel_mm = 20.0;   // z, x, T: how far the via point lies before the pose
  double overtravel_deg = 2.0;   // theta
};

struct PassSpec {
  double payload_kg = 0.0;
  int arm_id = 0;
};

struct Noise {
  double point_um = 10.0;        // per axis, per sample: point_um + point_um_per_m * distance to the station
  double point_um_per_m = 3.0;
  double dwell_um = 0.0;         // per axis, per dwell: repeatability floor that averaging does not remove
  double settle_s = 1.5;         // samples after this long since the motion count (the fit's classification)
};

// Levels of a planning grid; an empty list takes its default (see
// ResolveCandidates / ResolveEnvelope).
struct GridSpec {
  std::vector<double> theta_deg;  // directions
  std::vector<double> z_mm, x_mm, T_mm;
  int z_levels = 9, x_levels = 9;  // equally spaced levels when z_mm / x_mm are not given
};

struct PlanRequest {
  sim::Scenario scenario;         // robot, axes, stations, tracker, sample rate, speed, station change
  std::string scenario_source;    // file it came from, or "" (inline / defaults)
  std::vector<BlockSpec> model = {BlockSpec{}};
  GridSpec candidates;            // filled with defaults by ParsePlanRequest
  GridSpec envelope;
  std::vector<PassSpec> passes = {PassSpec{}};
  Noise noise;
  double budget_s = 0.0;          // 0: not given (required to plan, unless target_max_sigma_um)
  double target_max_sigma_um = 0.0;  // > 0: the shortest plan whose predicted max sd of dz is at most this
  double dwell_s = 4.0;
  double pass_change_s = 0.0;     // time to change the load between passes (no measurement)
  Approach approach;
  Criterion criterion = Criterion::kI;
  ExchangeMode exchange = ExchangeMode::kAuto;
  // Every dwell of the design is measured `replicates` times (a revisit: the
  // arm steps back and re-approaches). With 2, every hold-out fold by pass
  // (the fit's default folds: k-th visit of a pose) keeps a full copy of the
  // design to train on. max_visits: times one candidate may be in the design.
  int replicates = 2;
  int max_visits = 1;
  int restarts = 3;               // random starts of the exchange (the best is kept)
  std::uint64_t seed = 1;

  bool IsValid(std::string* error) const;
};

// Parses a request. base_dir resolves a "scenario" given as a relative path;
// loc (may be null) locates errors in the source text.
PlanRequest ParsePlanRequest(const nlohmann::json& j, const std::string& file, const std::string& base_dir,
                             const io::LocatedJson* loc = nullptr);
PlanRequest ReadPlanRequestFile(const std::string& path);

// The grids with every default filled in. Candidates: theta = the scenario's
// program directions, z = z_levels over [0, z_max], x = x_levels over the
// stroke less the approach overtravel at the end a pose cannot be approached
// from, T = the scenario's T positions. Envelope: theta and T as the
// candidates, z and x levels over the full strokes.
GridSpec ResolveCandidates(const PlanRequest& r);
GridSpec ResolveEnvelope(const PlanRequest& r);

// The model the request calibrates (zero coefficients), on the scenario's
// strokes. Throws InputError naming the request when a block does not fit the
// request (a payload block without two load cases, ...).
model::Model BuildModel(const PlanRequest& r, const std::string& file = "");

// levels equally spaced from lo to hi inclusive (n >= 1; n = 1: lo).
std::vector<double> Levels(double lo, double hi, int n);
// from, from + step, ... <= to (inclusive within 1e-9 step).
std::vector<double> Range(double from, double to, double step);

}  // namespace libfit::plan

// `deflect plan`: a calibration program chosen for the least predicted dz
// uncertainty over the working envelope within a time budget.
//
//   1. candidates: every grid pose a station sees (exchange.hpp);
//   2. n dwells by exchange (I- or Ds-optimal) on the information of the
//      fit's measurement model, station poses and r0, e included (information.hpp);
//   3. their order for travel time with the approach rule (route.hpp);
//   4. n adjusted until the program (sim::Timeline of the written scenario)
//      fills the budget;
//   5. refused when the budget fits no design that identifies the model;
//   or, for a target accuracy, 2-4 repeated for the shortest budget reaching it.
// EvaluateProgram predicts the same figures for an existing program (a
// scenario's grid or pose list) so programs can be compared at equal time.
#pragma once

#include <nlohmann/json.hpp>

#include <ostream>
#include <string>
#include <vector>

#include "libfit/plan/exchange.hpp"
#include "libfit/plan/information.hpp"
#include "libfit/plan/request.hpp"
#include "libfit/plan/route.hpp"
#include "libfit/sim/scenario.hpp"

namespace libfit::plan {

enum class PlanStatus : int {
  kOk = 0,
  kBudgetTooSmall = 1,    // not one dwell fits, or the dwells that fit cannot identify the model
  kNotIdentifiable = 2,   // no design from these candidates identifies the model, at any budget
};
const char* ToString(PlanStatus s) noexcept;

struct PlanResult {
  PlanStatus status = PlanStatus::kOk;
  std::string message;             // the reason of a refusal
  std::string source = "plan";     // "plan" or "evaluate"
  Route route;                     // dwells in execution order and the stops
  sim::Scenario program;           // runs in `deflect simulate` (program.poses = route.stops)
  double duration_s = 0.0;         // of program, by sim::Timeline
  double budget_s = 0.0;
  int candidates = 0;
  ExchangeResult exchange;         // the final design's; exchanges and sweeps summed over the sizing (empty for evaluate)
  EnvelopeGrid envelope;
  Prediction prediction;
  std::vector<std::string> block_names;
  std::vector<std::string> parameter_names;
  int coefficients = 0;            // of the model
  Criterion criterion = Criterion::kI;
  // Of the prediction (no ridge): I: mean var dz over the envelope (mm^2);
  // D: log det of the coefficients' covariance (= -log det of their information).
  double criterion_value = 0.0;
  double target_max_sigma_um = 0.0;  // the target it was planned for (0: a budget)
  // Smallest identifiable plan found on a refusal (0 when none): its dwells and time.
  int min_poses = 0;
  double min_duration_s = 0.0;
};

// Plans within r.budget_s (> 0); with r.target_max_sigma_um > 0, the plan
// with the shortest budget (up to budget_s, else kTargetBudgetLimit_s) whose
// predicted max sd of dz is at most the target. Throws InputError for a
// request the candidates cannot serve (no station sees any candidate direction).
inline constexpr double kTargetBudgetLimit_s = 86400.0;
PlanResult MakePlan(const PlanRequest& r);

// The prediction for an existing program: its dwells are the stops of
// sim::Timeline(program) with a settled part (dwell > settle_s) whose
// direction the station sees, at the request's noise, model and envelope.
PlanResult EvaluateProgram(const PlanRequest& r, const sim::Scenario& program);

// The sigma file (format deflect-plan/1, docs/formats.md).
nlohmann::json ToJson(const PlanResult& p, const PlanRequest& r);
// The pose list (CSV, docs/formats.md): order,z_mm,x_mm,theta_deg,T_mm,approach,dwell_s,station,payload_kg,arm_id,measure,t_start_s
void WritePoseList(std::ostream& out, const PlanResult& p, const PlanRequest& r);
// The text summary `deflect plan` prints.
std::string Summary(const PlanResult& p);

}  // namespace libfit::plan

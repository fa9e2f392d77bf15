// The candidate effects the diagnosis may add to a model (issue 5): a library
// with physical meaning plus generic smooth terms on every channel, so an
// effect nobody listed is still caught.
//
// Gauge: a block that can represent a constant sag is confounded with the
// stations' vertical offsets (fit/identify.hpp refuses it). Smooth terms are
// therefore v * q(v) (q a Chebyshev series over the data range, at most
// levels - 1 functions): the smooth function minus its value at v = 0. The
// constant the truth may carry there is not observable by a tracker.
//
// Compensable: every channel of the candidate is known to a controller at run
// time: the axes (z_mm, x_mm, theta_deg, T_mm) and the extra log channels
// (payload, arm id, temperature sensor, ...). Time (t_s) never is; derived
// motion channels (COLUMN:direction, :velocity, :acceleration) only when the
// controller has such an input (CandidateOptions::motion_inputs). A
// nuisance stays in the fit (Block::compensable = false) and is not exported.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "libfit/fit/problem.hpp"
#include "libfit/model/basis.hpp"
#include "libfit/model/model.hpp"

namespace libfit::diag {

struct CandidateOptions {
  int max_smooth_functions = 4;    // functions of a generic smooth term (fewer with fewer levels)
  int max_categorical_levels = 8;  // integer channels with 2..this many levels are categorical
  // The controller provides direction / velocity / acceleration of the axes
  // at run time (then direction-dependent effects are compensable).
  bool motion_inputs = false;
  // Channels a controller never knows (besides t_s and derived channels).
  std::vector<std::string> unknown_channels;
  bool generic = true;             // add the generic smooth terms
  bool IsValid(std::string* error) const;
};

struct Candidate {
  std::string name;                   // also the block name, unique
  std::string kind;                   // bending, payload, rail, z_error, drift, thermal, direction, categorical, smooth, smooth_x2
  std::vector<std::string> channels;  // log channels used (contract names), the model's x_mm included where a factor
  bool compensable = true;
  std::string advice;                 // nuisances: what the field engineer can do
  // Factors by variable name (Model::AddVariable adds missing slots).
  std::vector<std::pair<std::string, model::Basis>> factors;
  int order = 1;                      // 1: main effect of one channel or axis; 2: an interaction (preferred less)
};

// Adds the candidate as one block (compensable flag set) to a copy of spec.
model::Model WithCandidate(const model::Model& spec, const Candidate& c);

// Whether a controller knows this channel at run time.
bool ChannelKnownAtRunTime(const std::string& channel, const CandidateOptions& options);

// The library for this problem (channels with too few levels are skipped).
std::vector<Candidate> BuildCandidates(const fit::FitProblem& problem, const CandidateOptions& options);

}  // namespace libfit::diag

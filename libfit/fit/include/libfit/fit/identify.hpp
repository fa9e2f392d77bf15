// What the data can identify: model blocks are checked against the groups
// before a fit, and reduced or refused with a reason the report prints.
//
// Rules, in order, per block:
//  1. per factor: a basis with more functions than distinct measured levels of
//     its variable (theta directions, z levels, ...) is reduced when its family
//     has a lower order (power: drop the highest powers; Chebyshev, Fourier,
//     periodic spline: lower order), else the block is refused;
//  2. a block that can represent a constant sag is refused: a constant is
//     exactly the stations' vertical offset (t_s absorbs it), so it is a gauge
//     freedom, not a deflection (the paper block vanishes at x = 0: fine);
//  3. a block whose design columns are (numerically) in the span of the
//     constant and the blocks before it is refused: the data cannot tell it apart.
#pragma once

#include <string>
#include <vector>

#include "libfit/fit/problem.hpp"
#include "libfit/model/model.hpp"

namespace libfit::fit {

struct ModelCheck {
  model::Model model;               // reduced model (refused blocks removed)
  std::vector<std::string> notes;   // one line per reduction or refusal, with the reason
  std::vector<std::string> refused; // names of refused blocks
  bool changed = false;
};

// mask (may be null): only groups with mask[g] != 0 count. rank_tol: relative
// threshold of the column-pivoted QR on unit-norm columns.
ModelCheck CheckIdentifiable(const FitProblem& problem, const model::Model& spec,
                             const std::vector<char>* mask = nullptr, double rank_tol = 1e-9);

// Theta directions this close (deg) are one direction: the tolerance of every
// count, fold and candidate of directions (DistinctLevels on theta, theta
// folds, the diagnosis' harmonics).
inline constexpr double kDirectionTolDeg = 0.05;

// Distinct levels of a channel over the (masked) groups: theta wrapped, with
// tolerance tol in the channel's unit.
int DistinctLevels(const FitProblem& problem, int channel, double tol, const std::vector<char>* mask = nullptr);

// The paper's model (12 delta_ij, zero start) with the problem's strokes.
model::Model PaperSpec(const FitProblem& problem);

// Base models for 5 or more measured theta directions: the paper block's x^2
// (x) Lagrange z factors times a periodic theta basis with fewer functions
// than directions minus one (so a direction can be held out): Fourier with 1..3
// harmonics, periodic splines with 4.. nodes, and the paper sextic itself.
std::vector<model::Model> DirectionSpecs(const FitProblem& problem);

// General models for `--model auto`: x powers {2}, {2,3}, {2,3,4} (scale
// x_max) (x) z power {0..nz-1} (scale z_max, nz <= 3 so the forward kinematics
// stays closed-form) (x) a theta basis (Fourier with 1..3 harmonics or a
// periodic spline through the measured directions), limited by the measured
// levels. Each candidate has a readable name in its single block.
std::vector<model::Model> CandidateSpecs(const FitProblem& problem);

}  // namespace libfit::fit

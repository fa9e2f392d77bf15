// The candidate effects the diagnosis may add to a model, built from the
// robot's kinematics and from the log's channels, not from channel names.
//
// Every channel c of the log (axes, extra channels, derived motion channels,
// time) is a candidate on its own and times each shape of the reflector:
//   1            a function of c alone (straightness of an axis, an offset)
//   (x/xm)^k     k = 1, 2, 3: the fork's bending with c
//   lever        {1, x} (x) {1, cos th, sin th}: c times the lever arms u, v,
//                rho of the reflector about the carriage (the tilts of an
//                axis reach the vertical through them: roll * v, pitch * u,
//                wobble * rho)
//   lever3d      for T: lever plus the tilt's lateral part, c times
//                (1, z/zm) in the base frame's X and in Y (Candidate::lateral)
//   tilt         for T: a rigid tilt of the rail, pitch eb(T) about Y and
//                roll ea(T) about X through a pivot on the theta axis: sag
//                eb u - ea v (u, v the lever arms from r0, e), X += eb (z -
//                z_p), Y -= ea (z - z_p); two tilt functions and the pivot's
//                height terms and the sag's s(T) are free, the (x/xm) term
//                of s held at zero, the rest linked (Candidate::links)
// plus the error motions of the axes themselves (x-only powers beyond the
// paper's x^2, theta's axial runout and wobble) and, for channels other than
// the axes, the sag scaled by the channel (a payload, a second arm).
// Functions of c are polynomials without a constant or the levels of a
// categorical channel beyond the first: a constant is the stations' vertical
// offset (gauge). For an axis, time and a motion state, c q(c) (q Chebyshev),
// zero at c = 0; for a sensor (an extra channel, its lag), Chebyshev T_0..T_n
// over the log's range with T_0 linked so that it is zero at the channel's
// median (Candidate::links): forced through 0 at 0 C, a function of a
// temperature would be extrapolated over 20 K into a large exported offset. Shapes that the paper's block already
// spans (theta or z with (x/xm)^2 up to z^2) are not offered; with 5 or more
// directions, what the base block lacks of them at the measured directions
// is (CompletionCandidates).
//
// order 1: a function of one variable (main effect); 2: an interaction. The
// selection prefers main effects when they explain as much.
//
// Compensable: every channel of the candidate is known to a controller at run
// time: the axes and the extra log channels. Time (t_s) never is; derived
// motion channels (COLUMN:direction, :velocity, :acceleration) only when the
// controller has such an input (CandidateOptions::motion_inputs). A nuisance
// stays in the fit (Block::compensable = false) and is not exported.
#pragma once

#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "libfit/fit/problem.hpp"
#include "libfit/model/basis.hpp"
#include "libfit/model/model.hpp"

namespace libfit::diag {

struct CandidateOptions {
  int max_smooth_functions = 3;    // polynomial degree of a channel's function (fewer with fewer levels)
  int max_wave_functions = 8;      // axes T and z may be wavy: degrees up to this
  int max_categorical_levels = 8;  // integer channels with 2..this many levels are categorical
  // The controller provides direction / velocity / acceleration of the axes
  // at run time (then direction-dependent effects are compensable).
  bool motion_inputs = false;
  // Channels a controller never knows (besides t_s and derived channels).
  std::vector<std::string> unknown_channels;
  // The reflector's offsets (contract section 2) from the base fit, for the
  // rigid tilt's lever arms u, v; NaN: no rigid tilt candidate.
  double r0_mm = std::numeric_limits<double>::quiet_NaN();
  double e_mm = std::numeric_limits<double>::quiet_NaN();
  bool IsValid(std::string* error) const;
};

struct Candidate {
  std::string name;                   // also the block name, unique
  std::string kind;                   // axis, bending, runout, scale, offset, interaction, drift, direction
  std::vector<std::string> channels;  // log channels used, the primary (the effect's cause) first
  bool compensable = true;
  std::string advice;                 // nuisances: what the field engineer can do
  // Factors by variable name (Model::AddVariable adds missing slots).
  std::vector<std::pair<std::string, model::Basis>> factors;
  int order = 1;                      // 1: a function of one variable; 2: an interaction (preferred less)
  // The sag scaled by the channel: the block is factors (x) the model's first
  // block, its coefficients tied to that block's (Block::scales).
  bool scales_base = false;
  // The effect's lateral part: a tilt of an axis moves the reflector sideways
  // too (its rigid-body error motion, ISO 230-1), by the tilt times the
  // reflector's height above the pivot. Blocks of horizontal displacement
  // (model::Block::axis X or Y) fitted with the effect and never exported:
  // unmodelled, that part bends the trackers' registration, which tilts the
  // heights the sag is fitted to.
  struct Lateral {
    int axis = model::kAxisX;  // model::kAxisX or kAxisY
    std::vector<std::pair<std::string, model::Basis>> factors;
  };
  std::vector<Lateral> lateral = {};
  // Coefficients tied to the main block's (model::Block::links): block 0 is
  // the main block, k >= 1 its lateral block k - 1; source is a coefficient
  // of the main block.
  struct Link {
    int block = 0;
    int coefficient = 0;
    int source = 0;
    double weight = 0.0;
  };
  std::vector<Link> links = {};
};

// Adds the candidate as one block (compensable flag set), then its lateral
// blocks (LateralBlockName), to a copy of spec.
model::Model WithCandidate(const model::Model& spec, const Candidate& c);
// The session's time (t_s) or the tracker station: what depends on them
// alone does not recur in operation (the verdict's uncompensated effects,
// the rivals of an added effect).
bool SessionOnly(const std::string& channel);
// The block name of a lateral part: NAME[x] or NAME[y] (one per axis).
std::string LateralBlockName(const Candidate& c, const Candidate::Lateral& l);

// Whether a controller knows this channel at run time.
bool ChannelKnownAtRunTime(const std::string& channel, const CandidateOptions& options);

// The candidates for this problem (channels with too few levels are skipped).
std::vector<Candidate> BuildCandidates(const fit::FitProblem& problem, const CandidateOptions& options);

// Completion of the base block at the measured directions: the harmonics of
// theta (low first, up to 3, and the Nyquist cosine of N >= 6 equally spaced
// directions) that the block's theta basis lacks there, as one
// Basis::Harmonics, times the block's x shape, times (1, z/zm), and times its
// z shape. With the last, the base spans every harmonic up to 3 at the
// measured directions at every z (with 5-7 directions: interpolates them): a
// fold that leaves a direction out (the base's selection) cannot choose
// those harmonics, a sweep fold can. Without redundant coefficients,
// unlike a harmonic times (x/xm)^2 of the full family (partly in the base's
// span, so every hold-out fold is singular). Empty with fewer than 5
// directions or when the base already spans those harmonics there.
std::vector<Candidate> CompletionCandidates(const fit::FitProblem& problem, const model::Model& base,
                                            const CandidateOptions& options);

}  // namespace libfit::diag

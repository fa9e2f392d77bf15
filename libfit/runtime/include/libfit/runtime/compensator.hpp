// The real-time compensator a robot controller runs every control cycle
// (paper Section 3): load a compensation file once, then per cycle
//   Inverse: (z_r, x, theta, channels) -> z' with z' - dz(z') = z_r, dz, d(dz)/d(z, x, theta)
//   Forward: (z', x, theta, channels)  -> z_r = z' - dz(z')                     (docs/model.md)
// dz is the sag the fit estimated at the motor z. The paper's Eq. 9,
// z' = z_r + dz(z_r) (Forward then solves it, paper Section 3.2), is
// CompensatorOptions::eq9.
//
// Load() does all allocation, parsing and validation. Step()/Inverse()/
// Forward() are noexcept, allocate nothing, take no locks and are
// deterministic. The state is the rate limiter's last dz (cleared by Reset())
// and, under LagFilter::kCompensator, one first-order lag state per lagged
// channel (cleared by Load() and ResetLags(), kept by Reset()). Inputs are
// in the units of the log columns: z and x in mm, theta in deg (wraps),
// extra channels in their own units (T_mm, payload_kg, ...).
//
// Policies (CompensatorOptions):
//  - envelope: outside the fit's envelope, kClamp evaluates dz at the nearest
//    envelope point (flag kFlagClamped; z_r itself is never moved, and the
//    Jacobian w.r.t. a clamped input is 0), kRefuse returns Status::kRefused.
//  - |dz| is capped at max_abs_dz_mm (kFlagDzCapped) and, in Inverse, its
//    change per call at max_step_dz_mm (kFlagRateLimited). A capped or
//    rate-limited dz has zero Jacobian.
//  - eq9: where dz is evaluated (z', exact, the default; or z_r, Eq. 9);
//    clamping z applies to that point, so a z' beyond the stroke end is
//    flagged kFlagClamped (kRefused under kRefuse) although z_r is inside.
//  - lag_filter: who runs the first-order lag of a lagged channel
//    "COLUMN:lag<tau>s": the caller (kCaller, default: its slot holds the
//    lagged value) or the compensator (kCompensator: its slot holds the raw
//    reading, Step() filters it once per cycle; docs/runtime.md).
// Forward() inverts exactly the map Inverse() applies without rate limiting
// (clamping and |dz| cap included): Forward(Inverse(z_r).z_cmd_mm).z_mm == z_r.
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "libfit/model/model.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace libfit::runtime {

enum class EnvelopePolicy : int {
  kClamp = 0,   // evaluate at the nearest envelope point and flag
  kRefuse = 1,  // return Status::kRefused
};

// >= 0: the outputs are valid; < 0: they hold the fallback (see results).
enum class Status : int {
  kOk = 0,
  kLimited = 1,          // valid, but flags say what was clamped/capped/rate limited
  kRefused = -1,         // input outside the envelope under EnvelopePolicy::kRefuse
  kNonFinite = -2,       // an input the model uses is NaN or infinite
  kNotInvertible = -3,   // Forward: no z_r with z_r + dz(z_r) = z'
  kNotLoaded = -4,
};
const char* ToString(Status status) noexcept;

// Bits of the results' flags.
inline constexpr std::uint32_t kFlagClamped = 1u << 0;      // an input was outside the envelope
inline constexpr std::uint32_t kFlagDzCapped = 1u << 1;     // |dz| > max_abs_dz_mm
inline constexpr std::uint32_t kFlagRateLimited = 1u << 2;  // |dz - previous dz| > max_step_dz_mm
// LagFilter::kCompensator: the last Step() got a non-finite reading for a lag
// channel and held its state (Step's result, and Inverse/Forward until a
// Step gets a finite reading again).
inline constexpr std::uint32_t kFlagSensorHeld = 1u << 3;

// Who runs the first-order lag of a lagged channel "COLUMN:lag<tau>s"
// (libfit/model/lag.hpp), the same filter the fit ran over the log.
enum class LagFilter : int {
  // The channels array's slot holds the lagged value, computed by the caller
  // with model::LagStep (the behaviour before lag filtering moved here).
  // Step() does nothing.
  kCaller = 0,
  // The slot holds the raw reading of COLUMN; Step() filters it once per
  // cycle and Inverse()/Forward() use the filtered state. Recommended.
  kCompensator = 1,
};

struct CompensatorOptions {
  EnvelopePolicy envelope_policy = EnvelopePolicy::kClamp;
  double max_abs_dz_mm = 50.0;  // safety cap on |dz| (paper-size robots sag ~20 mm)
  // Rate limit on dz per Inverse() call, i.e. per control cycle; inf = off.
  double max_step_dz_mm = std::numeric_limits<double>::infinity();
  // false (default since contract v1.1, docs/model.md): dz is what the fit made
  // it, the sag at the motor z, inverted exactly: Inverse solves
  // z' - dz(z') = z_r (for a model quadratic in z the stable closed-form
  // root; otherwise a safeguarded Newton/bisection of at most
  // model::Model::kMaxForwardIterations steps, kNotInvertible if it does not
  // converge), Forward is z_r = z' - dz(z'). true: the paper's Eq. 9,
  // z' = z_r + dz(z_r), Forward solves it for z_r; it costs the
  // second-order error the fit report gives as final.eq9_second_order
  // (~0.07 mm on data/clean).
  bool eq9 = false;
  LagFilter lag_filter = LagFilter::kCaller;
  bool IsValid(std::string* error) const;
};

// A lagged channel of the model, bound at Load.
struct LagChannel {
  int channel = -1;    // index in the channels array (channel_names())
  std::string source;  // the sensor column it lags, e.g. "temp_C"
  double tau_s = 0.0;  // time constant, from the name "temp_C:lag1200s"
};

struct StepResult {
  // kOk; kLimited with kFlagSensorHeld when a reading was not finite (that
  // state held); kNonFinite for dt_s NaN, inf or < 0 or a null channels
  // array (no state changed); kNotLoaded.
  Status status = Status::kNotLoaded;
  std::uint32_t flags = 0;
  std::uint32_t held = 0;  // bit i: lag_channels()[i] held its state in this step
};

struct InverseResult {
  Status status = Status::kNotLoaded;
  std::uint32_t flags = 0;
  // Status >= 0: z_cmd_mm = z_r + dz. Status < 0: dz is held at the last applied
  // value (0 after Reset) and z_cmd_mm = z_r_mm + dz_mm (NaN if z_r is).
  double z_cmd_mm = 0.0;
  double dz_mm = 0.0;
  // d(dz)/d(z_r) [mm/mm], d(dz)/dx [mm/mm], d(dz)/dtheta [mm/deg] of the
  // applied dz (0 when clamped/capped/limited or on error).
  std::array<double, 3> J_dz_in{};
};

struct ForwardResult {
  Status status = Status::kNotLoaded;
  std::uint32_t flags = 0;
  // Status >= 0: z_r with z_r + dz(z_r) = z'. Status < 0: z_mm = z_cmd_mm, dz_mm = 0.
  double z_mm = 0.0;
  double dz_mm = 0.0;  // = z_cmd_mm - z_mm
  int iterations = 0;
};

class Compensator {
 public:
  static constexpr int kMaxChannels = model::kMaxVariables - 3;

  Compensator() = default;

  // Configuration time: validates options and file, binds channels. On
  // failure the compensator is unloaded and *error (if given) says why.
  LoadStatus Load(std::string_view file_text, const CompensatorOptions& options, LoadError* error);
  LoadStatus LoadPath(const std::string& path, const CompensatorOptions& options, LoadError* error);
  LoadStatus Load(const CompFile& file, const CompensatorOptions& options, LoadError* error);

  bool loaded() const noexcept { return loaded_; }
  const CompFile& file() const noexcept { return file_; }
  const CompensatorOptions& options() const noexcept { return options_; }

  // Extra channels the model needs, in the order of the channels array the
  // caller passes (model variables after z_mm, x_mm, theta_deg).
  int num_channels() const noexcept { return static_cast<int>(channel_names_.size()); }
  const std::vector<std::string>& channel_names() const noexcept { return channel_names_; }
  int FindChannel(std::string_view name) const noexcept;  // -1 if not needed

  // channels: num_channels() values (may be null when num_channels() == 0).
  InverseResult Inverse(double z_r_mm, double x_mm, double theta_deg, const double* channels) noexcept;
  ForwardResult Forward(double z_cmd_mm, double x_mm, double theta_deg, const double* channels) const noexcept;

  // Forgets the rate limiter's previous dz (the next Inverse is not limited).
  // The lag states are kept: an e-stop does not change the temperature.
  void Reset() noexcept;

  // The model's lagged channels (every channel whose name ParseLagChannel
  // reads), in channel order; empty when there are none.
  const std::vector<LagChannel>& lag_channels() const noexcept { return lag_channels_; }

  // LagFilter::kCompensator, once per control cycle before Inverse/Forward:
  // advances each lag state by dt_s [s] (the time since the previous Step)
  // from the raw reading in its slot of channels (num_channels() values; the
  // other slots are ignored): y <- LagStep(y, x, dt_s, tau_s). A state with
  // no value yet (after Load/ResetLags) starts at its reading, dt_s ignored,
  // as the fit starts at a log's first row. A non-finite reading holds the
  // state. kCaller: does nothing, returns kOk.
  StepResult Step(double dt_s, const double* channels) noexcept;

  // Forgets the lag states: the next Step starts each at its reading (after
  // a long stop or a sensor swap). Until then Inverse/Forward return kNonFinite.
  void ResetLags() noexcept;

  // Lag state of lag_channels()[i] in its channel's units; NaN when it has
  // none (no finite reading since Load/ResetLags), or i out of range.
  double lag_state(int i) const noexcept;

  // Copies the lag states of `from` (a compensator loaded from the same
  // model: same lagged channels and taus), e.g. into a copy used for preview;
  // false and no change otherwise.
  bool CopyLagStates(const Compensator& from) noexcept;

 private:
  enum class AxisKind : std::uint8_t { kInterval, kAngleFull, kAngleArc };
  // Fills in[] from the arguments and applies the envelope policy; returns
  // the status so far and sets bit k of *clamped for a clamped slot k (z
  // excluded when skip_z). Inside box_lo_..box_hi_ (the usual case) that is
  // one compare pair per slot; otherwise PrepareOutside.
  Status Prepare(double z, double x, double theta, const double* channels, bool skip_z, double* in,
                 std::uint32_t* clamped) const noexcept;
  Status PrepareOutside(bool skip_z, double* in, std::uint32_t* clamped) const noexcept;
  // Solves target = u + sign cap(dz(clamp_z(u))) for u, the other slots of
  // in[] prepared (sign +1: Forward under Eq. 9; -1: the exact motor-z
  // Inverse); leaves in[0] where dz was evaluated.
  Status SolveZ(double target, double sign, double* in, double* u, std::uint32_t* flags, int* iterations) const noexcept;
  // Inverse in the exact (default) mode: dz, J (z_r, then the other slots) and flags.
  Status ExactDz(double z_r_mm, double x_mm, double theta_deg, const double* channels, double* in, double* J,
                 double* dz, std::uint32_t* clamped, std::uint32_t* flags) const noexcept;

  bool loaded_ = false;
  CompFile file_;
  CompensatorOptions options_;
  std::vector<std::string> channel_names_;
  int nv_ = 0;
  std::array<double, model::kMaxVariables> lo_{}, hi_{};
  std::array<AxisKind, model::kMaxVariables> kind_{};
  // Per slot, a box inside the envelope: [lo, hi] for intervals and arcs,
  // +-DBL_MAX for a full-turn angle (so NaN and inf fail the test).
  std::array<double, model::kMaxVariables> box_lo_{}, box_hi_{};
  bool has_prev_ = false;
  double prev_dz_mm_ = 0.0;
  // Lag filter: bound at Load; n_active_lags_ = lag_channels_.size() under
  // kCompensator, 0 under kCaller (then Prepare substitutes nothing).
  std::vector<LagChannel> lag_channels_;
  int n_lags_ = 0, n_active_lags_ = 0;
  std::array<int, kMaxChannels> lag_slot_{};  // model slot (channel + 3)
  std::array<double, kMaxChannels> lag_tau_s_{};
  std::array<double, kMaxChannels> lag_y_{};  // NaN: no state yet
  std::uint32_t lag_held_ = 0;                // bits of the last Step's held states
};

}  // namespace libfit::runtime

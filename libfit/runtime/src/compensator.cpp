#include "libfit/runtime/compensator.hpp"

#include <cmath>
#include <limits>
#include <new>

#include "comp_file_internal.hpp"
#include "envelope_grid.hpp"
#include "libfit/model/lag.hpp"

namespace libfit::runtime {

const char* ToString(Status status) noexcept {
  switch (status) {
    case Status::kOk: return "ok";
    case Status::kLimited: return "limited";
    case Status::kRefused: return "refused";
    case Status::kNonFinite: return "non_finite";
    case Status::kNotInvertible: return "not_invertible";
    case Status::kNotLoaded: return "not_loaded";
  }
  return "unknown";
}

bool CompensatorOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* m) {
    if (error != nullptr) *error = m;
    return false;
  };
  if (envelope_policy != EnvelopePolicy::kClamp && envelope_policy != EnvelopePolicy::kRefuse)
    return fail("envelope_policy must be kClamp or kRefuse");
  if (!(max_abs_dz_mm > 0.0)) return fail("max_abs_dz_mm must be > 0 (inf = no cap)");
  if (!(max_step_dz_mm > 0.0)) return fail("max_step_dz_mm must be > 0 (inf = no rate limit)");
  if (lag_filter != LagFilter::kCaller && lag_filter != LagFilter::kCompensator)
    return fail("lag_filter must be kCaller or kCompensator");
  return true;
}

LoadStatus Compensator::Load(std::string_view file_text, const CompensatorOptions& options, LoadError* error) {
  loaded_ = false;
  CompFile f;
  const LoadStatus st = LoadCompFile(file_text, &f, error);
  if (st != LoadStatus::kOk) return st;
  return Load(f, options, error);
}

LoadStatus Compensator::LoadPath(const std::string& path, const CompensatorOptions& options, LoadError* error) {
  loaded_ = false;
  CompFile f;
  const LoadStatus st = LoadCompFilePath(path, &f, error);
  if (st != LoadStatus::kOk) return st;
  const LoadStatus st2 = Load(f, options, error);
  if (st2 != LoadStatus::kOk && error != nullptr) error->file = path;
  return st2;
}

LoadStatus Compensator::Load(const CompFile& file, const CompensatorOptions& options, LoadError* error) {
  loaded_ = false;
  LoadError local;
  LoadError* e = error != nullptr ? error : &local;
  *e = LoadError{};
  std::string msg;
  if (!options.IsValid(&msg)) {
    *e = LoadError{LoadStatus::kInvalidValue, 0, 0, "invalid compensator options: " + msg, ""};
    return e->status;
  }
  try {
    CompFile f = file;
    f.model = PruneModel(file.model);
    if (internal::ValidateContent(f.model, f, e) != LoadStatus::kOk) return e->status;
    if (!options.eq9 && internal::CheckMonotone(f.model, f.envelope, -1.0, e) != LoadStatus::kOk)
      return e->status;
    nv_ = f.model.num_variables();
    channel_names_.assign(f.model.variables().begin() + 3, f.model.variables().end());
    // Lagged channels: tau is in the name ("temp_C:lag1200s").
    lag_channels_.clear();
    for (std::size_t c = 0; c < channel_names_.size(); ++c) {
      LagChannel lag;
      if (!model::ParseLagChannel(channel_names_[c], &lag.source, &lag.tau_s)) continue;
      lag.channel = static_cast<int>(c);
      lag_slot_[lag_channels_.size()] = lag.channel + 3;
      lag_tau_s_[lag_channels_.size()] = lag.tau_s;
      lag_channels_.push_back(std::move(lag));
    }
    n_lags_ = static_cast<int>(lag_channels_.size());
    n_active_lags_ = options.lag_filter == LagFilter::kCompensator ? n_lags_ : 0;
    const bool periodic = internal::ThetaPeriodic(f.model);
    for (int k = 0; k < nv_; ++k) {
      const ChannelRange* r = internal::FindRange(f.envelope, f.model.variables()[static_cast<std::size_t>(k)]);
      lo_[static_cast<std::size_t>(k)] = r->min;
      hi_[static_cast<std::size_t>(k)] = r->max;
      AxisKind kind = AxisKind::kInterval;
      if (k == model::kSlotTheta && periodic) kind = r->max - r->min >= 360.0 ? AxisKind::kAngleFull : AxisKind::kAngleArc;
      kind_[static_cast<std::size_t>(k)] = kind;
      const bool full = kind == AxisKind::kAngleFull;
      box_lo_[static_cast<std::size_t>(k)] = full ? -std::numeric_limits<double>::max() : r->min;
      box_hi_[static_cast<std::size_t>(k)] = full ? std::numeric_limits<double>::max() : r->max;
    }
    file_ = std::move(f);
    options_ = options;
  } catch (const std::bad_alloc&) {
    *e = LoadError{LoadStatus::kInvalidValue, 0, 0, "out of memory while loading", ""};
    return e->status;
  } catch (const std::exception& ex) {
    *e = LoadError{LoadStatus::kInvalidValue, 0, 0, std::string("invalid content: ") + ex.what(), ""};
    return e->status;
  }
  Reset();
  ResetLags();
  loaded_ = true;
  return LoadStatus::kOk;
}

int Compensator::FindChannel(std::string_view name) const noexcept {
  for (std::size_t i = 0; i < channel_names_.size(); ++i)
    if (channel_names_[i] == name) return static_cast<int>(i);
  return -1;
}

void Compensator::Reset() noexcept {
  has_prev_ = false;
  prev_dz_mm_ = 0.0;
}

void Compensator::ResetLags() noexcept {
  lag_y_.fill(std::numeric_limits<double>::quiet_NaN());
  lag_held_ = 0;
}

double Compensator::lag_state(int i) const noexcept {
  if (i < 0 || i >= n_lags_) return std::numeric_limits<double>::quiet_NaN();
  return lag_y_[static_cast<std::size_t>(i)];
}

bool Compensator::CopyLagStates(const Compensator& from) noexcept {
  if (from.n_lags_ != n_lags_) return false;
  for (std::size_t i = 0; i < static_cast<std::size_t>(n_lags_); ++i)
    if (from.lag_slot_[i] != lag_slot_[i] || from.lag_tau_s_[i] != lag_tau_s_[i]) return false;
  lag_y_ = from.lag_y_;
  lag_held_ = from.lag_held_;
  return true;
}

// The fitter's recursion (prep::AddLagChannels) one row at a time: the same
// LagStep, so the state equals the fitted channel bit for bit.
StepResult Compensator::Step(double dt_s, const double* channels) noexcept {
  StepResult out;
  if (!loaded_) [[unlikely]]
    return out;
  out.status = Status::kOk;
  if (n_active_lags_ == 0) return out;
  // NaN fails both compares; a backwards clock is a fault, not dt = 0.
  if (!(dt_s >= 0.0 && dt_s <= std::numeric_limits<double>::max()) || channels == nullptr) [[unlikely]] {
    out.status = Status::kNonFinite;
    return out;
  }
  std::uint32_t held = 0;
  for (std::size_t i = 0; i < static_cast<std::size_t>(n_active_lags_); ++i) {
    const double x = channels[lag_slot_[i] - 3];
    if (!std::isfinite(x)) held |= 1u << i;
    lag_y_[i] = model::LagStep(lag_y_[i], x, dt_s, lag_tau_s_[i]);
  }
  lag_held_ = held;
  if (held != 0) {
    out.status = Status::kLimited;
    out.flags = kFlagSensorHeld;
    out.held = held;
  }
  return out;
}

// Inlined into Inverse/Forward (the per-cycle path); PrepareOutside is not.
inline Status Compensator::Prepare(double z, double x, double theta, const double* channels, bool skip_z, double* in,
                                   std::uint32_t* clamped) const noexcept {
  in[0] = z;
  in[1] = x;
  in[2] = theta;
  for (int k = 3; k < nv_; ++k) in[k] = channels[k - 3];
  // kCompensator: the filtered states replace the raw readings (NaN before
  // the first Step: kNonFinite below).
  for (std::size_t i = 0; i < static_cast<std::size_t>(n_active_lags_); ++i) in[lag_slot_[i]] = lag_y_[i];
  *clamped = 0;
  // Inside the box, and so finite: NaN fails both compares, +-inf one.
  auto in_box = [&](int k) {
    return (in[k] >= box_lo_[static_cast<std::size_t>(k)]) & (in[k] <= box_hi_[static_cast<std::size_t>(k)]);
  };
  bool inside = in_box(0) & in_box(1) & in_box(2);  // z, x, theta: always there
  for (int k = 3; k < nv_; ++k) inside &= in_box(k);
  if (inside) [[likely]]
    return Status::kOk;
  return PrepareOutside(skip_z, in, clamped);
}

[[gnu::noinline]] Status Compensator::PrepareOutside(bool skip_z, double* in, std::uint32_t* clamped) const noexcept {
  for (int k = 0; k < nv_; ++k)
    if (!std::isfinite(in[k])) return Status::kNonFinite;
  const bool refuse = options_.envelope_policy == EnvelopePolicy::kRefuse;
  for (int k = skip_z ? 1 : 0; k < nv_; ++k) {
    const double lo = lo_[static_cast<std::size_t>(k)], hi = hi_[static_cast<std::size_t>(k)];
    double v = in[k];
    switch (kind_[static_cast<std::size_t>(k)]) {
      case AxisKind::kAngleFull: continue;
      case AxisKind::kInterval:
        if (v >= lo && v <= hi) continue;
        v = v < lo ? lo : hi;
        break;
      case AxisKind::kAngleArc: {
        double t = std::fmod(v - lo, 360.0);  // (-360, 360)
        if (t < 0.0) t += 360.0;
        if (lo + t <= hi) continue;
        // nearer arc end, going around the circle
        v = (lo + t - hi) <= (360.0 - t) ? hi : lo;
        break;
      }
    }
    if (refuse) return Status::kRefused;
    in[k] = v;
    *clamped |= 1u << k;
  }
  return Status::kOk;
}

// Exact motor-z mode, the default: dz and its
// Jacobian w.r.t. (z_r, other slots) at z' with z' - dz(z') = z_r.
Status Compensator::ExactDz(double z_r_mm, double x_mm, double theta_deg, const double* channels, double* in,
                            double* J, double* dz, std::uint32_t* clamped, std::uint32_t* flags) const noexcept {
  // z_r is not where dz is evaluated (z' is; SolveZ clamps that).
  Status st = Prepare(z_r_mm, x_mm, theta_deg, channels, true, in, clamped);
  if (st != Status::kOk) return st;
  double z_cmd = 0.0;
  int it = 0;
  st = SolveZ(z_r_mm, -1.0, in, &z_cmd, flags, &it);
  if (st != Status::kOk) return st;
  *dz = z_cmd - z_r_mm;
  file_.model.Evaluate(in, J);  // at the point SolveZ evaluated dz (clamped z')
  // dz = dz_m(z'), z' - dz_m(z') = z_r: d(dz)/dz_r = s / (1 - s), d(dz)/dv = dz_m_v / (1 - s),
  // s = d(dz_m)/dz at z' (0 where z' is clamped: dz_m is then constant in z).
  const double s = (*flags & kFlagClamped) != 0 ? 0.0 : J[0];
  const double k = 1.0 / (1.0 - s);
  J[0] = s * k;
  for (int v = 1; v < nv_; ++v) J[v] *= k;
  return std::isfinite(*dz) ? Status::kOk : Status::kNonFinite;
}

InverseResult Compensator::Inverse(double z_r_mm, double x_mm, double theta_deg, const double* channels) noexcept {
  InverseResult out;
  if (!loaded_) [[unlikely]] {
    out.status = Status::kNotLoaded;
    out.z_cmd_mm = z_r_mm;
    return out;
  }
  double in[model::kMaxVariables];
  double J[model::kMaxVariables];
  std::uint32_t clamped = 0, flags = 0;
  double dz = 0.0;
  Status st;
  if (options_.eq9) {  // Eq. 9: dz at z_r
    st = Prepare(z_r_mm, x_mm, theta_deg, channels, false, in, &clamped);
    if (st == Status::kOk) {
      dz = file_.model.Evaluate(in, J);
      if (!std::isfinite(dz)) st = Status::kNonFinite;
    }
  } else {
    st = ExactDz(z_r_mm, x_mm, theta_deg, channels, in, J, &dz, &clamped, &flags);
  }
  if (st != Status::kOk) {
    out.status = st;
    out.dz_mm = prev_dz_mm_;  // hold the last applied value
    out.z_cmd_mm = z_r_mm + prev_dz_mm_;
    return out;
  }
  out.J_dz_in = {J[0], J[1], J[2]};
  if (clamped != 0) [[unlikely]] {
    for (int k = 0; k < 3; ++k)
      if ((clamped >> k & 1u) != 0) out.J_dz_in[static_cast<std::size_t>(k)] = 0.0;
    flags |= kFlagClamped;
  }
  const double cap = options_.max_abs_dz_mm;
  if (std::abs(dz) > cap || (flags & kFlagDzCapped) != 0) {
    dz = dz > cap ? cap : dz < -cap ? -cap : dz;
    flags |= kFlagDzCapped;
    out.J_dz_in = {0.0, 0.0, 0.0};
  }
  if (has_prev_ && options_.max_step_dz_mm < std::numeric_limits<double>::infinity()) {
    const double step = options_.max_step_dz_mm;
    if (dz > prev_dz_mm_ + step || dz < prev_dz_mm_ - step) {
      dz = dz > prev_dz_mm_ ? prev_dz_mm_ + step : prev_dz_mm_ - step;
      flags |= kFlagRateLimited;
      out.J_dz_in = {0.0, 0.0, 0.0};
    }
  }
  has_prev_ = true;
  prev_dz_mm_ = dz;
  if (lag_held_ != 0 && n_active_lags_ != 0) flags |= kFlagSensorHeld;
  out.status = flags != 0 ? Status::kLimited : Status::kOk;
  out.flags = flags;
  out.dz_mm = dz;
  out.z_cmd_mm = z_r_mm + dz;
  return out;
}

// Solves target = u + sign cap(dz(clamp_z(u))) for u with the other slots of
// in[] prepared; leaves in[0] = clamp_z(u), the point dz was evaluated at.
// flags gets kFlagDzCapped and, when u is outside the z envelope,
// kFlagClamped (kRefused under EnvelopePolicy::kRefuse).
Status Compensator::SolveZ(double target, double sign, double* in, double* u, std::uint32_t* flags,
                           int* iterations) const noexcept {
  const double cap = options_.max_abs_dz_mm;
  const double z_lo = lo_[0], z_hi = hi_[0];
  const model::Model& m = file_.model;
  *iterations = 0;

  // Fast path: the model's own solver, root inside the envelope and |dz|
  // within the cap.
  in[0] = target;
  const model::ForwardResult r = sign > 0.0 ? m.Forward(in) : m.SolveMotorZ(in);
  if (r.status == model::ForwardStatus::kOk && r.z_r_mm >= z_lo && r.z_r_mm <= z_hi &&
      std::abs(target - r.z_r_mm) <= cap) {
    *u = r.z_r_mm;
    in[0] = r.z_r_mm;
    *iterations = r.iterations;
    return Status::kOk;
  }
  if (r.status == model::ForwardStatus::kNonFinite) return Status::kNonFinite;

  // Slow path: g(z) = z + sign cap(dz(clamp(z))) - target is strictly
  // increasing (load check of 1 + sign d(dz)/dz inside the envelope; slope 1
  // where capped or outside).
  bool capped = false;
  auto dzc = [&](double z, bool* was_capped) noexcept {
    in[0] = z;
    double d = m.Evaluate(in);
    *was_capped = std::abs(d) > cap;
    if (*was_capped) d = d > 0.0 ? cap : -cap;
    return d;
  };
  bool cap_lo = false, cap_hi = false;
  const double d_lo = dzc(z_lo, &cap_lo);
  const double d_hi = dzc(z_hi, &cap_hi);
  if (!std::isfinite(d_lo) || !std::isfinite(d_hi)) return Status::kNonFinite;
  double z;
  int it = 0;
  if (target <= z_lo + sign * d_lo || target >= z_hi + sign * d_hi) {
    const bool below = target <= z_lo + sign * d_lo;
    z = target - sign * (below ? d_lo : d_hi);
    capped = below ? cap_lo : cap_hi;
    in[0] = below ? z_lo : z_hi;
    if (below ? z < z_lo : z > z_hi) {
      if (options_.envelope_policy == EnvelopePolicy::kRefuse) return Status::kRefused;
      *flags |= kFlagClamped;
    }
  } else {
    // Safeguarded Newton/bisection on [lo, hi] with g(lo) < 0 < g(hi).
    double lo = z_lo, hi = z_hi;
    z = 0.5 * (lo + hi);
    double width_before = hi - lo;
    bool converged = false;
    double J[model::kMaxVariables];
    while (it < model::Model::kMaxForwardIterations) {
      ++it;
      in[0] = z;
      double d = m.Evaluate(in, J);
      double dg = 1.0 + sign * J[0];
      if (std::abs(d) > cap) {
        d = d > 0.0 ? cap : -cap;
        dg = 1.0;
      }
      const double g = z + sign * d - target;
      if (!std::isfinite(g) || !std::isfinite(dg)) return Status::kNonFinite;
      if (g == 0.0) {
        converged = true;
        break;
      }
      if (g < 0.0) lo = z; else hi = z;
      const double width = hi - lo;
      const bool halved = width <= 0.5 * width_before;
      width_before = width;
      if (width <= model::Model::kForwardTolMm) {
        z = 0.5 * (lo + hi);
        converged = true;
        break;
      }
      const double zn = z - g / dg;
      if (dg > 0.0 && zn > lo && zn < hi && halved) {
        const bool tiny = std::abs(zn - z) <= 0.5 * model::Model::kForwardTolMm;
        z = zn;
        if (tiny) {
          converged = true;
          break;
        }
      } else {
        z = 0.5 * (lo + hi);
      }
    }
    if (!converged) return Status::kNotInvertible;
    dzc(z, &capped);  // leaves in[0] = z
  }
  if (capped) *flags |= kFlagDzCapped;
  *u = z;
  *iterations = r.iterations + it;
  return Status::kOk;
}

ForwardResult Compensator::Forward(double z_cmd_mm, double x_mm, double theta_deg, const double* channels) const noexcept {
  ForwardResult out;
  auto fail = [&](Status st) {
    out.status = st;
    out.flags = 0;
    out.z_mm = z_cmd_mm;
    out.dz_mm = 0.0;
    return out;
  };
  if (!loaded_) return fail(Status::kNotLoaded);
  const bool exact = !options_.eq9;
  double in[model::kMaxVariables];
  std::uint32_t clamped = 0;
  // Eq. 9: z' is not where dz is evaluated (z_r is; SolveZ clamps that).
  const Status st = Prepare(z_cmd_mm, x_mm, theta_deg, channels, !exact, in, &clamped);
  if (st != Status::kOk) return fail(st);
  std::uint32_t flags = clamped != 0 ? kFlagClamped : 0;
  double z = 0.0;
  int it = 0;
  if (exact) {  // z_r = z' - cap(dz(clamp(z')))
    double d = file_.model.Evaluate(in);
    if (!std::isfinite(d)) return fail(Status::kNonFinite);
    const double cap = options_.max_abs_dz_mm;
    if (std::abs(d) > cap) {
      d = d > 0.0 ? cap : -cap;
      flags |= kFlagDzCapped;
    }
    z = z_cmd_mm - d;
  } else {
    const Status s = SolveZ(z_cmd_mm, 1.0, in, &z, &flags, &it);
    if (s != Status::kOk) return fail(s);
  }
  if (lag_held_ != 0 && n_active_lags_ != 0) flags |= kFlagSensorHeld;
  out.status = flags != 0 ? Status::kLimited : Status::kOk;
  out.flags = flags;
  out.z_mm = z;
  out.dz_mm = z_cmd_mm - z;
  out.iterations = it;
  return out;
}

}  // namespace libfit::runtime

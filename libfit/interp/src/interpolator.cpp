#include "libfit/interp/interpolator.hpp"
#include "internal.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace libfit::interp {

const char* ToString(Method m) noexcept { return m == Method::kSingle ? "single" : "dual"; }

const char* ToString(Status s) noexcept {
  switch (s) {
    case Status::kWorking: return "working";
    case Status::kFinished: return "finished";
    case Status::kNotLoaded: return "not loaded";
    case Status::kIkFailed: return "ik failed";
    case Status::kNonFinite: return "non-finite";
    case Status::kCompensationFailed: return "compensation failed";
    case Status::kJointSpeedExceeded: return "joint speed exceeded";
  }
  return "?";
}

std::string PlanError::Format() const {
  std::ostringstream o;
  if (segment >= 0) o << "segment " << segment + 1 << ": ";
  o << message;
  return o.str();
}

Interpolator::Interpolator() : slots_(new Slot[2]) {}
Interpolator::~Interpolator() = default;

bool Interpolator::SetOverride(double pct) noexcept {
  if (!std::isfinite(pct)) return false;
  override_pct_ = std::clamp(pct, 0.0, plan_.max_override_pct);
  return true;
}

std::vector<SegmentGeometry> Interpolator::geometry() const {
  std::vector<SegmentGeometry> g;
  for (const auto& s : plan_.segments) g.push_back(s.geometry);
  return g;
}

// z' of joints q: Preview inside Load (the caller's compensator keeps its
// state), Inverse when running.
bool Interpolator::Compensate(const Joints& q, double* z_cmd_mm) const noexcept {
  double x = 0.0, th = 0.0;
  if (!kin_->CompensationInputs(q, &x, &th)) return false;
  return preview_ ? comp_->Preview(q[3], x, th, z_cmd_mm) : comp_->Inverse(q[3], x, th, z_cmd_mm);
}

JointSetpoint Interpolator::StartSetpoint() const noexcept {
  JointSetpoint sp;
  sp.t_s = 0.0;
  sp.q = q_start_;
  if (kin_) kin_->Forward(q_start_, &sp.tcp);
  sp.z_cmd_mm = q_start_[3];
  if (comp_ && kin_) {
    double zc = 0;
    if (Compensate(q_start_, &zc)) sp.z_cmd_mm = zc;
  }
  sp.segment = plan_.segments.empty() ? -1 : 0;
  sp.ptp = !plan_.segments.empty() && plan_.segments[0].geometry.type == SegmentType::kPtp;
  sp.override_pct = override_pct_;
  return sp;
}

void Interpolator::Restart() noexcept {
  step_ = 0;
  last_input_step_ = -1;
  next_ = 0;
  finished_ = false;
  q_base_ = q_out_ = q_single_ = q_last_ = q_start_;
  for (int i = 0; i < 2; ++i) slots_[i].seg = -1;
  last_ = StartSetpoint();
  if (method_ == Method::kSingle && !plan_.segments.empty()) {
    joint_filter_.Reset(plan_.segments[0].acc);
  }
}

void Interpolator::StartSlot(int i, int seg) noexcept {
  Slot& sl = slots_[i];
  const SegmentPlan& sp = plan_.segments[seg];
  sl.seg = seg;
  sl.s = 0.0;
  sl.gen.Reset(sp.geometry.length, sp.acc, sp.dec);
  sl.filt.Reset(sp.acc, sp.dec);
  sl.q_prev = sp.geometry.type == SegmentType::kPtp ? sp.q_start : sp.q_ik0;
  sl.contrib.fill(0.0);
}

Status Interpolator::Tick(JointSetpoint* out) noexcept {
  if (!loaded_) return Status::kNotLoaded;
  if (finished_) {
    *out = last_;
    return Status::kFinished;
  }
  return method_ == Method::kDual ? TickDual(out) : TickSingle(out);
}

Status Interpolator::Finish(Status st, const Joints& q, int seg, int seg_prev, bool ptp,
                            JointSetpoint* out) noexcept {
  JointSetpoint sp;
  sp.t_s = static_cast<double>(step_ + 1) * program_.sample_time_s;
  sp.q = q;
  sp.segment = seg;
  sp.segment_prev = seg_prev;
  sp.ptp = ptp;
  sp.override_pct = paused_ ? 0.0 : override_pct_;
  for (double v : q) {
    if (!std::isfinite(v)) {
      *out = last_;
      ++step_;
      return Status::kNonFinite;
    }
  }
  kin_->Forward(q, &sp.tcp);
  sp.z_cmd_mm = q[3];
  Status result = st;
  if (comp_) {
    double zc = 0.0;
    if (Compensate(q, &zc) && std::isfinite(zc)) {
      sp.z_cmd_mm = zc;
    } else if (result == Status::kWorking || result == Status::kFinished) {
      result = Status::kCompensationFailed;
      if (dry_ && fault_segment_ < 0) fault_segment_ = seg;
    }
  }
  const double ts = program_.sample_time_s;
  for (int j = 0; j < kJoints; ++j) {
    const double w = program_.robot.joint_max[j];
    if (w <= 0.0) continue;
    const double ratio = std::fabs(q[j] - q_last_[j]) / (w * ts);
    if (dry_) {
      if (ratio > plan_.peak_speed_ratio) plan_.peak_speed_ratio = ratio;
    } else if (ratio > 1.0 + 1e-6 && result == Status::kWorking) {
      result = Status::kJointSpeedExceeded;
    }
  }
  q_last_ = q;
  *out = sp;
  last_ = sp;
  ++step_;
  return result;
}

Status Interpolator::TickDual(JointSetpoint* out) noexcept {
  const double ovr = paused_ ? 0.0 : override_pct_ / 100.0;
  const int nseg = static_cast<int>(plan_.segments.size());
  // Start the next segment when the newest one has overlap_samples - 1 moving samples left.
  if (next_ < nseg) {
    int newest = -1;
    for (int i = 0; i < 2; ++i)
      if (slots_[i].seg >= 0 && (newest < 0 || slots_[i].seg > slots_[newest].seg)) newest = i;
    bool start = newest < 0;
    if (!start) {
      const Slot& sl = slots_[newest];
      const SegmentPlan& sp = plan_.segments[sl.seg];
      const long r = sl.gen.Remaining(sp.rate * ovr, step_);
      start = sp.overlap_samples <= 1 ? r == 0 : r <= sp.overlap_samples - 1;
    }
    if (start) {
      int free_slot = -1;
      for (int i = 0; i < 2; ++i)
        if (slots_[i].seg < 0) free_slot = i;
      if (free_slot >= 0) {
        StartSlot(free_slot, next_++);
      } else if (dry_ && !slot_conflict_) {
        slot_conflict_ = true;
        conflict_segment_ = next_;
      }
    }
  }
  if (dry_) {
    for (int i = 0; i < 2; ++i)
      if (slots_[i].seg >= 0 && slots_[i].s == 0.0 && plan_.segments[slots_[i].seg].start_step < 0)
        plan_.segments[slots_[i].seg].start_step = step_;
  }
  Status st = Status::kWorking;
  Joints q = q_base_;
  bool done_slot[2] = {false, false};
  int seg_new = -1, seg_old = -1;
  bool ptp = false;
  for (int i = 0; i < 2; ++i) {
    Slot& sl = slots_[i];
    if (sl.seg < 0) continue;
    const SegmentPlan& sp = plan_.segments[sl.seg];
    const double u = sl.gen.Step(sp.rate * ovr, step_);
    sl.s += sl.filt.Step(u);
    if (sl.gen.done && step_ >= sl.gen.LastMotion()) {
      sl.s = sp.geometry.length;  // the filter sums exactly to L; remove rounding
      done_slot[i] = true;
    }
    const SegmentGeometry& g = sp.geometry;
    if (g.type == SegmentType::kPtp) {
      const Joints qj = g.JointsAt(sl.s);
      for (int j = 0; j < kJoints; ++j) sl.contrib[j] = qj[j] - sp.q_start[j];
      ptp = true;
    } else {
      Joints qk;
      const IkStatus ik = kin_->Inverse(g.At(sl.s), sl.q_prev, &qk);
      if (ik == IkStatus::kUnreachable || ik == IkStatus::kNonFinite) {
        if (dry_ && fault_segment_ < 0) {
          fault_segment_ = sl.seg;
          fault_ik_ = ik;
        }
        st = ik == IkStatus::kNonFinite ? Status::kNonFinite : Status::kIkFailed;
        qk = sl.q_prev;
      } else if (ik == IkStatus::kSingular && dry_ && singular_segment_ < 0) {
        singular_segment_ = sl.seg;
      }
      sl.q_prev = qk;
      for (int j = 0; j < kJoints; ++j) sl.contrib[j] = qk[j] - sp.q_ik0[j];
    }
    for (int j = 0; j < kJoints; ++j) q[j] += sl.contrib[j];
    if (seg_new < 0 || sl.seg > seg_new) {
      seg_old = seg_new;
      seg_new = sl.seg;
    } else {
      seg_old = sl.seg;
    }
  }
  if (st != Status::kWorking) {
    *out = last_;
    ++step_;
    return st;
  }
  for (int i = 0; i < 2; ++i) {
    if (!done_slot[i]) continue;
    Slot& sl = slots_[i];
    if (dry_) plan_.segments[sl.seg].end_step = step_;
    for (int j = 0; j < kJoints; ++j) q_base_[j] += sl.contrib[j];
    sl.seg = -1;
  }
  bool all_done = next_ >= nseg && slots_[0].seg < 0 && slots_[1].seg < 0;
  if (all_done) {
    q = q_base_;
    finished_ = true;
    st = Status::kFinished;
  }
  if (seg_new < 0) seg_new = std::min(next_, nseg - 1);
  const Status r = Finish(st, q, seg_new, seg_old, ptp, out);
  return r;
}

Status Interpolator::TickSingle(JointSetpoint* out) noexcept {
  const double ovr = paused_ ? 0.0 : override_pct_ / 100.0;
  const int nseg = static_cast<int>(plan_.segments.size());
  Slot& sl = slots_[0];
  Joints dq{};
  Status st = Status::kWorking;
  int seg = next_ < nseg ? next_ : nseg - 1;
  if (next_ < nseg) {
    if (sl.seg != next_) {
      const SegmentPlan& sp = plan_.segments[next_];
      sl.seg = next_;
      sl.s = 0.0;
      FilterShape none;
      sl.gen.Reset(sp.geometry.length, none, none);
      sl.q_prev = q_single_;
      sl.started = step_;
      if (dry_) plan_.segments[next_].start_step = step_;
    }
    const SegmentPlan& sp = plan_.segments[next_];
    const double u = sl.gen.Step(sp.rate * ovr, step_);
    sl.s += u;
    if (sl.gen.done) sl.s = sp.geometry.length;
    Joints qu;
    if (sp.geometry.type == SegmentType::kPtp) {
      qu = sp.geometry.JointsAt(sl.s);
    } else {
      const IkStatus ik = kin_->Inverse(sp.geometry.At(sl.s), sl.q_prev, &qu);
      if (ik == IkStatus::kUnreachable || ik == IkStatus::kNonFinite) {
        if (dry_ && fault_segment_ < 0) {
          fault_segment_ = next_;
          fault_ik_ = ik;
        }
        *out = last_;
        ++step_;
        return ik == IkStatus::kNonFinite ? Status::kNonFinite : Status::kIkFailed;
      }
      if (ik == IkStatus::kSingular && dry_ && singular_segment_ < 0) singular_segment_ = next_;
    }
    for (int j = 0; j < kJoints; ++j) dq[j] = qu[j] - q_single_[j];
    q_single_ = qu;
    sl.q_prev = qu;
    if (u != 0.0) last_input_step_ = step_;
    if (sl.gen.done) {
      if (dry_) plan_.segments[next_].end_step = step_ + joint_filter_.shape().Settle();
      ++next_;
    }
  }
  Joints dqf{};
  joint_filter_.Step(dq.data(), dqf.data());
  for (int j = 0; j < kJoints; ++j) q_out_[j] += dqf[j];
  const int settle = joint_filter_.shape().Settle();
  // The segment whose increments entered before this one is still in the filter.
  int seg_prev = -1;
  if (seg > 0 && sl.seg == seg && step_ - sl.started < settle)
    seg_prev = seg - 1;
  if (next_ >= nseg && step_ >= last_input_step_ + settle) {
    q_out_ = q_single_;  // filter settled: remove the rounding of the summed increments
    finished_ = true;
    st = Status::kFinished;
  }
  bool ptp = plan_.segments[seg].geometry.type == SegmentType::kPtp ||
             (seg_prev >= 0 && plan_.segments[seg_prev].geometry.type == SegmentType::kPtp);
  return Finish(st, q_out_, seg, seg_prev, ptp, out);
}

}  // namespace libfit::interp

// Load(): validation and planning of a program (configuration time, allocates).
#include <algorithm>
#include <cmath>
#include <sstream>

#include "libfit/interp/interpolator.hpp"
#include "internal.hpp"

namespace libfit::interp {
namespace {

bool Fin(double v) { return std::isfinite(v); }

std::string Num(double v) {
  std::ostringstream o;
  o.precision(6);
  o << v;
  return o.str();
}

bool Fail(PlanError* e, int seg, std::string field, std::string msg) {
  if (e) {
    e->segment = seg;
    e->field = std::move(field);
    e->message = std::move(msg);
  }
  return false;
}

// Callers check t_s / ts <= kMaxFilterTaps first (TapsOk), so the cast cannot overflow.
int Taps(double t_s, double ts) { return std::max(1, static_cast<int>(std::lround(t_s / ts))); }

bool TapsOk(double t_s, double ts) { return t_s / ts <= kMaxFilterTaps; }

std::string Samples(double n, double ts) { return Num(n) + " samples (" + Num(n * ts) + " s)"; }

// Ramp of t_s as a filter: order 1 one moving average of round(t/Ts) taps;
// order 2 two cascaded, m1 + m2 - 1 = round(t/Ts), m2 = round(jerk/Ts).
FilterShape Shape(int order, double t_s, double jerk_s, double ts) {
  FilterShape f;
  const int m = Taps(t_s, ts);
  if (order == 2) {
    int m2 = jerk_s < 0.0 ? std::max(1, (m + 1) / 2) : std::clamp(Taps(jerk_s, ts), 1, m);
    f.stages = 2;
    f.taps = {m - m2 + 1, m2};
  } else {
    f.stages = 1;
    f.taps = {m, 1};
  }
  return f;
}

const char* IkWhy(IkStatus s) {
  switch (s) {
    case IkStatus::kUnreachable: return "unreachable";
    case IkStatus::kSingular: return "too close to a singularity";
    case IkStatus::kNonFinite: return "not finite";
    default: return "ok";
  }
}

}  // namespace

bool Interpolator::Load(const Program& program, Method method, PlanError* error) {
  loaded_ = false;
  program_ = program;
  method_ = method;
  plan_ = PlanSummary{};
  if (!Plan(error)) return false;
  preview_ = true;  // the dry run and the start setpoint leave the compensator's state alone
  const bool ok = DryRun(error);
  if (ok) {
    loaded_ = true;
    Restart();
  }
  preview_ = false;
  return ok;
}

bool Interpolator::Plan(PlanError* err) {
  const Program& p = program_;
  const double ts = p.sample_time_s;
  if (!(Fin(ts) && ts > 0.0 && ts <= 1.0)) return Fail(err, -1, "sample_time_s", "sample_time_s must be in (0, 1] s");
  if (p.filter_order != 1 && p.filter_order != 2) return Fail(err, -1, "filter_order", "filter_order must be 1 or 2");
  if (p.segments.empty()) return Fail(err, -1, "segments", "the program has no segments");
  const RobotSpec& r = p.robot;
  if (r.type == RobotType::kScara) {
    for (double l : r.link_mm)
      if (!(Fin(l) && l > 0.0)) return Fail(err, -1, "link_mm", "robot link lengths must be positive");
    if (r.elbow != 1 && r.elbow != -1) return Fail(err, -1, "elbow", "elbow must be 1 or -1");
  } else {
    if (!(Fin(r.r0_mm) && Fin(r.e_mm) && Fin(r.x_max_mm) && r.x_max_mm > 0.0))
      return Fail(err, -1, "robot", "cylindrical robot needs finite r0_mm, e_mm and x_max_mm > 0");
  }
  for (double w : r.joint_max)
    if (!(Fin(w) && w >= 0.0)) return Fail(err, -1, "joint_max_deg_s", "joint_max must be finite and >= 0");
  if (!(Fin(r.singular_margin_deg) && r.singular_margin_deg >= 0.0 && r.singular_margin_deg < 45.0))
    return Fail(err, -1, "singular_margin_deg", "singular_margin_deg must be in [0, 45)");
  if (!Fin(r.radial_offset_mm)) return Fail(err, -1, "robot", "radial_offset_mm must be finite");
  kin_ = MakeKinematics(r);
  if (comp_) {
    double x, th;
    if (!kin_->CompensationInputs(Joints{}, &x, &th))
      return Fail(err, -1, "robot", "compensation in the loop needs a robot with deflection-model inputs z, x, theta");
  }

  Joints q0{};
  q0[3] = p.start.z_mm;
  Joints near{};
  if (r.type == RobotType::kScara) near[1] = 90.0 * r.elbow;
  else near[0] = p.start.phi_deg;
  const IkStatus ik0 = kin_->Inverse(p.start, near, &q0);
  if (ik0 != IkStatus::kOk)
    return Fail(err, -1, "start", std::string("start pose is ") + IkWhy(ik0));
  q_start_ = q0;

  if (p.segments.size() > static_cast<std::size_t>(kMaxSegments))
    return Fail(err, -1, "segments", "the program has " + std::to_string(p.segments.size()) + " segments, at most " +
                                         std::to_string(kMaxSegments) + " are planned: split the program");
  const int n = static_cast<int>(p.segments.size());
  plan_.segments.resize(n);
  Pose pose = p.start;
  Joints q = q0;
  int max_taps = 1;
  for (int i = 0; i < n; ++i) {
    const SegmentSpec& s = p.segments[i];
    SegmentPlan& sp = plan_.segments[i];
    const std::string tn = ToString(s.type);
    if (!(Fin(s.acc_s) && s.acc_s >= 0.0)) return Fail(err, i, "acc_s", "acc_s must be finite and >= 0");
    if (!(Fin(s.dec_s) && s.dec_s >= 0.0)) return Fail(err, i, "dec_s", "dec_s must be finite and >= 0");
    if (!(Fin(s.overlap_s) && s.overlap_s >= 0.0)) return Fail(err, i, "overlap_s", "overlap_s must be finite and >= 0");
    if (!Fin(s.overlap_mm)) return Fail(err, i, "overlap_mm", "overlap_mm must be finite");
    if (!Fin(s.jerk_s)) return Fail(err, i, "jerk_s", "jerk_s must be finite");
    // jerk_s (order 2 only) is bounded by acc_s and dec_s below.
    for (const auto& [name, v] : {std::pair{"acc_s", s.acc_s}, {"dec_s", s.dec_s}})
      if (!TapsOk(v, ts))
        return Fail(err, i, name, std::string(name) + " is " + Samples(v / ts, ts) + " at sample_time_s " + Num(ts) +
                                      ": a ramp has at most " + Samples(kMaxFilterTaps, ts));
    if (i + 1 < n && s.overlap_mm < 0.0 && !(s.overlap_s / ts <= kMaxProgramSamples))
      return Fail(err, i, "overlap_s", "overlap_s is longer than a program may be (" + Samples(kMaxProgramSamples, ts) + ")");
    if (p.filter_order == 2 && s.jerk_s >= 0.0 && (s.jerk_s > s.acc_s || s.jerk_s > s.dec_s))
      return Fail(err, i, "jerk_s", "jerk_s must not exceed acc_s and dec_s");
    sp.acc = Shape(p.filter_order, s.acc_s, s.jerk_s, ts);
    sp.dec = Shape(p.filter_order, s.dec_s, s.jerk_s, ts);
    sp.q_start = q;
    std::string why;
    if (s.type == SegmentType::kPtp) {
      if (s.overlap_mm >= 0.0) return Fail(err, i, "overlap_mm", "PTP has no path length: give overlap_s");
      for (double v : s.to_joints)
        if (!Fin(v)) return Fail(err, i, "to_joints_deg", "PTP target joints must be finite");
      if (!(Fin(s.speed_pct) && s.speed_pct > 0.0 && s.speed_pct <= 100.0))
        return Fail(err, i, "speed_pct", "PTP speed_pct must be in (0, 100]");
      sp.geometry.type = SegmentType::kPtp;
      sp.geometry.q0 = q;
      sp.geometry.q1 = s.to_joints;
      sp.geometry.length = 1.0;
      double steps = 0.0;
      for (int j = 0; j < kJoints; ++j) {
        const double d = std::fabs(s.to_joints[j] - q[j]);
        if (d == 0.0) continue;
        const double w = r.joint_max[j];
        if (w <= 0.0) return Fail(err, i, "speed_pct", "PTP needs robot joint_max for every moving joint");
        steps = std::max(steps, d / (s.speed_pct / 100.0 * w * ts));
      }
      if (steps == 0.0) return Fail(err, i, "to_joints_deg", "PTP does not move");
      sp.rate = 1.0 / steps;
      q = s.to_joints;
      kin_->Forward(q, &pose);
      sp.geometry.p0 = sp.geometry.p1 = pose;
      sp.q_ik0 = sp.q_start;
    } else {
      if (!(Fin(s.speed_mm_s) && s.speed_mm_s > 0.0)) return Fail(err, i, "speed_mm_s", tn + " speed_mm_s must be > 0");
      const bool ok = s.type == SegmentType::kLp ? BuildLine(pose, s.to, &sp.geometry, &why)
                                                  : BuildArc(pose, s.via_x_mm, s.via_y_mm, s.to, &sp.geometry, &why);
      if (!ok) return Fail(err, i, s.type == SegmentType::kCp ? "via" : "to", why);
      Joints qa;
      const IkStatus ika = kin_->Inverse(pose, q, &qa);
      if (ika != IkStatus::kOk) return Fail(err, i, "", std::string("start point is ") + IkWhy(ika));
      double dev = 0.0;
      for (int j = 0; j < kJoints; ++j) dev = std::max(dev, std::fabs(qa[j] - q[j]));
      if (dev > 1e-6)
        return Fail(err, i, "", tn + " starts in another arm configuration than the robot's elbow setting "
                                  "(joints differ by " + Num(dev) + "): add a PTP into the elbow configuration");
      sp.q_ik0 = qa;
      Joints qb;
      const IkStatus ikb = kin_->Inverse(s.to, qa, &qb);
      if (ikb != IkStatus::kOk) return Fail(err, i, "to", std::string("target is ") + IkWhy(ikb));
      // Walk the geometry: reachability, singularities, and the end joints
      // unwrapped as the robot moves (the dry run checks every sample again).
      qb = qa;
      constexpr int kWalk = 2000;
      for (int k = 1; k <= kWalk; ++k) {
        const IkStatus st = kin_->Inverse(sp.geometry.At(sp.geometry.length * k / kWalk), qb, &qb);
        if (st == IkStatus::kUnreachable || st == IkStatus::kNonFinite)
          return Fail(err, i, "to", tn + " passes through an unreachable point");
        if (st == IkStatus::kSingular)
          return Fail(err, i, "to", tn + " passes within " + Num(r.singular_margin_deg) + " deg of a singularity");
      }
      const double mm = s.type == SegmentType::kLp ? 1.0 : sp.geometry.radius_mm;
      sp.rate = s.speed_mm_s * ts / mm;
      pose = s.to;
      q = qb;  // refined by the dry run (unwrapping along the path)
    }
    sp.q_end = q;
    max_taps = std::max({max_taps, sp.acc.taps[0], sp.acc.taps[1], sp.dec.taps[0], sp.dec.taps[1]});
  }

  // Nominal profile of every segment alone: duration, overlap by length, and
  // no backwards motion (dec shorter than acc on a short segment): lower the speed.
  Slot probe;
  probe.filt.Reserve(max_taps);
  std::vector<double> prof;
  long program_samples = 0;  // sum of the planned segments' samples
  long simulated = 0;        // samples simulated, retries included
  constexpr long kMaxPlanSteps = 4 * kMaxProgramSamples;
  for (int i = 0; i < n; ++i) {
    SegmentPlan& sp = plan_.segments[i];
    const SegmentSpec& s = p.segments[i];
    // Refuse a program longer than kMaxProgramSamples before simulating it:
    // at full rate throughout, a segment would take length / rate samples, so no fewer.
    const double estimate = sp.geometry.length / sp.rate;
    if (!(program_samples + estimate <= kMaxProgramSamples))
      return Fail(err, i, "speed_mm_s",
                  "the program up to this segment takes at least " + Samples(program_samples + estimate, ts) +
                      ", more than the " + Samples(kMaxProgramSamples, ts) + " a program may have: raise the speed "
                      "or split the program");
    for (int attempt = 0;; ++attempt) {
      probe.gen.Reset(sp.geometry.length, sp.acc, sp.dec);
      probe.filt.Reset(sp.acc, sp.dec);
      prof.clear();
      double sum = 0.0;
      bool backwards = false;
      for (long k = 0;; ++k) {
        const double ds = probe.filt.Step(probe.gen.Step(sp.rate, k));
        if (ds < -1e-12 * sp.rate) backwards = true;
        sum += ds;
        prof.push_back(sum);
        if (probe.gen.done && k >= probe.gen.LastMotion()) break;
        auto slowed = [&] {
          return attempt == 0 ? std::string()
                              : " (this segment slowed " + std::to_string(attempt) +
                                    " times by 5 % to avoid backwards motion: lengthen it or shorten dec_s)";
        };
        if (program_samples + k > kMaxProgramSamples)
          return Fail(err, i, attempt == 0 ? "speed_mm_s" : "dec_s",
                      "the program up to this segment takes more than the " + Samples(kMaxProgramSamples, ts) +
                          " a program may have" + (attempt == 0 ? ": raise the speed or split the program" : slowed()));
        if (++simulated > kMaxPlanSteps)
          return Fail(err, i, "dec_s", "planning the program up to this segment simulates more than " +
                                           Samples(static_cast<double>(kMaxPlanSteps), ts) + slowed());
      }
      if (!backwards) break;
      if (attempt > 200) return Fail(err, i, "dec_s", "cannot plan this segment without backwards motion");
      sp.rate *= 0.95;
      sp.speed_scale *= 0.95;
    }
    sp.duration_steps = static_cast<long>(prof.size());
    program_samples += sp.duration_steps;
    if (i + 1 == n) {
      sp.overlap_samples = 0;
    } else if (s.overlap_mm >= 0.0) {
      // Next starts at the first step whose remaining length (before it) <= overlap_mm.
      const double mm = sp.geometry.MmPerUnit(), len = sp.geometry.length;
      long first = sp.duration_steps;
      for (long k = 0; k < sp.duration_steps; ++k) {
        const double before = k == 0 ? 0.0 : prof[k - 1];
        if ((len - before) * mm <= s.overlap_mm + 1e-9) {
          first = k;
          break;
        }
      }
      sp.overlap_samples = static_cast<int>(sp.duration_steps - first + 1);
      if (sp.overlap_samples <= 1) sp.overlap_samples = 0;
    } else {
      sp.overlap_samples = static_cast<int>(std::lround(s.overlap_s / ts));
    }
    const char* of = s.overlap_mm >= 0.0 ? "overlap_mm" : "overlap_s";
    if (sp.overlap_samples > sp.duration_steps + 1)
      return Fail(err, i, of, "overlap " + Num(sp.overlap_samples * ts) + " s is longer than the segment (" +
                                  Num(sp.duration_steps * ts) + " s)");
  }
  for (int i = 0; i + 1 < n; ++i) {
    const SegmentPlan& a = plan_.segments[i];
    const SegmentPlan& b = plan_.segments[i + 1];
    if (a.overlap_samples > b.duration_steps + 1)
      return Fail(err, i, p.segments[i].overlap_mm >= 0.0 ? "overlap_mm" : "overlap_s",
                  "overlap " + Num(a.overlap_samples * ts) + " s is longer than the next segment (" +
                      Num(b.duration_steps * ts) + " s)");
  }

  if (method_ == Method::kSingle) {
    // One filter of one length on joint increments: acc = dec = overlap everywhere.
    const FilterShape f = plan_.segments[0].acc;
    const int m = f.Settle() + 1;
    for (int i = 0; i < n; ++i) {
      const SegmentSpec& s = p.segments[i];
      const SegmentPlan& sp = plan_.segments[i];
      const bool last = i + 1 == n;
      std::string bad;
      if (sp.acc.taps != f.taps || sp.acc.stages != f.stages) bad = "acc_s";
      else if (sp.dec.taps != f.taps || sp.dec.stages != f.stages) bad = "dec_s";
      else if (!last && s.overlap_mm >= 0.0) bad = "overlap_mm";
      else if (!last && sp.overlap_samples != m) bad = "overlap_s";
      if (!bad.empty())
        return Fail(err, i, bad,
                    "method single (one filter on joint increments) needs acc_s = dec_s = overlap_s, the same on "
                    "every segment (" + Num(m * ts) + " s from segment 1); this segment has acc_s " + Num(s.acc_s) +
                        ", dec_s " + Num(s.dec_s) + ", overlap_s " +
                        (s.overlap_mm >= 0.0 ? "(by length)" : Num(s.overlap_s)) + ": use method dual");
      if (sp.speed_scale != 1.0)
        return Fail(err, i, "speed_mm_s", "segment too short for its speed and ramps");
    }
    joint_filter_.Reserve(max_taps, kJoints);
  }
  for (int i = 0; i < 2; ++i) slots_[i].filt.Reserve(max_taps);
  return true;
}

bool Interpolator::DryRun(PlanError* err) {
  const double ts = program_.sample_time_s;
  dry_ = true;
  fault_segment_ = singular_segment_ = conflict_segment_ = -1;
  fault_ik_ = IkStatus::kOk;
  slot_conflict_ = false;
  const bool paused = paused_;
  const double ovr = override_pct_;
  paused_ = false;
  override_pct_ = 100.0;
  plan_.max_override_pct = 100.0;
  for (auto& sp : plan_.segments) sp.start_step = sp.end_step = -1;
  loaded_ = true;
  Restart();
  long limit = 10;
  for (const auto& sp : plan_.segments) limit += sp.duration_steps + 10;
  JointSetpoint out;
  Status st = Status::kWorking;
  long k = 0;
  for (; k < limit; ++k) {
    st = Tick(&out);
    if (st != Status::kWorking) break;
  }
  loaded_ = false;
  dry_ = false;
  paused_ = paused;
  override_pct_ = ovr;
  auto seg_name = [&](int i) {
    return std::string(ToString(plan_.segments[std::max(0, i)].geometry.type));
  };
  if (fault_segment_ >= 0 && st == Status::kCompensationFailed)
    return Fail(err, fault_segment_, "", "the compensator refused a pose on this segment");
  if (fault_segment_ >= 0)
    return Fail(err, fault_segment_, "to",
                seg_name(fault_segment_) + " passes through " +
                    (fault_ik_ == IkStatus::kNonFinite ? "a non-finite pose" : "an unreachable point"));
  if (singular_segment_ >= 0)
    return Fail(err, singular_segment_, "to",
                seg_name(singular_segment_) + " passes within " + Num(program_.robot.singular_margin_deg) +
                    " deg of a singularity");
  if (slot_conflict_)
    return Fail(err, conflict_segment_ - 1, "overlap_s",
                "overlap window reaches back into the segment before: at most two segments may move at once");
  if (st != Status::kFinished) return Fail(err, -1, "", "internal: the dry run did not finish");
  if (plan_.peak_speed_ratio > 1.0 + 1e-6) {
    // Name the joint and the segment: rerun to find the first sample over the limit.
    dry_ = false;
    loaded_ = true;
    Restart();
    Joints prev = q_start_;
    int seg = -1, joint = -1;
    double speed = 0.0;
    for (long i = 0; i < k + 1 && seg < 0; ++i) {
      JointSetpoint sp;
      const Status s2 = Tick(&sp);
      for (int j = 0; j < kJoints && seg < 0; ++j) {
        const double w = program_.robot.joint_max[j];
        if (w > 0.0 && std::fabs(sp.q[j] - prev[j]) / ts > w * (1.0 + 1e-6)) {
          seg = sp.segment;
          joint = j;
          speed = std::fabs(sp.q[j] - prev[j]) / ts;
        }
      }
      prev = sp.q;
      if (s2 == Status::kFinished) break;
    }
    loaded_ = false;
    return Fail(err, seg, "speed_mm_s",
                "joint " + std::to_string(joint + 1) + " speed " + Num(speed) + " exceeds joint_max " +
                    Num(program_.robot.joint_max[joint]));
  }
  // Programmed end joints along the path (unwrapped as the robot moves).
  plan_.total_steps = k + 1;
  plan_.cycle_time_s = plan_.total_steps * ts;
  plan_.max_override_pct =
      plan_.peak_speed_ratio > 0.0 ? std::min(kMaxOverridePct, 100.0 / plan_.peak_speed_ratio) : kMaxOverridePct;
  override_pct_ = std::min(override_pct_, plan_.max_override_pct);
  return true;
}

}  // namespace libfit::interp

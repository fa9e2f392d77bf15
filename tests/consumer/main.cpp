// Minimal robot-controller integration of the real-time modules, built against
// the INSTALLED package (find_package(libfit), targets libfit::runtime and
// libfit::interp). This is the example of docs/runtime.md; CTest
// `package_consumer` builds and runs it (tests/consumer/run.sh).
//
//   consumer COMP.json [COMP2.json ...]
//
// For each compensation file:
//  1. configuration time: load it once (all parsing, validation, allocation);
//  2. per control cycle: Inverse (z_r -> z' = z_r + dz, paper Eq. 9) and
//     Forward (z' -> z_r, what the operator sees), with status handling;
//  3. the interpolator's tick loop with the compensator in the loop (an LP
//     move extending the arm at theta = 90 deg), checking that the reference
//     z the user programmed is recovered from every commanded z'.
// Exit 0 when every check holds, 1 otherwise.
#include <array>
#include <cmath>
#include <cstdio>
#include <string>

#include "libfit/interp/compensator.hpp"
#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/program.hpp"
#include "libfit/runtime/compensator.hpp"

namespace rt = libfit::runtime;
namespace li = libfit::interp;

namespace {

int failures = 0;
void Expect(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "consumer: FAILED: %s\n", what);
    ++failures;
  }
}

// The controller's adapter from the runtime compensator to the
// interpolator's compensation interface. Extra model channels (payload_kg,
// arm_id, T_mm, ...) come from the controller's state; they are set by name
// at configuration time and updated by index in real time.
class LoopCompensator final : public li::ZCompensator {
 public:
  explicit LoopCompensator(rt::Compensator* c) : comp_(c), probe_(*c) {}  // c loaded
  // Configuration time: where a named channel lives (-1: the model does not use it).
  int Channel(const char* name) const { return comp_->FindChannel(name); }
  void SetChannel(int index, double value) noexcept {
    if (index >= 0 && index < rt::Compensator::kMaxChannels) channels_[static_cast<std::size_t>(index)] = value;
  }
  bool Inverse(double z_r_mm, double x_mm, double theta_deg, double* z_cmd_mm) noexcept override {
    const rt::InverseResult r = comp_->Inverse(z_r_mm, x_mm, theta_deg, channels_.data());
    last_ = r;
    if (static_cast<int>(r.status) < 0) return false;  // interpolator reports kCompensationFailed
    *z_cmd_mm = r.z_cmd_mm;
    return true;
  }
  // Interpolator::Load's dry run: Inverse on a copy with a fresh rate limiter
  // and *comp_'s lag states (LagFilter::kCompensator), *comp_ untouched.
  bool Preview(double z_r_mm, double x_mm, double theta_deg, double* z_cmd_mm) const noexcept override {
    probe_.Reset();
    probe_.CopyLagStates(*comp_);
    const rt::InverseResult r = probe_.Inverse(z_r_mm, x_mm, theta_deg, channels_.data());
    if (static_cast<int>(r.status) < 0) return false;
    *z_cmd_mm = r.z_cmd_mm;
    return true;
  }
  const rt::InverseResult& last() const noexcept { return last_; }

 private:
  rt::Compensator* comp_;
  mutable rt::Compensator probe_;
  std::array<double, rt::Compensator::kMaxChannels> channels_{};
  rt::InverseResult last_{};
};

void RunOne(const std::string& path) {
  std::printf("consumer: %s\n", path.c_str());
  // 1. Configuration time.
  rt::CompensatorOptions options;
  options.envelope_policy = rt::EnvelopePolicy::kClamp;  // outside the envelope: nearest point + flag
  options.max_abs_dz_mm = 50.0;                          // safety cap
  options.max_step_dz_mm = 0.05;                         // per cycle (1 ms): 50 mm/s of dz at most
  options.lag_filter = rt::LagFilter::kCompensator;      // a lagged channel's slot: the raw sensor
  std::string why;
  Expect(options.IsValid(&why), "options valid");
  rt::Compensator comp;
  rt::LoadError err;
  if (comp.LoadPath(path, options, &err) != rt::LoadStatus::kOk) {
    std::fprintf(stderr, "consumer: cannot load %s\n", err.Format().c_str());
    ++failures;
    return;
  }
  std::printf("  loaded: %d extra channel(s), robot %s\n", comp.num_channels(),
              comp.file().provenance.robot_id.c_str());
  std::array<double, rt::Compensator::kMaxChannels> channels{};  // e.g. payload_kg = 0

  // 2. Per cycle: the lag filter (of the file's lagged channels, if any),
  // inverse, then forward of what was commanded.
  const double z_r = 1200.0, x = 3000.0, theta = 45.0;  // mm, mm, deg
  comp.Reset();
  Expect(comp.Step(0.001, channels.data()).status == rt::Status::kOk, "step ok");
  const rt::InverseResult inv = comp.Inverse(z_r, x, theta, channels.data());
  Expect(inv.status == rt::Status::kOk, "inverse ok inside the envelope");
  Expect(inv.dz_mm > 1.0 && inv.dz_mm < 50.0, "dz is a sag of some mm (fork low: positive)");
  Expect(inv.z_cmd_mm == z_r + inv.dz_mm, "z' = z_r + dz");
  const rt::ForwardResult fwd = comp.Forward(inv.z_cmd_mm, x, theta, channels.data());
  Expect(fwd.status == rt::Status::kOk, "forward ok");
  Expect(std::fabs(fwd.z_mm - z_r) < 1e-9, "forward recovers z_r");
  std::printf("  z_r %.3f mm -> z' %.6f mm (dz %.6f mm) -> z_r %.12f mm\n", z_r, inv.z_cmd_mm, inv.dz_mm, fwd.z_mm);

  // Statuses: never an exception, always a usable output.
  const rt::InverseResult bad = comp.Inverse(z_r, std::nan(""), theta, channels.data());
  Expect(bad.status == rt::Status::kNonFinite, "NaN input -> kNonFinite");
  Expect(bad.dz_mm == inv.dz_mm, "on error dz holds the last applied value");
  comp.Reset();
  const rt::InverseResult out = comp.Inverse(z_r, 5000.0, theta, channels.data());  // beyond the stroke
  Expect(out.status == rt::Status::kLimited && (out.flags & rt::kFlagClamped), "outside the envelope -> clamped");

  // 3. Interpolator tick loop with the compensator in the loop. The
  // cylindrical robot of the contract: joints (theta_deg, x_mm, T_mm, z_mm);
  // at theta = 90 deg the TCP is at (T - e, r0 + x).
  li::Program prog;
  prog.robot.type = li::RobotType::kCylindrical;
  prog.robot.r0_mm = 850.0;
  prog.robot.e_mm = 35.0;
  prog.robot.x_max_mm = 3697.0;
  prog.robot.joint_max = {180.0, 3200.0, 1500.0, 1100.0};  // deg/s, mm/s, mm/s, mm/s
  prog.sample_time_s = 0.001;
  prog.filter_order = 1;
  prog.start = {-35.0, 850.0 + 300.0, 90.0, 1200.0};  // x_mm, y_mm, phi_deg, z_mm: arm at 300 mm
  li::SegmentSpec lp;
  lp.type = li::SegmentType::kLp;
  lp.to = {-35.0, 850.0 + 3000.0, 90.0, 1200.0};  // extend the arm to 3000 mm at constant z_r
  lp.speed_mm_s = 1000.0;
  lp.acc_s = lp.dec_s = 0.5;
  prog.segments.push_back(lp);

  comp.Reset();  // the checks above moved the rate limiter: afresh for the motion
  LoopCompensator loop(&comp);
  li::Interpolator ip;
  ip.SetCompensator(&loop);  // before Load
  li::PlanError perr;
  // Configuration time: allocates, dry-runs the plan through loop.Preview (comp's state untouched).
  if (!ip.Load(prog, li::Method::kDual, &perr)) {
    std::fprintf(stderr, "consumer: plan refused: %s\n", perr.Format().c_str());
    ++failures;
    return;
  }
  li::JointSetpoint sp;
  long ticks = 0, limited = 0;
  double max_forward_err_mm = 0.0, max_dz_mm = 0.0;
  li::Status st = li::Status::kWorking;
  while (st == li::Status::kWorking) {
    st = ip.Tick(&sp);  // real time: no allocation, no exceptions
    ++ticks;
    if (st != li::Status::kWorking && st != li::Status::kFinished) {
      std::fprintf(stderr, "consumer: tick %ld: %s\n", ticks, li::ToString(st));
      ++failures;
      break;
    }
    if (loop.last().status == rt::Status::kLimited) ++limited;
    // send(sp.q[0], sp.q[1], sp.q[2], sp.z_cmd_mm) to the drives here.
    // The position shown to the operator: forward kinematics of what was commanded.
    const rt::ForwardResult shown = comp.Forward(sp.z_cmd_mm, sp.q[1], sp.q[0], channels.data());
    if (shown.status == rt::Status::kOk)
      max_forward_err_mm = std::fmax(max_forward_err_mm, std::fabs(shown.z_mm - sp.q[3]));
    else
      max_forward_err_mm = INFINITY;
    max_dz_mm = std::fmax(max_dz_mm, sp.z_cmd_mm - sp.q[3]);
  }
  Expect(st == li::Status::kFinished, "motion finished");
  Expect(std::fabs(sp.q[1] - 3000.0) < 1e-6, "arm at 3000 mm at the end");
  Expect(max_forward_err_mm < 1e-9, "operator's z equals the programmed z_r every tick");
  Expect(limited == 0, "no rate limiting on a 1000 mm/s move (the dry run left the limiter alone)");
  // Independent value: at a node of the paper's table (z = z_m/2, theta = 90
  // deg) Eq. 5-8 give dz = (x/x_m)^2 delta[1][2] at that z, which is what the
  // Eq. 9 option applies there (the default evaluates dz at z' instead);
  // valid when the fitted model is the paper's (the legacy projection is exact).
  const rt::CompFile& f = comp.file();
  if (f.legacy.projection_max_abs_mm < 1e-9 && f.z_max_mm == 2400.0) {
    const double want = std::pow(3000.0 / f.x_max_mm, 2) * f.legacy.delta_mm[1][2];
    rt::CompensatorOptions eq9_options;
    eq9_options.eq9 = true;
    rt::Compensator eq9;
    Expect(eq9.Load(f, eq9_options, nullptr) == rt::LoadStatus::kOk, "Eq. 9 compensator loads");
    const rt::InverseResult at_node = eq9.Inverse(sp.q[3], sp.q[1], sp.q[0], channels.data());
    Expect(std::fabs(at_node.dz_mm - want) < 1e-9, "Eq. 9 dz at the node = (x/x_m)^2 delta_23 (paper Eq. 5)");
    const rt::ForwardResult back = comp.Forward(sp.z_cmd_mm, sp.q[1], sp.q[0], channels.data());
    Expect(std::fabs(back.dz_mm - (sp.z_cmd_mm - sp.q[3])) < 1e-9, "the exact command's dz is dz at z'");
  }
  std::printf("  tick loop: %ld ticks (%.3f s), max dz %.6f mm, max |forward(z') - z_r| %.3g mm\n", ticks, sp.t_s,
              max_dz_mm, max_forward_err_mm);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: consumer COMP.json [COMP2.json ...]\n");
    return 2;
  }
  for (int i = 1; i < argc; ++i) RunOne(argv[i]);
  std::printf("consumer: %s\n", failures == 0 ? "ok" : "FAILED");
  return failures == 0 ? 0 : 1;
}

// Simulated logs for the diagnosis tests: a log with one effect undeclared
// and the same log (same seed) without it, fitted and diagnosed the way
// `deflect fit` does it, and the exported (compensable) model's error against
// the simulator's truth on a grid over the measured envelope.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <set>
#include <string>
#include <vector>

#include "libfit/diag/diagnose.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/fit/pipeline.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/prep/classify.hpp"
#include "libfit/prep/derived.hpp"
#include "libfit/sim/scenario.hpp"
#include "libfit/sim/simulator.hpp"
#include "libfit/sim/truth.hpp"

namespace libfit::diag::test {

// Settings other than data/ (sample rate 20 Hz vs 10, 5 x stops vs 4,
// other strokes, deltas and stations, no sweeps).
inline sim::Scenario BaseScenario(std::uint64_t seed) {
  sim::Scenario s = sim::ParseScenario(nlohmann::json::object(), "<diag test>");
  const double f = static_cast<double>(seed % 89) / 89.0;
  s.robot.x_max_mm = 3300.0 + 300.0 * f;
  s.robot.z_max_mm = 2100.0 + 200.0 * f;
  s.robot.r0_mm = 800.0 + 50.0 * f;
  s.robot.e_mm = 25.0 + 10.0 * f;
  s.robot.deltas_mm = {{{16.0 + f, 17.5, 15.8, 17.0 - f}, {13.1, 14.0 + f, 12.9, 13.8}, {7.7, 8.6, 7.2 + f, 8.1}}};
  s.stations[0].position_mm = {8200.0 + 300.0 * f, -900.0, 1250.0};
  s.stations[0].yaw_deg = 175.0 - 3.0 * f;
  s.stations[1].position_mm = {-4800.0 - 200.0 * f, 1300.0, 950.0 + 50.0 * f};
  s.stations[1].roll_deg = 0.2 + 0.2 * f;
  s.program.sample_rate_hz = 20.0;
  s.program.z_mm = {0.0, 1050.0, 2100.0 + 200.0 * f};
  s.program.x_steps = 5;
  s.program.dwell_s = 3.5;
  s.program.station_change_s = 10.0;
  s.program.sweeps.clear();
  return s;
}

struct Run {
  sim::Scenario scenario;
  fit::FitProblem problem;
  fit::ModelFit baseline;
  DiagnosisResult diag;
  double truth_error_mm = 0.0;   // exported model vs truth, rms over the grid (constant removed)
  double baseline_error_mm = 0.0;
  double seconds = 0.0;
};

inline fit::FitProblem MakeProblem(const sim::Scenario& s, std::uint64_t seed) {
  sim::SimOutput out = sim::Simulate(s, seed);
  prep::AddDerivedChannels(out.log);
  std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(out.log, prep::ClassifyOptions{})};
  return fit::MakeFitProblem({out.log}, cls, fit::GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
}

inline std::vector<double> Levels(const fit::FitProblem& p, const std::string& ch) {
  std::set<double> v;
  const int c = p.FindChannel(ch);
  if (c < 0) return {};
  for (int g = 0; g < p.num_groups(); ++g)
    if (std::isfinite(p.channel(g, c))) v.insert(std::round(p.channel(g, c) * 1e3) / 1e3);
  return {v.begin(), v.end()};
}

inline std::vector<double> Linspace(double lo, double hi, int n) {
  std::vector<double> v;
  for (int k = 0; k < n; ++k) v.push_back(n == 1 ? lo : lo + (hi - lo) * k / (n - 1));
  return v;
}

// Compensable model vs the truth's compensable sag (fork + rail + z_error) on
// a grid: measured theta directions, payload and arm levels; 7 z and 7 x over
// the measured range; T at the measured levels and their midpoints. A constant
// difference is removed: it is the stations' vertical offset (gauge), not
// observable by a tracker. Channels of nuisance blocks get their median.
// midpoints = false: the measured T levels only.
inline double TruthError(const sim::Scenario& s, const fit::FitProblem& p, const model::Model& m, bool midpoints = true) {
  const sim::TrueDeflection truth(s);
  const auto th = Levels(p, "theta_deg");
  const auto zl = Levels(p, "z_mm"), xl = Levels(p, "x_mm");
  const auto zs = Linspace(zl.front(), zl.back(), 7), xs = Linspace(xl.front(), xl.back(), 7);
  std::vector<double> Ts = Levels(p, "T_mm");
  for (std::size_t k = 0, n = Ts.size(); k + 1 < n && midpoints; ++k) Ts.push_back(0.5 * (Ts[k] + Ts[k + 1]));
  std::vector<double> pay = Levels(p, "payload_kg"), arm = Levels(p, "arm_id");
  if (pay.empty()) pay = {0.0};
  if (arm.empty()) arm = {0.0};
  std::vector<double> in(static_cast<std::size_t>(m.num_variables()), 0.0);
  for (int k = 3; k < m.num_variables(); ++k) {
    const int c = p.FindChannel(m.variables()[static_cast<std::size_t>(k)]);
    std::vector<double> v;
    for (int g = 0; g < p.num_groups(); ++g) v.push_back(p.channel(g, c));
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    in[static_cast<std::size_t>(k)] = v[v.size() / 2];
  }
  const int iT = m.FindVariable("T_mm"), ip = m.FindVariable("payload_kg"), ia = m.FindVariable("arm_id");
  std::vector<double> d;
  for (double t : th)
    for (double z : zs)
      for (double x : xs)
        for (double T : Ts)
          for (double pl : pay)
            for (double a : arm) {
              sim::RobotState st;
              st.z_mm = z;
              st.x_mm = x;
              st.theta_deg = t;
              st.T_mm = T;
              st.payload_kg = pl;
              st.arm_id = static_cast<int>(a);
              in[0] = z;
              in[1] = x;
              in[2] = t;
              if (iT >= 0) in[static_cast<std::size_t>(iT)] = T;
              if (ip >= 0) in[static_cast<std::size_t>(ip)] = pl;
              if (ia >= 0) in[static_cast<std::size_t>(ia)] = a;
              d.push_back(m.EvaluateCompensable(in.data()) - truth.Evaluate(st).compensable_mm());
            }
  double mean = 0.0;
  for (double v : d) mean += v;
  mean /= static_cast<double>(d.size());
  double ss = 0.0;
  for (double v : d) ss += (v - mean) * (v - mean);
  return std::sqrt(ss / static_cast<double>(d.size()));
}

inline Run RunCase(const sim::Scenario& s, std::uint64_t seed, const DiagnosisOptions& o = DiagnosisOptions{}) {
  Run r;
  r.scenario = s;
  const auto t0 = std::chrono::steady_clock::now();
  auto el = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  r.problem = MakeProblem(s, seed);
  std::fprintf(stderr, "    problem %.2f s\n", el());
  r.baseline = fit::FitModel(r.problem, fit::PaperSpec(r.problem), "paper", o.pipeline);
  std::fprintf(stderr, "    baseline %.2f s (hold-out folds %d)\n", el(), r.baseline.holdout.folds);
  r.diag = Diagnose(r.problem, r.baseline, o);
  std::fprintf(stderr, "    diagnose %.2f s\n", el());
  r.truth_error_mm = TruthError(s, r.problem, r.diag.final_fit.fit.model);
  r.baseline_error_mm = TruthError(s, r.problem, r.baseline.fit.model);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("  groups %d, baseline hold-out %.4f mm, final hold-out %.4f mm, effects:", r.problem.num_groups(),
              r.baseline.holdout.rms_mm, r.diag.final_fit.holdout.rms_mm);
  for (const auto& e : r.diag.effects) std::printf(" '%s'", e.candidate.name.c_str());
  std::printf("; truth error baseline %.4f final %.4f mm; %.1f s\n", r.baseline_error_mm, r.truth_error_mm, r.seconds);
  return r;
}

inline bool UsesChannel(const EffectResult& e, const std::string& ch) {
  return std::find(e.candidate.channels.begin(), e.candidate.channels.end(), ch) != e.candidate.channels.end();
}

}  // namespace libfit::diag::test

// The planner against independent computations: its predicted covariance
// against the fit's own (Ceres) covariance of the simulated program, its
// predicted dz sigma against a Monte Carlo of the fit on simulated noise, the
// exchange against random designs and a from-scratch criterion, the budget
// refusal, the approach rule on the simulator's motion, the run time on the
// simulator's timeline, the dwells of a grid program counted from its definition.
#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/fit/problem.hpp"
#include "libfit/prep/classify.hpp"
#include "libfit/io/error.hpp"
#include "libfit/io/json_input.hpp"
#include "libfit/plan/plan.hpp"
#include "libfit/sim/motion.hpp"
#include "libfit/sim/random.hpp"
#include "libfit/sim/simulator.hpp"
#include "sweep.hpp"

namespace {

using namespace libfit;
using nlohmann::json;

// A robot unlike the bundled data (strokes, offsets, stations), 20 Hz.
plan::PlanRequest Request(double budget_s, json extra = json::object()) {
  json j = extra;
  j["budget_s"] = budget_s;
  plan::PlanRequest r = plan::ParsePlanRequest(j, "<test>", "");
  sim::Scenario& s = r.scenario;
  s.robot.x_max_mm = 3300.0;
  s.robot.z_max_mm = 2000.0;
  s.robot.r0_mm = 780.0;
  s.robot.e_mm = 25.0;
  s.program.sample_rate_hz = 20.0;
  s.stations[0].position_mm = {8200.0, -900.0, 1200.0};
  s.stations[1].position_mm = {-5000.0, 1300.0, 1100.0};
  return r;
}

// The program simulated without noise, vibration or glitches, grouped as
// `deflect fit` groups it.
struct Simulated {
  sim::SimOutput out;
  fit::FitProblem problem;
};
Simulated SimulateQuiet(sim::Scenario s) {
  s.tracker.noise_um = s.tracker.noise_um_per_m = 0.0;
  s.tracker.beam_breaks_per_min = 0.0;
  s.tracker.outlier_rate = 0.0;
  s.tracker.relock_samples = 0;
  s.robot.vibration.enabled = false;
  Simulated q;
  q.out = sim::Simulate(s, 7);
  const std::vector<std::vector<io::SampleClass>> cls = {prep::ClassifySamples(q.out.log, prep::ClassifyOptions{})};
  q.problem = fit::MakeFitProblem({q.out.log}, cls, fit::GroupingOptions{}, s.robot.x_max_mm, s.robot.z_max_mm);
  return q;
}

// Groups <-> the plan's dwells, in order; sigma of each group set to the plan's
// noise model. The log's first sample (the robot at rest before the first
// move, a one-sample group) is not a planned dwell: it gets no weight.
void MatchGroups(fit::FitProblem* problem, const plan::PlanResult& p, const plan::InformationModel& im) {
  int off = 0;
  if (problem->num_groups() > 0 && problem->groups[0].count == 1 && problem->groups[0].t_begin_s == 0.0) {
    problem->groups[0].sigma_mm = Eigen::Vector3d::Constant(1e6);
    off = 1;
  }
  ASSERT_EQ(problem->num_groups() - off, static_cast<int>(p.route.poses.size()));
  for (int g = off; g < problem->num_groups(); ++g) {
    auto& gr = problem->groups[static_cast<std::size_t>(g)];
    const plan::Pose& q = p.route.poses[static_cast<std::size_t>(g - off)];
    ASSERT_NEAR(gr.z_mm, q.z_mm, 1e-9) << g;
    ASSERT_NEAR(gr.x_mm, q.x_mm, 1e-9) << g;
    ASSERT_NEAR(gr.theta_deg, q.theta_deg, 1e-9) << g;
    ASSERT_EQ(problem->stations[static_cast<std::size_t>(gr.station)].id, q.station) << g;
    gr.sigma_mm = Eigen::Vector3d::Constant(im.SigmaMm(q));
  }
}

fit::FitOptions LinearFit() {
  fit::FitOptions o;
  o.loss = fit::LossKind::kNone;
  o.scale_covariance = false;
  o.num_threads = 1;
  return o;
}

TEST(Prediction, EqualsTheFitsCovarianceOfTheSimulatedProgram) {
  plan::PlanRequest r = Request(420.0);
  r.scenario.robot.deltas_mm = {};  // no sag: the fit's Jacobian is then the planner's exactly
  const plan::PlanResult p = plan::MakePlan(r);
  ASSERT_EQ(p.status, plan::PlanStatus::kOk) << p.message;
  const plan::InformationModel im(plan::BuildModel(r), r.scenario, r.passes, r.noise);
  Simulated q = SimulateQuiet(p.program);
  MatchGroups(&q.problem, p, im);
  if (HasFatalFailure()) return;
  const fit::FitResult f = fit::Fit(q.problem, fit::PaperSpec(q.problem), LinearFit());
  ASSERT_TRUE(f.summary.usable) << f.summary.message;
  ASSERT_EQ(f.coefficient_covariance.rows(), 12);
  const Eigen::MatrixXd& Cp = p.prediction.coefficient_covariance;
  const double scale = Cp.cwiseAbs().maxCoeff();
  std::printf("fit covariance vs predicted: max abs difference %.2e of max %.2e mm^2\n",
              (f.coefficient_covariance - Cp).cwiseAbs().maxCoeff(), scale);
  EXPECT_LT((f.coefficient_covariance - Cp).cwiseAbs().maxCoeff(), 1e-6 * scale)
      << "fit:\n" << f.coefficient_covariance << "\nplan:\n" << Cp;
  // And dz's sigma at every envelope point through the fit's own DzSigma.
  std::vector<double> in(3);
  double worst = 0.0;
  for (std::size_t k = 0; k < p.envelope.points.size(); ++k) {
    im.Inputs(p.envelope.points[k], in.data());
    const double s = f.DzSigma(in.data());
    worst = std::max(worst, std::abs(s - p.prediction.sigma_mm[k]));
  }
  EXPECT_LT(worst, 1e-6 * p.prediction.max_sigma_mm);
}

TEST(Prediction, MatchesAMonteCarloOfTheFitOnSimulatedNoise) {
  const plan::PlanRequest r = Request(300.0);
  const plan::PlanResult p = plan::MakePlan(r);
  ASSERT_EQ(p.status, plan::PlanStatus::kOk) << p.message;
  const plan::InformationModel im(plan::BuildModel(r), r.scenario, r.passes, r.noise);
  Simulated q = SimulateQuiet(p.program);
  MatchGroups(&q.problem, p, im);
  if (HasFatalFailure()) return;
  fit::FitOptions o = LinearFit();
  o.compute_covariance = false;
  o.compute_observability = false;
  const fit::FitResult exact = fit::Fit(q.problem, fit::PaperSpec(q.problem), o);
  ASSERT_TRUE(exact.summary.usable);
  const std::size_t E = p.envelope.points.size();
  std::vector<std::vector<double>> inputs(E, std::vector<double>(3));
  std::vector<double> truth(E);
  for (std::size_t k = 0; k < E; ++k) {
    im.Inputs(p.envelope.points[k], inputs[k].data());
    truth[k] = exact.model.Evaluate(inputs[k].data());
  }
  const int K = 200;
  std::vector<double> ss(E, 0.0);
  sim::Rng rng(libfit::test::Seed(), 99);
  for (int rep = 0; rep < K; ++rep) {
    fit::FitProblem noisy = q.problem;
    for (auto& g : noisy.groups)
      for (int a = 0; a < 3; ++a) g.mean_mm[a] += g.sigma_mm[a] * rng.Normal();
    const fit::FitResult f = fit::Fit(noisy, fit::PaperSpec(noisy), o, &exact);
    ASSERT_TRUE(f.summary.usable);
    for (std::size_t k = 0; k < E; ++k) {
      const double d = f.model.Evaluate(inputs[k].data()) - truth[k];
      ss[k] += d * d;
    }
  }
  double mc2 = 0.0, pr2 = 0.0;
  std::size_t kmax = 0;
  for (std::size_t k = 0; k < E; ++k) {
    mc2 += ss[k] / K;
    pr2 += p.prediction.sigma_mm[k] * p.prediction.sigma_mm[k];
    if (p.prediction.sigma_mm[k] > p.prediction.sigma_mm[kmax]) kmax = k;
  }
  // K = 200 draws: the sd of an sd estimate is ~5 %; 15 % is 3 of them.
  const double ratio_rms = std::sqrt(mc2 / pr2);
  EXPECT_NEAR(ratio_rms, 1.0, 0.15) << "Monte Carlo rms sd / predicted rms sd";
  const double ratio_max = std::sqrt(ss[kmax] / K) / p.prediction.sigma_mm[kmax];
  std::printf("Monte Carlo (%d fits, %zu dwells): rms sd %.3f um, predicted %.3f um (ratio %.3f); at the largest: ratio %.3f\n", K,
              p.route.poses.size(), std::sqrt(mc2 / E) * 1e3, std::sqrt(pr2 / E) * 1e3, ratio_rms, ratio_max);
  EXPECT_NEAR(ratio_max, 1.0, 0.2) << "at the envelope point of the largest predicted sd";
}

struct ExchangeCase {
  plan::Criterion criterion;
  plan::ExchangeMode mode;
};

class ExchangeTest : public ::testing::TestWithParam<ExchangeCase> {};

TEST_P(ExchangeTest, NeverWorsensAndBeatsRandomDesigns) {
  const plan::PlanRequest r = Request(600.0);
  const plan::InformationModel im(plan::BuildModel(r), r.scenario, r.passes, r.noise);
  const plan::Candidates c = plan::MakeCandidates(r, plan::ResolveCandidates(r));
  const plan::EnvelopeGrid env = plan::MakeEnvelope(plan::ResolveEnvelope(r), im);
  const Eigen::MatrixXd W = plan::EnvelopeMoment(im, env);
  plan::ExchangeOptions o;
  o.criterion = GetParam().criterion;
  o.mode = GetParam().mode;
  o.restarts = 1;
  o.seed = libfit::test::Seed();
  const int n = 40;
  const plan::ExchangeResult ex = plan::Exchange(im, c, W, n, o);
  ASSERT_EQ(static_cast<int>(ex.design.size()), n);
  ASSERT_FALSE(ex.history.empty());
  double prev = ex.start_criterion;
  for (double h : ex.history) {
    EXPECT_LE(h, prev + 1e-12 * std::abs(prev));
    prev = h;
  }
  EXPECT_LT(ex.criterion, ex.start_criterion);
  const double fresh = plan::DesignCriterion(im, c, W, ex.design, o.criterion);
  EXPECT_NEAR(fresh, ex.criterion, 1e-9 * std::abs(fresh));
  sim::Rng rng(o.seed + 5, 3);
  for (int t = 0; t < 30; ++t) {
    std::vector<int> d;
    while (static_cast<int>(d.size()) < n) {
      const int k = std::min(static_cast<int>(c.poses.size()) - 1, static_cast<int>(rng.Uniform() * c.poses.size()));
      if (std::count(d.begin(), d.end(), k) < r.max_visits) d.push_back(k);
    }
    EXPECT_GT(plan::DesignCriterion(im, c, W, d, o.criterion), ex.criterion) << "random design " << t;
  }
}

INSTANTIATE_TEST_SUITE_P(Criteria, ExchangeTest,
                         ::testing::Values(ExchangeCase{plan::Criterion::kI, plan::ExchangeMode::kFedorov},
                                           ExchangeCase{plan::Criterion::kI, plan::ExchangeMode::kCoordinate},
                                           ExchangeCase{plan::Criterion::kD, plan::ExchangeMode::kFedorov},
                                           ExchangeCase{plan::Criterion::kD, plan::ExchangeMode::kCoordinate}));

TEST(Plan, RefusesABudgetTooSmallForTheModel) {
  {
    const plan::PlanResult p = plan::MakePlan(Request(20.0));
    EXPECT_EQ(p.status, plan::PlanStatus::kBudgetTooSmall);
    EXPECT_NE(p.message.find("fits no program"), std::string::npos) << p.message;
  }
  const plan::PlanResult p = plan::MakePlan(Request(70.0));
  ASSERT_EQ(p.status, plan::PlanStatus::kBudgetTooSmall) << p.message;
  EXPECT_NE(p.message.find("undetermined"), std::string::npos) << p.message;
  // The smallest identifiable plan it names is above the budget and does identify the model.
  ASSERT_GT(p.min_poses, 0);
  EXPECT_GT(p.min_duration_s, 70.0);
  const plan::PlanResult big = plan::MakePlan(Request(p.min_duration_s + 1.0));
  EXPECT_EQ(big.status, plan::PlanStatus::kOk) << big.message;
  // Three directions cannot carry the paper's four node values at any budget.
  const plan::PlanResult three = plan::MakePlan(Request(3600.0, {{"candidates", {{"theta_deg", {-90, 0, 90}}}}}));
  EXPECT_EQ(three.status, plan::PlanStatus::kNotIdentifiable);
  EXPECT_NE(three.message.find("delta_"), std::string::npos) << three.message;
}

TEST(Plan, EveryDwellIsApproachedFromTheRuleSide) {
  // x from below (the default) and z from below: via points where needed.
  const plan::PlanRequest r = Request(900.0, {{"approach", {{"z", "below"}, {"overtravel_mm", 15}}}});
  const plan::PlanResult p = plan::MakePlan(r);
  ASSERT_EQ(p.status, plan::PlanStatus::kOk) << p.message;
  EXPECT_GT(p.route.via_points, 0);
  const sim::Timeline tl(p.program);
  int dir_x = -1, dir_z = 0, dwells = 0;
  for (const sim::Segment& g : tl.segments()) {
    const auto& x = g.axes[sim::kAxisX];
    const auto& z = g.axes[sim::kAxisZ];
    if (x.p1 != x.p0) dir_x = x.p1 > x.p0 ? 1 : -1;
    if (z.p1 != z.p0) dir_z = z.p1 > z.p0 ? 1 : -1;
    if (g.dwell_s <= 0.0 || g.relocating) continue;
    ++dwells;
    EXPECT_EQ(dir_x, 1) << "dwell at t = " << g.t0_s << " s reached with x moving inward";
    EXPECT_EQ(dir_z, 1) << "dwell at t = " << g.t0_s << " s reached with z moving down";
    // The simulator's own record of the x direction during the dwell.
    EXPECT_EQ(tl.At(g.t0_s + g.move_s + 0.5 * g.dwell_s).x_direction, 1);
  }
  EXPECT_EQ(dwells, static_cast<int>(p.route.poses.size()));
  for (const sim::Stop& st : p.program.program.poses) {
    EXPECT_GE(st.x_mm, 0.0);
    EXPECT_GE(st.z_mm, 0.0);
  }
}

TEST(Plan, RunTimeIsTheSimulatedProgramsAndFitsTheBudget) {
  const plan::PlanRequest r = Request(480.0);
  const plan::PlanResult p = plan::MakePlan(r);
  ASSERT_EQ(p.status, plan::PlanStatus::kOk) << p.message;
  EXPECT_LE(p.duration_s, r.budget_s);
  EXPECT_GT(p.duration_s, 0.9 * r.budget_s) << "the budget is used";
  const sim::SimOutput out = sim::Simulate(p.program, 3);
  EXPECT_NEAR(out.truth["samples"]["duration_s"].get<double>(), p.duration_s, 1e-9);
  EXPECT_NEAR(p.route.duration_s(), p.duration_s, 1e-6);
  // The pose list's start times end at the same run time.
  std::ostringstream csv;
  plan::WritePoseList(csv, p, r);
  std::istringstream in(csv.str());
  std::string line, last;
  int rows = 0;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#' && line.rfind("order,", 0) != 0) {
      last = line;
      ++rows;
    }
  EXPECT_EQ(rows, static_cast<int>(p.route.stops.size()));
  std::vector<std::string> cells;
  std::stringstream ls(last);
  for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
  ASSERT_EQ(cells.size(), 12u);
  const sim::Stop& st = p.route.stops.back();
  const sim::Stop& before = p.route.stops[p.route.stops.size() - 2];
  sim::AxisArray v, a;
  sim::ProgramLimits(p.program, &v, &a);
  const double move = sim::MoveDuration({before.z_mm, before.theta_deg, before.x_mm, before.T_mm},
                                        {st.z_mm, st.theta_deg, st.x_mm, st.T_mm}, v, a);
  EXPECT_NEAR(std::stod(cells[11]) + move + st.dwell_s, p.duration_s, 2e-3);
}

TEST(Plan, EveryHoldOutFoldOfTheFitCanTrainTheModel) {
  // Two load cases and the payload block: the fit's own folds (auto: sweeps
  // dealt into folds, each spanning the program) on the simulated program.
  const plan::PlanRequest r = Request(
      900.0, {{"model", {{{"kind", "paper"}}, {{"kind", "payload"}}}}, {"passes", {{{"payload_kg", 0}}, {{"payload_kg", 60}}}}});
  const plan::PlanResult p = plan::MakePlan(r);
  ASSERT_EQ(p.status, plan::PlanStatus::kOk) << p.message;
  const Simulated q = SimulateQuiet(p.program);
  fit::FoldKind kind;
  const std::vector<int> fold = fit::MakeFolds(q.problem, fit::HoldoutOptions{}, &kind);
  EXPECT_EQ(kind, fit::FoldKind::kSweep);
  const model::Model spec = plan::BuildModel(r);
  const int nf = *std::max_element(fold.begin(), fold.end()) + 1;
  EXPECT_GE(nf, 2);
  for (int f = 0; f < nf; ++f) {
    std::vector<char> train(fold.size());
    for (std::size_t g = 0; g < fold.size(); ++g) train[g] = fold[g] != f;
    const fit::ModelCheck check = fit::CheckIdentifiable(q.problem, spec, &train);
    EXPECT_FALSE(check.changed) << "fold " << f << ": " << (check.notes.empty() ? "" : check.notes.front());
  }
}

TEST(Plan, TargetAccuracyGivesTheShortestPlanReachingIt) {
  plan::PlanRequest r = Request(0.0);
  r.target_max_sigma_um = 3.0;
  const plan::PlanResult p = plan::MakePlan(r);
  ASSERT_EQ(p.status, plan::PlanStatus::kOk) << p.message;
  EXPECT_LE(p.prediction.max_sigma_mm, 3.0e-3);
  // 15 % less time does not reach it (the search brackets the budget to 3 %).
  const plan::PlanResult s = plan::MakePlan(Request(0.85 * p.duration_s));
  ASSERT_EQ(s.status, plan::PlanStatus::kOk) << s.message;
  EXPECT_GT(s.prediction.max_sigma_mm, 3.0e-3);
  // Unreachable within a cap: refused with the reason.
  r.budget_s = 200.0;
  r.target_max_sigma_um = 1.0;
  const plan::PlanResult u = plan::MakePlan(r);
  EXPECT_EQ(u.status, plan::PlanStatus::kBudgetTooSmall);
  EXPECT_NE(u.message.find("no plan within 200 s"), std::string::npos) << u.message;
}

TEST(Evaluate, CountsTheDwellsOfAGridProgram) {
  plan::PlanRequest r = Request(1.0);
  sim::Scenario s = r.scenario;  // default grid: 4 directions, 5 z, 5 x steps out and back, two stations
  const plan::PlanResult e = plan::EvaluateProgram(r, s);
  ASSERT_EQ(e.status, plan::PlanStatus::kOk) << e.message;
  // Per station: the lock-on dwell + 3 directions x 5 z x (5 out + 4 back) stops.
  EXPECT_EQ(e.route.poses.size(), 2u * (1u + 3u * 5u * 9u));
  EXPECT_NEAR(e.duration_s, sim::Timeline(s).duration_s(), 1e-12);
  EXPECT_TRUE(e.prediction.identifiable);
}

TEST(ScenarioPoses, EchoParsesBackAndErrorsNameTheKey) {
  const plan::PlanResult p = plan::MakePlan(Request(240.0));
  ASSERT_EQ(p.status, plan::PlanStatus::kOk) << p.message;
  const json echo = sim::ToJson(p.program);
  EXPECT_FALSE(echo["program"].contains("z_mm")) << "grid keys are not written with poses";
  const sim::Scenario back = sim::ParseScenario(echo, "<echo>");
  ASSERT_EQ(back.program.poses.size(), p.program.program.poses.size());
  for (std::size_t k = 0; k < back.program.poses.size(); ++k) {
    const sim::Stop &a = back.program.poses[k], &b = p.program.program.poses[k];
    EXPECT_EQ(a.z_mm, b.z_mm);
    EXPECT_EQ(a.x_mm, b.x_mm);
    EXPECT_EQ(a.theta_deg, b.theta_deg);
    EXPECT_EQ(a.dwell_s, b.dwell_s);
    EXPECT_EQ(a.station, b.station);
    EXPECT_EQ(a.measure, b.measure);
  }
  EXPECT_EQ(sim::Timeline(back).duration_s(), p.duration_s);
  auto error = [](const json& j) {
    try {
      sim::ParseScenario(j, "s.json");
    } catch (const io::InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(error({{"program", {{"z_mm", {0}}, {"poses", {{{"x_mm", 10}}}}}}}).find("/program/z_mm: not used with /program/poses"),
            std::string::npos);
  EXPECT_NE(error({{"program", {{"poses", {{{"x_mm", 10}, {"theta_deg", 180}}}}}}}).find("/program/poses/0/theta_deg"),
            std::string::npos)
      << "station 0 (front) does not see 180 deg";
  EXPECT_NE(error({{"program", {{"poses", {{{"x_mm", 1e4}}}}}}}).find("/program/poses/0/x_mm: outside"), std::string::npos);
  EXPECT_NE(error({{"program", {{"poses", {{{"station", 2}}}}}}}).find("/program/poses/0/station: no such station"),
            std::string::npos);
  // A via point (no dwell) may lie where no station looks.
  EXPECT_EQ(error({{"program", {{"poses", {{{"x_mm", 10}, {"theta_deg", 180}, {"dwell_s", 0}}}}}}}), "");
}

TEST(Request, ErrorsNameTheKeyLineAndColumn) {
  const std::string text = "{\n  \"budget_s\": 600,\n  \"candidates\": {\"z_levels\": 5, \"foo\": 1}\n}\n";
  const io::LocatedJson doc = io::ParseJsonLocated(text, "req.json");
  try {
    plan::ParsePlanRequest(doc.value(), "req.json", "", &doc);
    FAIL() << "accepted an unknown key";
  } catch (const io::InputError& e) {
    EXPECT_EQ(e.line(), 3);
    EXPECT_NE(std::string(e.what()).find("/candidates/foo: unknown key"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plan::ParsePlanRequest(json{{"criterion", "A"}}, "r", ""), io::InputError);
  EXPECT_THROW(plan::ParsePlanRequest(json{{"dwell_s", 1.0}}, "r", ""), io::InputError);  // no settled samples
  EXPECT_THROW(plan::ParsePlanRequest(json{{"candidates", {{"x_mm", {0, 1000}}}}}, "r", ""), io::InputError)
      << "x = 0 cannot be approached from below";
}

}  // namespace

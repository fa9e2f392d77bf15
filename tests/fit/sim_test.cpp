// Fit engine against simulated ground truth (libfit::sim), seeds and
// settings other than the bundled data.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "libfit/fit/fit.hpp"
#include "libfit/fit/holdout.hpp"
#include "libfit/fit/identify.hpp"
#include "libfit/model/paper.hpp"
#include "horizontal.hpp"
#include "sim_case.hpp"
#include "sweep.hpp"

namespace libfit::fit {
namespace {

using test::MakeCase;
using test::TestScenario;

// One simulation shared by the tests that only read it (keeps the default run short).
const test::SimCase& Shared() {
  static const test::SimCase c = [] {
    const std::uint64_t seed = libfit::test::Seed() + 11;
    return MakeCase(TestScenario(seed), seed);
  }();
  return c;
}

TEST(FitSim, PaperTruthRecovered) {
  const auto& c = Shared();
  const auto spec = PaperSpec(c.problem);
  FitOptions o;
  const FitResult r = Fit(c.problem, spec, o);
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  std::printf("groups %d iterations %d rms %.4f chi2/dof %.3f down %d time %.3f s\n", r.summary.groups,
              r.summary.iterations, r.rms_vertical_mm, r.summary.reduced_chi2, r.summary.downweighted_groups,
              r.summary.time_s);
  // Registration vs truth.
  for (std::size_t s = 0; s < c.problem.stations.size(); ++s) {
    const auto& st = c.scenario.stations[static_cast<std::size_t>(c.problem.stations[s].id)];
    const Eigen::Vector3d ct(st.position_mm[0], st.position_mm[1], st.position_mm[2]);
    const double dc = (r.poses[s].c_mm() - ct).norm();
    const double da = test::AngleDeg(r.poses[s].q.toRotationMatrix(), test::TruthRotation(st));
    std::printf("station %zu: |dc| %.4f mm, angle %.6f deg\n", s, dc, da);
    EXPECT_LT(dc, 0.05);
    EXPECT_LT(da, 0.001);
  }
  std::printf("r0 %.4f (%.4f) e %.4f (%.4f)\n", r.r0_mm, c.scenario.robot.r0_mm, r.e_mm, c.scenario.robot.e_mm);
  const model::Deltas d = model::PaperDeltas(r.model);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      const double t = c.scenario.robot.deltas_mm[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      const double se = r.CoefficientStdError(i * 4 + j);
      std::printf("delta_%d%d %.4f truth %.4f se %.4f\n", i + 1, j + 1, d[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)], t, se);
    }
}

// Truth of the compensable sag at (z, x, theta) with the scenario's other
// channels at their program values.
double TruthDz(const sim::TrueDeflection& truth, double z, double x, double th) {
  sim::RobotState st;
  st.z_mm = z;
  st.x_mm = x;
  st.theta_deg = th;
  return truth.Evaluate(st).compensable_mm();
}

struct GridCheck {
  double rms_mm = 0.0;
  int inside_2sigma = 0, points = 0;
};

// Fitted dz vs truth on a 9 x 9 grid of z, x at every measured theta direction.
GridCheck CompareOnGrid(const sim::Scenario& s, const FitResult& r) {
  const sim::TrueDeflection truth(s);
  GridCheck out;
  double ss = 0.0;
  for (double th : s.program.theta_deg)
    for (int iz = 0; iz < 9; ++iz)
      for (int ix = 0; ix < 9; ++ix) {
        const double z = s.robot.z_max_mm * iz / 8.0, x = s.robot.x_max_mm * ix / 8.0;
        const double in[3] = {z, x, th};
        const double d = r.Dz(in) - TruthDz(truth, z, x, th);
        ss += d * d;
        ++out.points;
        if (ix == 0) {  // x = 0: dz = 0 exactly for both, sigma 0
          ++out.inside_2sigma;
          continue;
        }
        if (std::abs(d) <= 2.0 * r.DzSigma(in)) ++out.inside_2sigma;
      }
  out.rms_mm = std::sqrt(ss / out.points);
  return out;
}

TEST(FitSim, DzMatchesTruthAtMeasuredDirections) {
  const auto& c = Shared();
  const FitResult r = Fit(c.problem, PaperSpec(c.problem), FitOptions{});
  ASSERT_TRUE(r.summary.usable) << r.summary.message;
  const GridCheck g = CompareOnGrid(c.scenario, r);
  std::printf("dz vs truth: rms %.5f mm over %d grid points, %.1f %% within 2 sigma\n", g.rms_mm, g.points,
              100.0 * g.inside_2sigma / g.points);
  EXPECT_LT(g.rms_mm, 0.02);
  // The paper baseline recovers delta_ij (truth is the paper model): each
  // within 4 standard errors and 0.02 mm.
  const model::Deltas d = model::PaperDeltas(r.model);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 4; ++j) {
      const double t = c.scenario.robot.deltas_mm[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      const double e = d[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] - t;
      const double se = r.CoefficientStdError(i * 4 + j);
      EXPECT_LT(std::abs(e), 0.02) << "delta_" << i + 1 << j + 1;
      EXPECT_LT(std::abs(e), 4.0 * se) << "delta_" << i + 1 << j + 1 << " se " << se;
    }
  EXPECT_NEAR(r.r0_mm, c.scenario.robot.r0_mm, 0.05);
  EXPECT_NEAR(r.e_mm, c.scenario.robot.e_mm, 0.05);
  // Observability: full rank, nothing named.
  EXPECT_EQ(r.observability.rank, static_cast<int>(r.parameter_names.size()));
  EXPECT_TRUE(r.observability.non_identifiable.empty());
  EXPECT_EQ(r.summary.covariance_algorithm, "SPARSE_QR");
}

// Calibration study: over N seeded simulations, the share of grid points
// where the truth lies within +-2 sigma of the prediction. N from
// --sweeps=N when given (the report's figure: --sweeps=50, 97.9 %), else 4:
// a simulation's grid points share its 12 deltas, and the first two seeds
// alone have every point within 2 sigma.
TEST(FitSim, UncertaintyIsCalibrated) {
  const int n = libfit::test::Sweeps() == 2000 ? 4 : libfit::test::Sweeps();
  int inside = 0, points = 0;
  double worst_rms = 0.0;
  for (int k = 0; k < n; ++k) {
    const std::uint64_t seed = libfit::test::Seed() + 1000 + static_cast<std::uint64_t>(k);
    auto c = MakeCase(TestScenario(seed), seed);
    const FitResult r = Fit(c.problem, PaperSpec(c.problem), FitOptions{});
    ASSERT_TRUE(r.summary.usable) << r.summary.message;
    const GridCheck g = CompareOnGrid(c.scenario, r);
    inside += g.inside_2sigma - 36;  // x = 0 points carry no information
    points += g.points - 36;
    worst_rms = std::max(worst_rms, g.rms_mm);
  }
  const double share = static_cast<double>(inside) / points;
  std::printf("calibration: %d simulations, %d grid points, %.1f %% within 2 sigma, worst dz rms %.4f mm\n", n, points,
              100.0 * share, worst_rms);
  // With few simulations the share scatters: the test bound is loose, the
  // report quotes the 50-simulation figure.
  EXPECT_GT(share, n >= 50 ? 0.90 : 0.75);
  EXPECT_LT(share, 0.995);
}

TEST(FitSim, HoldoutAndRefusals) {
  const auto& c = Shared();
  const auto spec = PaperSpec(c.problem);
  const FitResult r = Fit(c.problem, spec, FitOptions{});
  ASSERT_TRUE(r.summary.usable);
  HoldoutOptions ho;
  const HoldoutResult h = CrossValidate(c.problem, spec, FitOptions{}, r, ho);
  std::printf("hold-out by %s: %d folds, rms %.4f max %.4f (fit rms %.4f)\n", ToString(h.kind), h.folds, h.rms_mm,
              h.max_abs_mm, r.rms_vertical_mm);
  EXPECT_EQ(h.kind, FoldKind::kSweep);  // auto: sweeps dealt into folds
  EXPECT_GE(h.folds, 2);
  EXPECT_EQ(h.failed_folds, 0);
  EXPECT_GT(h.rms_mm, 0.9 * r.rms_vertical_mm);  // never better than the fit itself by much
  EXPECT_LT(h.rms_mm, 3.0 * r.rms_vertical_mm);
  // Station folds: each station sees 3 of the 4 theta directions, so the
  // paper model is not identifiable from one station: both folds say so.
  ho.kind = FoldKind::kStation;
  const HoldoutResult hs = CrossValidate(c.problem, spec, FitOptions{}, r, ho);
  EXPECT_EQ(hs.folds, 2);
  EXPECT_EQ(hs.unidentifiable_folds, 2);
  EXPECT_EQ(hs.groups, 0);
  EXPECT_FALSE(hs.notes.empty());

  // A theta basis with more functions than measured directions is reduced.
  model::Model m({"z_mm", "x_mm", "theta_deg"});
  model::Block b;
  b.name = "x2 fourier3";
  b.factors = {{model::kSlotX, model::Basis::Power({2}, c.problem.x_max_mm)},
               {model::kSlotTheta, model::Basis::Fourier(3)}};
  m.AddBlock(b);
  model::Block k;
  k.name = "constant in x";
  k.factors = {{model::kSlotZ, model::Basis::Power({0, 1}, c.problem.z_max_mm)}};
  m.AddBlock(k);
  const ModelCheck mc = CheckIdentifiable(c.problem, m);
  ASSERT_EQ(mc.model.blocks().size(), 1u);
  EXPECT_EQ(mc.model.blocks()[0].factors[1].basis.size(), 3);  // 4 directions -> 1 harmonic
  ASSERT_EQ(mc.refused.size(), 1u);
  EXPECT_EQ(mc.refused[0], "constant in x");
  for (const auto& n : mc.notes) std::printf("note: %s\n", n.c_str());
  // The paper sextic needs 4 directions: with one held out it is refused.
  std::vector<char> mask(static_cast<std::size_t>(c.problem.num_groups()), 1);
  for (int g = 0; g < c.problem.num_groups(); ++g)
    if (std::abs(model::WrapDeg(c.problem.groups[static_cast<std::size_t>(g)].theta_deg) - 90.0) < 1.0) mask[static_cast<std::size_t>(g)] = 0;
  const ModelCheck pc = CheckIdentifiable(c.problem, spec, &mask);
  EXPECT_EQ(pc.refused.size(), 1u);
  // Forcing it anyway: the observability report names the null directions.
  FitOptions fo;
  const FitResult rd = Fit(c.problem, spec, fo, nullptr, &mask);
  EXPECT_LT(rd.observability.rank, static_cast<int>(rd.parameter_names.size()));
  EXPECT_FALSE(rd.observability.non_identifiable.empty());
  for (const auto& n : rd.observability.non_identifiable) std::printf("  %s\n", n.c_str());
}

// Links (model::Block::links) survive the check with their blocks renumbered;
// a block linked to a refused one is refused, and so is a linked block whose
// basis would have to be reduced (its links index the full basis).
TEST(FitSim, IdentifiabilityKeepsAndRenumbersLinks) {
  const std::uint64_t seed = libfit::test::Seed() + 41;
  auto c = MakeCase(TestScenario(seed), seed);
  const double xm = c.problem.x_max_mm, zm = c.problem.z_max_mm;
  model::Model m = PaperSpec(c.problem);
  m.AddBlock({"constant in x", {{model::kSlotZ, model::Basis::Power({0, 1}, zm)}}, true, 0, 0});  // 1: refused (gauge)
  model::Block tilt{"tilt",
                    {{model::kSlotZ, model::Basis::Power({1}, zm)}, {model::kSlotX, model::Basis::Power({0, 1}, xm)},
                     {model::kSlotTheta, model::Basis::Fourier(1)}},
                    true, 0, 0};
  tilt.links = {{1, -1, 4, 0.2}, {1, -1, 5, 0.01}, {2, -1, 5, 0.2}, {2, -1, 4, -0.01}, {3, -1, 4, 0.0}};
  m.AddBlock(tilt);  // 2
  model::Block lat{"tilt[x]", {{model::kSlotZ, model::Basis::Power({1}, zm)}, {model::kSlotTheta, model::Basis::Fourier(1)}},
                   false, 0, 0};
  lat.axis = model::kAxisX;
  lat.links = {{1, 2, 4, 0.65}};
  m.AddBlock(lat);  // 3
  model::Block orphan{"orphan", {{model::kSlotX, model::Basis::Power({1, 3}, xm)}}, true, 0, 0};
  orphan.links = {{0, 1, 1, 1.0}};  // to the refused block
  m.AddBlock(orphan);
  model::Block wide{"wide", {{model::kSlotX, model::Basis::Power({3}, xm)}, {model::kSlotTheta, model::Basis::Fourier(3)}}, true, 0, 0};
  wide.links = {{1, -1, 2, 0.5}};  // Fourier(3) has more functions than the 4 directions
  m.AddBlock(wide);
  const ModelCheck mc = CheckIdentifiable(c.problem, m);
  for (const auto& n : mc.notes) std::printf("note: %s\n", n.c_str());
  ASSERT_EQ(mc.model.blocks().size(), 3u);
  EXPECT_EQ(mc.model.blocks()[1].name, "tilt");
  EXPECT_EQ(mc.model.blocks()[1].links.size(), 5u);
  EXPECT_EQ(mc.model.blocks()[1].links[0].block, -1);
  EXPECT_EQ(mc.model.blocks()[2].name, "tilt[x]");
  ASSERT_EQ(mc.model.blocks()[2].links.size(), 1u);
  EXPECT_EQ(mc.model.blocks()[2].links[0].block, 1);  // was 2
  EXPECT_EQ(mc.refused, (std::vector<std::string>{"constant in x", "orphan", "wide"}));
}

// Stations that both see every direction: leave-one-station-out works, the
// held-out station's registration fitted with the model fixed.
TEST(FitSim, StationFoldsRegisterTheHeldOutStation) {
  const std::uint64_t seed = libfit::test::Seed() + 37;
  sim::Scenario s = TestScenario(seed);
  for (auto& st : s.stations) st.sector_half_width_deg = 180.0;
  auto c = MakeCase(s, seed);
  const auto spec = PaperSpec(c.problem);
  const FitResult r = Fit(c.problem, spec, FitOptions{});
  ASSERT_TRUE(r.summary.usable);
  HoldoutOptions ho;
  ho.kind = FoldKind::kStation;
  const HoldoutResult h = CrossValidate(c.problem, spec, FitOptions{}, r, ho);
  std::printf("station hold-out: rms %.4f max %.4f (fit %.4f)\n", h.rms_mm, h.max_abs_mm, r.rms_vertical_mm);
  EXPECT_EQ(h.folds, 2);
  EXPECT_EQ(h.unidentifiable_folds, 0);
  EXPECT_EQ(h.groups, c.problem.num_groups());
  EXPECT_LT(h.rms_mm, 3.0 * r.rms_vertical_mm);
}

TEST(FitSim, TwoSessionsOwnStations) {
  const std::uint64_t s1 = libfit::test::Seed() + 41, s2 = s1 + 1;
  const sim::Scenario sc = TestScenario(s1);
  sim::Scenario sc2 = sc;
  sc2.stations[0].position_mm[1] += 700.0;  // the tracker was set up elsewhere the second day
  sc2.stations[1].yaw_deg += 3.0;
  auto a = sim::Simulate(sc, s1), b = sim::Simulate(sc2, s2);
  a.log.path = "day1.csv";
  b.log.path = "day2.csv";
  std::vector<io::Log> logs = {a.log, b.log};
  std::vector<std::vector<io::SampleClass>> cls;
  for (auto& l : logs) cls.push_back(prep::ClassifySamples(l, prep::ClassifyOptions{}));
  const FitProblem p = MakeFitProblem(logs, cls, GroupingOptions{}, sc.robot.x_max_mm, sc.robot.z_max_mm);
  ASSERT_EQ(p.stations.size(), 4u);
  const FitResult r = Fit(p, PaperSpec(p), FitOptions{});
  ASSERT_TRUE(r.summary.usable);
  for (std::size_t s = 0; s < 4; ++s) {
    const auto& st = (s < 2 ? sc : sc2).stations[static_cast<std::size_t>(p.stations[s].id)];
    const Eigen::Vector3d ct(st.position_mm[0], st.position_mm[1], st.position_mm[2]);
    EXPECT_LT((r.poses[s].c_mm() - ct).norm(), 0.05) << p.stations[s].label;
    EXPECT_LT(test::AngleDeg(r.poses[s].q.toRotationMatrix(), test::TruthRotation(st)), 0.001);
  }
  EXPECT_LT(CompareOnGrid(sc, r).rms_mm, 0.02);
}

}  // namespace
}  // namespace libfit::fit

namespace libfit::fit {
namespace {

// Horizontal displacement of the fitted model's blocks on `axis` at group g,
// each evaluated as the same block would be as a sag.
double FittedHorizontal(const FitProblem& p, const FitResult& f, int g, int axis) {
  const std::vector<int> chmap = ModelChannelMap(p, f.model);
  std::vector<double> in(chmap.size());
  for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
  double h = 0.0;
  for (const auto& b : f.model.blocks())
    if (b.axis == axis) h += libfit::test::HorizontalAsSag(f.model, b, in.data());
  return h;
}

// A lateral displacement of the reflector that grows with z (a tilt about a
// pivot below the carriage moves it sideways by tilt x height), injected into
// the tracker readings: unmodelled, it bends the stations' registration and
// the sag fitted under it; with horizontal blocks of its shape the fit
// recovers it and the sag of the log without it.
TEST(FitSim, HorizontalBlocksRecoverALateralDisplacement) {
  const auto& c = Shared();
  FitOptions o;
  o.loss = LossKind::kNone;
  const model::Model paper = PaperSpec(c.problem);
  const FitResult clean = Fit(c.problem, paper, o);
  ASSERT_TRUE(clean.summary.usable);
  const double zm = c.problem.z_max_mm;
  auto truth = [&](const DwellGroup& g, int axis) {  // mm, robot frame
    const double th = g.theta_deg * M_PI / 180.0, s = g.z_mm / zm;
    return axis == model::kAxisX ? s * (0.25 + 0.4 * std::cos(th)) : -0.3 * s * std::sin(th);
  };
  FitProblem lateral = c.problem;
  for (auto& g : lateral.groups) {
    if (!clean.poses[static_cast<std::size_t>(g.station)].observed) continue;
    const Eigen::Vector3d h(truth(g, model::kAxisX), truth(g, model::kAxisY), 0.0);
    g.mean_mm += clean.poses[static_cast<std::size_t>(g.station)].q * h;  // R_s h: the registration is the clean fit's to ~urad
  }
  model::Model spec = paper;
  for (int axis : {model::kAxisX, model::kAxisY}) {
    model::Block h{axis == model::kAxisX ? "hx" : "hy",
                   {{model::kSlotZ, model::Basis::Power({1}, zm)}, {model::kSlotTheta, model::Basis::Fourier(1)}}, false, 0, 0};
    h.axis = axis;
    spec.AddBlock(h);
  }
  const FitResult without = Fit(lateral, paper, o), with = Fit(lateral, spec, o);
  ASSERT_TRUE(without.summary.usable);
  ASSERT_TRUE(with.summary.usable);
  double worst_h = 0.0, worst_sag_with = 0.0, worst_sag_without = 0.0;
  for (int g = 0; g < lateral.num_groups(); ++g) {
    const auto& r = with.residuals[static_cast<std::size_t>(g)];
    if (!r.active) continue;
    const DwellGroup& gr = lateral.groups[static_cast<std::size_t>(g)];
    for (int axis : {model::kAxisX, model::kAxisY})
      worst_h = std::max(worst_h, std::abs(FittedHorizontal(lateral, with, g, axis) - truth(gr, axis)));
    const double s0 = clean.residuals[static_cast<std::size_t>(g)].sag_mm;
    worst_sag_with = std::max(worst_sag_with, std::abs(r.sag_mm - s0));
    worst_sag_without = std::max(worst_sag_without, std::abs(without.residuals[static_cast<std::size_t>(g)].sag_mm - s0));
  }
  std::printf("lateral recovered to %.2g mm; sag vs the clean log's: with the blocks %.2g mm, without %.2g mm\n", worst_h,
              worst_sag_with, worst_sag_without);
  // The injected displacement is up to 0.65 mm; the tracker noise a few um.
  EXPECT_LT(worst_h, 0.01);
  EXPECT_LT(worst_sag_with, 0.005);
  EXPECT_GT(worst_sag_without, 10.0 * worst_sag_with);  // the case the blocks are for
}

}  // namespace
}  // namespace libfit::fit

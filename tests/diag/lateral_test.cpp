// The lateral part of an axis' tilt (Candidate::lateral): the candidates of
// the rail T offer it beside the vertical-only lever, as horizontal blocks
// (model::Block::axis X and Y) of the right shape that are never compensable,
// and the compensation file's model (runtime::PruneModel) leaves them out
// without changing dz. The fit's use of such blocks is tested against
// central differences and an injected displacement in tests/fit; the whole
// loop on blind rail_roll in Validation.QuickLoopMeetsTargets.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

#include "diag_case.hpp"
#include "libfit/diag/candidates.hpp"
#include "libfit/fit/ties.hpp"
#include "libfit/runtime/comp_file.hpp"
#include "sweep.hpp"

namespace libfit::diag {
namespace {

// A log along the rail: seven T positions, four x steps.
fit::FitProblem RailProblem(std::uint64_t seed) {
  sim::Scenario s = test::BaseScenario(seed);
  s.program.T_mm = {0.0, 950.0, 1900.0, 2850.0, 3800.0, 4750.0, 5700.0};
  s.program.x_steps = 4;
  return test::MakeProblem(s, seed);
}

TEST(Lateral, RailTiltCandidatesCarryTheirSidewaysMove) {
  const std::uint64_t seed = libfit::test::Seed() + 601;
  const fit::FitProblem p = RailProblem(seed);
  const std::vector<Candidate> cands = BuildCandidates(p, CandidateOptions{});
  int with_lateral = 0;
  for (const Candidate& c : cands) {
    const bool lever3d = c.name.size() > 8 && c.name.compare(c.name.size() - 8, 8, "*lever3d") == 0;
    EXPECT_EQ(lever3d, !c.lateral.empty()) << c.name;
    if (!lever3d) continue;
    ++with_lateral;
    EXPECT_EQ(c.channels.front(), "T_mm");
    // The vertical part is the lever candidate of the same function.
    const std::string lever = c.name.substr(0, c.name.size() - 2);
    bool found = false;
    for (const Candidate& d : cands) found = found || (d.name == lever && d.factors.size() == c.factors.size());
    EXPECT_TRUE(found) << lever;
    ASSERT_EQ(c.lateral.size(), 2u);
    EXPECT_EQ(c.lateral[0].axis, model::kAxisX);
    EXPECT_EQ(c.lateral[1].axis, model::kAxisY);
    for (const auto& l : c.lateral) {
      // The candidate's function of T (its factors before the lever's x and
      // theta), times the reflector's height (1, z/zm).
      ASSERT_EQ(l.factors.size(), c.factors.size() - 1);
      for (std::size_t k = 0; k + 1 < l.factors.size(); ++k) {
        EXPECT_EQ(l.factors[k].first, "T_mm");
        EXPECT_EQ(l.factors[k].second.size(), c.factors[k].second.size());
      }
      EXPECT_EQ(l.factors.back().first, "z_mm");
      EXPECT_EQ(l.factors.back().second.size(), 2);
    }

    model::Model base = fit::PaperSpec(p);
    const model::Model m = WithCandidate(base, c);
    ASSERT_EQ(m.blocks().size(), base.blocks().size() + 3);
    const auto& v = m.blocks()[base.blocks().size()];
    EXPECT_EQ(v.axis, model::kAxisSag);
    EXPECT_TRUE(v.compensable);
    for (int a = 0; a < 2; ++a) {
      const auto& h = m.blocks()[base.blocks().size() + 1 + static_cast<std::size_t>(a)];
      EXPECT_EQ(h.axis, a == 0 ? model::kAxisX : model::kAxisY);
      EXPECT_FALSE(h.compensable);
      EXPECT_EQ(h.name, LateralBlockName(c, c.lateral[static_cast<std::size_t>(a)]));
      EXPECT_EQ(h.name, c.name + (a == 0 ? "[x]" : "[y]"));
    }
    // Random coefficients: the exported model has no horizontal block and the same dz.
    model::Model mc = m;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> N(0.0, 1e-3);
    for (double& x : mc.coefficients()) x = N(rng);
    const model::Model exported = runtime::PruneModel(mc);
    EXPECT_FALSE(exported.HasHorizontal());
    EXPECT_EQ(exported.blocks().size(), base.blocks().size() + 1);
    const std::vector<int> chmap = fit::ModelChannelMap(p, mc), emap = fit::ModelChannelMap(p, exported);
    for (int g = 0; g < p.num_groups(); g += 5) {
      std::vector<double> in(chmap.size()), ein(emap.size());
      for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
      for (std::size_t k = 0; k < emap.size(); ++k) ein[k] = p.channel(g, emap[k]);
      // Evaluate, not EvaluateCompensable: the horizontal blocks are not in dz at all.
      EXPECT_NEAR(exported.Evaluate(ein.data()), mc.Evaluate(in.data()), 1e-12);
    }
  }
  EXPECT_GE(with_lateral, 3);  // f1..f6 of seven T levels
}

// The rigid tilt (f(T)*tilt): with its links applied, its sag and its
// lateral blocks are the rigid-body move of a rotation (ea(T) about X, eb(T)
// about Y) through a pivot on the theta axis at height zp, computed here from
// the contract's kinematics (section 2), plus the free s(T).
TEST(Lateral, RigidTiltIsARotationAboutTheCarriage) {
  const std::uint64_t seed = libfit::test::Seed() + 602;
  const fit::FitProblem p = RailProblem(seed);
  for (const Candidate& c : BuildCandidates(p, CandidateOptions{}))  // no offsets given: no lever arms
    EXPECT_EQ(c.name.find("*tilt"), std::string::npos) << c.name;
  CandidateOptions o;
  o.r0_mm = 851.5;
  o.e_mm = -37.0;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> N(0.0, 1.0);
  int tested = 0;
  for (const Candidate& c : BuildCandidates(p, o)) {
    if (c.name.size() < 5 || c.name.compare(c.name.size() - 5, 5, "*tilt") != 0) continue;
    ++tested;
    // The functions of T: the tensor product of the candidate's T factors (T/s times a Chebyshev basis).
    std::vector<const model::Basis*> fb;
    for (const auto& [var, basis] : c.factors)
      if (var == "T_mm") fb.push_back(&basis);
    int n = 1;
    for (const model::Basis* b : fb) n *= b->size();
    auto functions_of_T = [&](double T, std::vector<double>* out) {
      out->assign(1, 1.0);
      for (const model::Basis* b : fb) {
        std::vector<double> v(static_cast<std::size_t>(b->size())), next;
        b->Evaluate(T, v.data(), nullptr);
        for (double o : *out)
          for (double w : v) next.push_back(o * w);  // last factor fastest
        *out = next;
      }
    };
    const model::Model base = fit::PaperSpec(p);
    model::Model m = WithCandidate(base, c);
    ASSERT_EQ(m.blocks().size(), base.blocks().size() + 3);
    const auto& v = m.blocks()[base.blocks().size()];
    const auto& hx = m.blocks()[base.blocks().size() + 1];
    const auto& hy = m.blocks()[base.blocks().size() + 2];
    std::vector<double> ea(static_cast<std::size_t>(n)), eb(ea), sk(ea);
    for (int k = 0; k < n; ++k) {
      ea[static_cast<std::size_t>(k)] = 1e-4 * N(rng);
      eb[static_cast<std::size_t>(k)] = 1e-4 * N(rng);
      sk[static_cast<std::size_t>(k)] = 0.05 * N(rng);
    }
    const double zp = -600.0 + 100.0 * N(rng);
    {
      std::vector<double>& cf = m.coefficients();
      for (double& x : cf) x = N(rng);  // linked coefficients are overwritten below
      for (std::size_t a = 0; a < static_cast<std::size_t>(v.offset); ++a) cf[a] = 0.0;  // the paper block
      for (int k = 0; k < n; ++k) {
        const std::size_t K = static_cast<std::size_t>(k);
        cf[static_cast<std::size_t>(v.offset + 6 * k)] = sk[K];
        cf[static_cast<std::size_t>(v.offset + 6 * k + 4)] = eb[K] * p.x_max_mm;
        cf[static_cast<std::size_t>(v.offset + 6 * k + 5)] = -ea[K] * p.x_max_mm;
        cf[static_cast<std::size_t>(hx.offset + 2 * k)] = -eb[K] * zp;
        cf[static_cast<std::size_t>(hy.offset + 2 * k)] = ea[K] * zp;
      }
      const fit::CoefficientTies t(m);
      t.Apply(t.Scales(cf.data()), cf.data());
    }
    const std::vector<int> chmap = fit::ModelChannelMap(p, m);
    const int iT = p.FindChannel("T_mm");
    std::vector<double> in(chmap.size()), row(static_cast<std::size_t>(m.num_coefficients())), f(static_cast<std::size_t>(n));
    for (int g = 0; g < p.num_groups(); g += 3) {
      for (std::size_t k = 0; k < chmap.size(); ++k) in[k] = p.channel(g, chmap[k]);
      const double T = p.channel(g, iT), z = in[model::kSlotZ], x = in[model::kSlotX];
      const double th = in[model::kSlotTheta] * M_PI / 180.0;
      functions_of_T(T, &f);
      double a = 0.0, b = 0.0, st = 0.0;
      for (int k = 0; k < n; ++k) {
        const std::size_t K = static_cast<std::size_t>(k);
        a += ea[K] * f[K];
        b += eb[K] * f[K];
        st += sk[K] * f[K];
      }
      // P - pivot (contract section 2; the pivot at (T, 0, zp)); d = omega x r.
      const double rx = (o.r0_mm + x) * std::cos(th) - o.e_mm * std::sin(th);
      const double ry = (o.r0_mm + x) * std::sin(th) + o.e_mm * std::cos(th);
      const double rz = z - zp;
      const double dX = b * rz, dY = -a * rz, dZ = a * ry - b * rx;
      EXPECT_NEAR(m.Evaluate(in.data()), st - dZ, 1e-9) << c.name << " group " << g;  // sag: positive down
      for (int ax : {model::kAxisX, model::kAxisY}) {
        m.DesignRow(in.data(), row.data(), nullptr, ax);
        double h = 0.0;
        for (std::size_t k = 0; k < row.size(); ++k) h += row[k] * m.coefficients()[k];
        EXPECT_NEAR(h, ax == model::kAxisX ? dX : dY, 1e-9) << c.name << " group " << g;
      }
    }
  }
  EXPECT_GE(tested, 3);
}

}  // namespace
}  // namespace libfit::diag

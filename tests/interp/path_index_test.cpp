// PathIndex against the brute-force PathDistance (the definition): on random
// LP/CP geometry with duplicates, reversed copies, z-only lines, masks and
// hints, both give the same distance, bit for bit, and the same sign.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "libfit/interp/interpolator.hpp"
#include "libfit/interp/path_error.hpp"
#include "programs.hpp"
#include "sweep.hpp"

namespace li = libfit::interp;

namespace {

std::vector<li::SegmentGeometry> RandomGeometry(std::mt19937_64& rng, int n) {
  std::uniform_real_distribution<double> u(-1500.0, 1500.0), r(5.0, 600.0), a(0.0, 2.0 * std::numbers::pi);
  std::vector<li::SegmentGeometry> geo;
  std::string why;
  while (static_cast<int>(geo.size()) < n) {
    const int kind = static_cast<int>(rng() % 10);
    li::SegmentGeometry g;
    if (kind < 2 && !geo.empty()) {  // an exact repeat of an earlier segment (a repeated cycle)
      g = geo[rng() % geo.size()];
    } else if (kind == 2 && !geo.empty() && geo.back().type == li::SegmentType::kLp) {  // back again
      if (!li::BuildLine(geo.back().p1, geo.back().p0, &g, &why)) continue;
    } else if (kind == 3) {  // a z-only move: a point in the plane
      const li::Pose p{u(rng), u(rng), 0.0, 0.0};
      li::Pose q = p;
      q.z_mm = 30.0;
      if (!li::BuildLine(p, q, &g, &why)) continue;
    } else if (kind == 4) {  // PTP: no geometry, skipped by both
      g.type = li::SegmentType::kPtp;
    } else if (kind < 7) {
      const li::Pose p{u(rng), u(rng), 0.0, 0.0}, q{u(rng), u(rng), 0.0, 0.0};
      if (!li::BuildLine(p, q, &g, &why)) continue;
    } else {
      const double cx = u(rng), cy = u(rng), rad = r(rng), a0 = a(rng), sweep = (rng() % 2 ? 1.0 : -1.0) * (0.2 + 2.5 * (a(rng) / 6.3));
      const li::Pose p{cx + rad * std::cos(a0), cy + rad * std::sin(a0), 0.0, 0.0};
      const li::Pose q{cx + rad * std::cos(a0 + sweep), cy + rad * std::sin(a0 + sweep), 0.0, 0.0};
      if (!li::BuildArc(p, cx + rad * std::cos(a0 + sweep / 2), cy + rad * std::sin(a0 + sweep / 2), q, &g, &why))
        continue;
    }
    geo.push_back(g);
  }
  return geo;
}

TEST(PathIndex, EqualsBruteForceOnRandomGeometry) {
  for (int sweep = 0; sweep < libfit::test::Sweeps(); ++sweep) {
    const std::uint64_t seed = libfit::test::Seed() + static_cast<std::uint64_t>(sweep);
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937_64 rng(seed);
    const int n = 1 + static_cast<int>(rng() % 300);
    const auto geo = RandomGeometry(rng, n);
    std::vector<bool> mask(geo.size());
    for (std::size_t i = 0; i < mask.size(); ++i) mask[i] = rng() % 3 != 0;
    const li::PathIndex all(geo), some(geo, &mask);
    std::uniform_real_distribution<double> u(-2000.0, 2000.0);
    for (int q = 0; q < 400; ++q) {
      double x = u(rng), y = u(rng);
      if (q % 4 == 0 && !geo.empty()) {  // on or very near a segment: ties and zero distances
        const auto& g = geo[rng() % geo.size()];
        if (g.type != li::SegmentType::kPtp) {
          const li::Pose p = g.At(g.length * (q % 8 == 0 ? 0.5 : 0.0));
          x = p.x_mm + (q % 3) * 1e-7;
          y = p.y_mm;
        }
      }
      const int ha = static_cast<int>(rng() % (geo.size() + 1)) - 1, hb = static_cast<int>(rng() % (geo.size() + 1)) - 1;
      double s_ref = 7.0, s_idx = 7.0;
      const double d_ref = li::PathDistance(geo, x, y, &s_ref);
      const double d_idx = all.Distance(x, y, &s_idx, ha, hb);
      ASSERT_EQ(d_idx, d_ref) << "at " << x << ", " << y;
      ASSERT_EQ(s_idx, s_ref) << "at " << x << ", " << y;
      const double m_ref = li::PathDistance(geo, x, y, &s_ref, &mask);
      const double m_idx = some.Distance(x, y, &s_idx, ha, hb);
      ASSERT_EQ(m_idx, m_ref);
      ASSERT_EQ(s_idx, s_ref);
    }
  }
}

TEST(PathIndex, NoLpCpSegmentIsMinusOne) {
  std::vector<li::SegmentGeometry> geo(3);
  for (auto& g : geo) g.type = li::SegmentType::kPtp;
  double s = 5.0;
  EXPECT_EQ(li::PathIndex(geo).Distance(1.0, 2.0, &s), -1.0);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(li::PathIndex({}).Distance(1.0, 2.0), -1.0);
}

// The paper path run through the interpolator: every sample's error agrees.
TEST(PathIndex, PaperPathSamplesAgree) {
  li::Interpolator ip;
  li::PlanError err;
  ASSERT_TRUE(ip.Load(li::testing::PaperProgram(), li::Method::kDual, &err)) << err.Format();
  const auto geo = ip.geometry();
  const li::PathIndex index(geo);
  li::JointSetpoint sp;
  long n = 0;
  for (;;) {
    const li::Status st = ip.Tick(&sp);
    double a = 0, b = 0;
    ASSERT_EQ(index.Distance(sp.tcp.x_mm, sp.tcp.y_mm, &a, sp.segment, sp.segment_prev),
              li::PathDistance(geo, sp.tcp.x_mm, sp.tcp.y_mm, &b));
    ASSERT_EQ(a, b);
    ++n;
    if (st != li::Status::kWorking) break;
  }
  EXPECT_GT(n, 1000);
}

}  // namespace

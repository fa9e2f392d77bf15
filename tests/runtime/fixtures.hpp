// Test fixtures: a paper-model compensation and a general one with extra
// channels (payload_kg, arm_id), strokes and envelope of a 7th-generation
// glass-handling robot (paper Section 4: z up to 2200 mm, sag ~ 20 mm).
#pragma once

#include <cmath>
#include <random>
#include <string>

#include "libfit/model/basis.hpp"
#include "libfit/model/model.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/runtime/comp_file.hpp"

namespace libfit::runtime::testing {

inline constexpr double kXMax = 1500.0, kZMax = 2200.0;

inline model::Deltas PaperDeltasExample() {
  return {{{4.1, 6.3, 5.2, 7.4}, {3.6, 5.9, 4.8, 6.6}, {3.2, 5.1, 4.4, 6.0}}};
}

inline void FillCommon(CompFile* f) {
  f->x_max_mm = kXMax;
  f->z_max_mm = kZMax;
  f->provenance.robot_id = "LTR-AD7FL1 #3";
  f->provenance.created_utc = "2026-12-13T09:00:00Z";
  f->provenance.toolkit_version = "deflect 0.1.0";
  f->provenance.inputs.push_back({"logs/run1.csv", std::string(64, 'a'), 1234});
  f->provenance.metadata["date"] = "2026-12-01";
  f->provenance.metadata["operator"] = "K. \"Kim\"\tline 7";
  f->provenance.fit_summary.Set("rms_mm", 0.0421);
  f->provenance.fit_summary.Set("terms", 12);
}

inline CompFile PaperComp() {
  CompFile f;
  f.model = model::PaperModel(kXMax, kZMax, PaperDeltasExample());
  FillCommon(&f);
  f.envelope = {{"z_mm", 0.0, kZMax}, {"x_mm", 0.0, kXMax}, {"theta_deg", -180.0, 180.0}, {"T_mm", 0.0, 5000.0}};
  return f;
}

// Paper block + x^3 bending (x) Chebyshev z (x) Fourier theta + payload term
// + per-arm offset + a nuisance block that must not be exported.
// payload_name renames the payload channel (e.g. a lagged "payload_kg:lag600s").
inline CompFile GeneralComp(std::uint64_t seed = 7, const std::string& payload_name = "payload_kg") {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  CompFile f;
  f.model = model::PaperModel(kXMax, kZMax, PaperDeltasExample());
  model::Model& m = f.model;
  const int payload = m.AddVariable(payload_name);
  const int nuisance = m.AddVariable("station");
  const int arm = m.AddVariable("arm_id");
  auto add = [&](model::Block b, double scale) {
    const int i = m.AddBlock(std::move(b));
    const auto& blk = m.blocks()[static_cast<std::size_t>(i)];
    for (int k = 0; k < blk.size; ++k) m.coefficients()[static_cast<std::size_t>(blk.offset + k)] = scale * u(rng);
  };
  model::Block bend;
  bend.name = "x^3 bending";
  bend.factors.push_back({model::kSlotX, model::Basis::Power({3}, kXMax)});
  bend.factors.push_back({model::kSlotZ, model::Basis::Chebyshev(3, 0.0, kZMax)});
  bend.factors.push_back({model::kSlotTheta, model::Basis::Fourier(2)});
  add(bend, 0.8);
  model::Block load;
  load.name = "payload";
  load.factors.push_back({model::kSlotX, model::Basis::Power({1, 2}, kXMax)});
  load.factors.push_back({payload, model::Basis::Power({1}, 100.0)});
  add(load, 2.0);
  model::Block arms;
  arms.name = "arm offset";
  arms.factors.push_back({arm, model::Basis::Indicator({1.0, 2.0})});
  arms.factors.push_back({model::kSlotX, model::Basis::CubicSpline({0.0, 500.0, 1000.0, 1500.0})});
  add(arms, 0.5);
  model::Block nz;
  nz.name = "tracker station offset";
  nz.compensable = false;
  nz.factors.push_back({nuisance, model::Basis::Indicator({0.0, 1.0})});
  add(nz, 3.0);
  FillCommon(&f);
  f.envelope = {{"z_mm", 50.0, 2150.0},  {"x_mm", 0.0, 1500.0}, {"theta_deg", -100.0, 190.0},
                {payload_name, 0.0, 150.0}, {"arm_id", 1.0, 2.0}, {"station", 0.0, 1.0},
                {"T_mm", 0.0, 5000.0}};
  return f;
}

// GeneralComp with its payload term on a lagged temperature, temp_C:lag600s,
// and a second lag of the same sensor, temp_C:lag1200s, in its own term
// (x^2 bending growing with the slow temperature). Channels after pruning:
// temp_C:lag600s, arm_id, temp_C:lag1200s.
inline CompFile TempLagComp() {
  CompFile f = GeneralComp(11, "temp_C:lag600s");
  model::Model& m = f.model;
  const int slow = m.AddVariable("temp_C:lag1200s");
  model::Block b;
  b.name = "slow thermal bending";
  b.factors.push_back({model::kSlotX, model::Basis::Power({2}, kXMax)});
  b.factors.push_back({slow, model::Basis::Power({1}, 10.0)});
  const int i = m.AddBlock(std::move(b));
  m.coefficients()[static_cast<std::size_t>(m.blocks()[static_cast<std::size_t>(i)].offset)] = 0.3;  // mm per 10 degC at x_max
  f.envelope.push_back({"temp_C:lag1200s", 0.0, 150.0});
  return f;
}

}  // namespace libfit::runtime::testing

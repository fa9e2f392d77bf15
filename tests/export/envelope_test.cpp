// The compensation file's envelope (MakeEnvelope): which channels it holds,
// and the full turn in theta exactly when a periodic model's directions go
// all around the circle.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "libfit/export/envelope.hpp"
#include "libfit/model/paper.hpp"
#include "libfit/runtime/envelope_grid.hpp"

namespace libfit::exporter {
namespace {

using Ranges = std::map<std::string, std::pair<double, double>>;

// x^2 (x) theta basis: Fourier (periodic) or Chebyshev in deg (not).
model::Model ThetaModel(bool periodic) {
  model::Model m;
  model::Block b;
  b.name = "sag";
  b.factors.push_back({model::kSlotX, model::Basis::Power({2}, 3700.0)});
  b.factors.push_back({model::kSlotTheta, periodic ? model::Basis::Fourier(3) : model::Basis::Chebyshev(3, -180.0, 180.0)});
  m.AddBlock(std::move(b));
  return m;
}

// Directions every `step` deg from `first` (n of them), each seen twice.
std::vector<double> Directions(double first, double step, int n) {
  std::vector<double> th;
  for (int k = 0; k < n; ++k) th.insert(th.end(), 2, first + step * k);
  return th;
}

Ranges WithTheta(double lo, double hi) {
  return {{"x_mm", {0.0, 3697.0}}, {"z_mm", {0.0, 2400.0}}, {"theta_deg", {lo, hi}}};
}

const runtime::ChannelRange& Theta(const std::vector<runtime::ChannelRange>& env) {
  const runtime::ChannelRange* r = runtime::FindRange(env, "theta_deg");
  EXPECT_NE(r, nullptr);
  return *r;
}

TEST(Envelope, EightDirectionsAllAroundAreTheFullTurn) {
  const auto env = MakeEnvelope(ThetaModel(true), WithTheta(-135.0, 180.0), Directions(-135.0, 45.0, 8));
  EXPECT_DOUBLE_EQ(Theta(env).min, -135.0);
  EXPECT_DOUBLE_EQ(Theta(env).max, 225.0);  // the gap 180 -> 225 (= -135) is measured like the others
}

TEST(Envelope, JitteredDirectionsAreStillAllAround) {
  // Each group's direction is its first sample's: 0.01-0.02 deg off.
  std::vector<double> th = Directions(-135.0, 45.0, 8);
  th[0] = -135.02;
  th.back() = 180.01;
  const auto env = MakeEnvelope(ThetaModel(true), WithTheta(-135.02, 180.01), th);
  EXPECT_DOUBLE_EQ(Theta(env).max, -135.02 + 360.0);
}

TEST(Envelope, PaperDirectionsAreTheFullTurnForThePaperModel) {
  // -90, 0, 90, 180: the wrap-around gap 180 -> 270 is 90 deg like the others,
  // and the paper's sextic is C1 across the wrap (libfit/model/paper.hpp).
  model::Deltas d{};
  const model::Model m = model::PaperModel(3700.0, 2400.0, d);
  ASSERT_TRUE(runtime::ThetaPeriodic(m));
  const auto env = MakeEnvelope(m, WithTheta(-90.0, 180.0), Directions(-90.0, 90.0, 4));
  EXPECT_DOUBLE_EQ(Theta(env).max, 270.0);
}

TEST(Envelope, AnUnmeasuredSectorStaysOut) {
  // 0, 30, 60, 90: the wrap-around gap (270 deg) is far wider than 30.
  const auto env = MakeEnvelope(ThetaModel(true), WithTheta(0.0, 90.0), Directions(0.0, 30.0, 4));
  EXPECT_DOUBLE_EQ(Theta(env).min, 0.0);
  EXPECT_DOUBLE_EQ(Theta(env).max, 90.0);
  // An interior direction (0 deg) missing from eight: the widest interior gap
  // is 90 deg, the wrap-around gap 45: still all around.
  std::vector<double> seven = Directions(-135.0, 45.0, 8);
  seven.erase(seven.begin() + 6, seven.begin() + 8);  // drop 0 deg
  const auto env7 = MakeEnvelope(ThetaModel(true), WithTheta(-135.0, 180.0), seven);
  EXPECT_DOUBLE_EQ(Theta(env7).max, 225.0);
  // The last direction missing: the wrap gap (90) is wider than every interior one (45).
  std::vector<double> last = Directions(-135.0, 45.0, 7);
  const auto envl = MakeEnvelope(ThetaModel(true), WithTheta(-135.0, 135.0), last);
  EXPECT_DOUBLE_EQ(Theta(envl).max, 135.0);
}

TEST(Envelope, ANonPeriodicModelIsNeverTheFullTurn) {
  const auto env = MakeEnvelope(ThetaModel(false), WithTheta(-135.0, 180.0), Directions(-135.0, 45.0, 8));
  EXPECT_DOUBLE_EQ(Theta(env).max, 180.0);
}

TEST(Envelope, DirectionsAreTakenModulo360AndNaNIsIgnored) {
  // The same eight directions written as 0..315 with a NaN and a 360 repeat of 0.
  std::vector<double> th = Directions(0.0, 45.0, 8);
  th.push_back(360.0);
  th.push_back(std::numeric_limits<double>::quiet_NaN());
  const auto env = MakeEnvelope(ThetaModel(true), WithTheta(0.0, 315.0), th);
  EXPECT_DOUBLE_EQ(Theta(env).max, 360.0);
}

TEST(Envelope, ChannelsAControllerDoesNotHaveAreLeftOut) {
  model::Model m = ThetaModel(true);
  const int lag = m.AddVariable("temp_C:lag600s");
  model::Block b;
  b.name = "thermal";
  b.factors.push_back({model::kSlotX, model::Basis::Power({2}, 3700.0)});
  b.factors.push_back({lag, model::Basis::Power({1}, 10.0)});
  m.AddBlock(std::move(b));
  Ranges r = WithTheta(-90.0, 0.0);
  r["t_s"] = {0.0, 1800.0};
  r["station"] = {0.0, 1.0};
  r["comp_mm"] = {0.0, 0.0};
  r["temp_C"] = {20.0, 24.0};                 // raw sensor: kept (a controller has it)
  r["temp_C:lag600s"] = {20.5, 23.0};         // read by a compensable block: kept
  r["temp_C:lag1200s"] = {20.8, 22.0};        // derived, unused: left out
  r["x_mm:direction"] = {-1.0, 1.0};          // derived, unused: left out
  const auto env = MakeEnvelope(m, r, Directions(-90.0, 90.0, 2));
  for (const char* out : {"t_s", "station", "comp_mm", "temp_C:lag1200s", "x_mm:direction"})
    EXPECT_EQ(runtime::FindRange(env, out), nullptr) << out;
  for (const char* in : {"x_mm", "z_mm", "theta_deg", "temp_C", "temp_C:lag600s"})
    EXPECT_NE(runtime::FindRange(env, in), nullptr) << in;
  const runtime::ChannelRange* lr = runtime::FindRange(env, "temp_C:lag600s");
  ASSERT_NE(lr, nullptr);
  EXPECT_DOUBLE_EQ(lr->min, 20.5);
  EXPECT_DOUBLE_EQ(lr->max, 23.0);
  EXPECT_DOUBLE_EQ(Theta(env).max, 0.0);  // two directions 90 apart: the wrap gap is 270
}

}  // namespace
}  // namespace libfit::exporter

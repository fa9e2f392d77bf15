// The report's predicted after-compensation error (final.predicted_check_rms_mm)
// against what `deflect check` measures on fresh logs of the same robot and
// program: every bundled scenario (data/*/scenario.json with its log), fresh
// logs simulated at seeds the fit never saw. The two must agree within three
// combined standard errors (the prediction's and the fresh check's own).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sweep.hpp"

#include "deflect_cli.hpp"

namespace {

namespace fs = std::filesystem;
using libfit::test::kDeflect;
constexpr double kMaxCombinedSe = 3.0;  // |check - predicted| / hypot(se_predicted, se_check)

using libfit::test::Deflect;

nlohmann::json ReadJson(const fs::path& p) {
  std::ifstream f(p);
  return nlohmann::json::parse(f);
}

std::vector<std::string> BundledScenarios() {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(LIBFIT_SOURCE_DIR "/data"))
    if (fs::exists(e.path() / "scenario.json") && fs::exists(e.path() / "log.csv")) out.push_back(e.path().filename());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(PredictedCheck, BundledScenariosFoundAtAll) { EXPECT_GE(BundledScenarios().size(), 8u); }

class PredictedCheck : public ::testing::TestWithParam<std::string> {};

TEST_P(PredictedCheck, FreshLogCheckAgreesWithinStatedUncertainty) {
  const std::string name = GetParam();
  const fs::path data = fs::path(LIBFIT_SOURCE_DIR) / "data" / name;
  const fs::path dir = fs::temp_directory_path() / ("deflect_predicted_check_" + name + "_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string comp = (dir / "comp.json").string(), rep = (dir / "report.json").string();
  ASSERT_EQ(Deflect("fit " + (data / "log.csv").string() + " --out " + comp + " --report " + rep + " --quiet"), 0);
  const nlohmann::json fin = ReadJson(rep)["final"];
  const double predicted = fin["predicted_check_rms_mm"].get<double>();
  const double predicted_se = fin["predicted_check_rms_se_mm"].get<double>();
  ASSERT_TRUE(std::isfinite(predicted) && std::isfinite(predicted_se) && predicted_se > 0.0);

  // The in-sample part is `deflect check` on the calibration log itself (a second path: the file as loaded).
  const std::string self = (dir / "self.json").string();
  ASSERT_EQ(Deflect("check " + comp + " " + (data / "log.csv").string() + " --json " + self), 0);
  EXPECT_NEAR(ReadJson(self)["residual"]["rms_mm"].get<double>(),
              fin["predicted_check"]["in_sample_rms_mm"].get<double>(), 1e-9);

  for (int k = 0; k < 2; ++k) {
    const unsigned seed = static_cast<unsigned>(libfit::test::Seed()) + 9100u + 37u * static_cast<unsigned>(k);
    const std::string fresh = (dir / ("fresh" + std::to_string(k) + ".csv")).string();
    const std::string out = (dir / ("check" + std::to_string(k) + ".json")).string();
    ASSERT_EQ(Deflect("simulate " + (data / "scenario.json").string() + " --seed " + std::to_string(seed) + " --out " + fresh), 0);
    ASSERT_EQ(Deflect("check " + comp + " " + fresh + " --json " + out), 0);
    const nlohmann::json res = ReadJson(out)["residual"];
    const double got = res["rms_mm"].get<double>(), got_se = res["rms_se_mm"].get<double>();
    const double z = (got - predicted) / std::hypot(predicted_se, got_se);
    EXPECT_LE(std::abs(z), kMaxCombinedSe) << name << " seed " << seed << ": check " << got << " +- " << got_se
                                           << " mm, predicted " << predicted << " +- " << predicted_se << " mm";
  }
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Bundled, PredictedCheck, ::testing::ValuesIn(BundledScenarios()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

}  // namespace

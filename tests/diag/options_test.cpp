// DiagnosisOptions::IsValid names the option that is out of range (the
// acceptance rules' thresholds: libfit/diag/diagnose.hpp).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "libfit/diag/diagnose.hpp"

namespace libfit::diag {
namespace {

TEST(DiagnosisOptions, DefaultsAreValidAndEachBadValueIsNamed) {
  std::string why;
  ASSERT_TRUE(DiagnosisOptions{}.IsValid(&why)) << why;
  const std::vector<std::pair<std::string, std::function<void(DiagnosisOptions&)>>> bad = {
      {"min_z", [](DiagnosisOptions& o) { o.min_z = -1.0; }},
      {"dominant_explained_floors", [](DiagnosisOptions& o) { o.dominant_explained_floors = NAN; }},
      {"dominant_relative_improvement", [](DiagnosisOptions& o) { o.dominant_relative_improvement = 0.0; }},
      {"majority_explained_floors", [](DiagnosisOptions& o) { o.majority_explained_floors = -0.5; }},
      {"majority_relative_improvement", [](DiagnosisOptions& o) { o.majority_relative_improvement = 1.5; }},
      {"majority_relative_improvement", [](DiagnosisOptions& o) { o.majority_relative_improvement = NAN; }},
  };
  for (const auto& [name, edit] : bad) {
    DiagnosisOptions o;
    edit(o);
    std::string msg;
    EXPECT_FALSE(o.IsValid(&msg)) << name;
    EXPECT_NE(msg.find(name), std::string::npos) << name << ": " << msg;
  }
  // 0 switches a rule off and is valid.
  DiagnosisOptions off;
  off.dominant_explained_floors = 0.0;
  off.majority_explained_floors = 0.0;
  EXPECT_TRUE(off.IsValid(&why)) << why;
}

}  // namespace
}  // namespace libfit::diag

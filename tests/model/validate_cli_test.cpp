// `deflect validate`: exit status, --json keys, and agreement with the library check.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "libfit/model/closed_form_check.hpp"

namespace {
int RunDeflect(const std::string& args, std::string* out) {
  const std::string cmd = std::string(LIBFIT_BINARY_DIR "/apps/deflect ") + args + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  out->clear();
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out->append(buf, n);
  const int st = pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}
}  // namespace

TEST(ValidateCli, JsonAgreesWithTheLibrary) {
  std::string out;
  ASSERT_EQ(RunDeflect("validate --json --trials 300 --seed 7", &out), 0);
  const nlohmann::json j = nlohmann::json::parse(out);
  const auto r = libfit::model::CheckClosedForm(300, 7);
  EXPECT_EQ(j.at("format"), "deflect-validate/1");
  EXPECT_EQ(j.at("implemented_pass"), true);
  EXPECT_EQ(j.at("misprinted"), nlohmann::json(r.misprinted));
  EXPECT_EQ(j.at("corrected"), nlohmann::json(r.corrected));
  ASSERT_EQ(j.at("variants").size(), r.variants.size());
  for (size_t v = 0; v < r.variants.size(); ++v) {
    EXPECT_EQ(j["variants"][v]["all_pass"], r.variants[v].all_pass);
    EXPECT_EQ(j["variants"][v]["max_rel_error"]["c1_at_pi"].get<double>(), r.variants[v].max_rel_error[2]);
  }
}

TEST(ValidateCli, HumanOutputNamesTheMisprint) {
  std::string out;
  ASSERT_EQ(RunDeflect("validate --trials 100", &out), 0);
  EXPECT_NE(out.find("misprinted (text node order, which a2..a7 follow): a1 (Eq. 6), a1 (Eq. 17)"), std::string::npos) << out;
  EXPECT_NE(out.find("corrected:  " + libfit::model::ImplementedCoefficientExpression(1)), std::string::npos) << out;
  EXPECT_NE(out.find("implemented form: PASS"), std::string::npos) << out;
}

TEST(ValidateCli, BadUsageExits2) {
  std::string out;
  EXPECT_EQ(RunDeflect("validate --trials 0", &out), 2);
  EXPECT_EQ(RunDeflect("validate --no-such-flag", &out), 2);
}

// The closed-form check: the implemented sextic meets every condition, the
// numerical 7x7 solve and the SymPy table (notebooks/closed_form_coeffs.json)
// agree with it, and the printed coefficients are diagnosed (a1 misprinted).
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>

#include <nlohmann/json.hpp>

#include "libfit/model/closed_form_check.hpp"
#include "sweep.hpp"

using namespace libfit::model;

TEST(ClosedForm, ImplementedMeetsEveryConditionOnRandomDeltas) {
  std::mt19937_64 rng(libfit::test::Seed() + 30);
  std::uniform_real_distribution<double> U(-100.0, 100.0);
  for (int s = 0; s < libfit::test::Sweeps(); ++s) {
    std::array<double, 4> d;
    for (double& x : d) x = U(rng);
    const auto e = ConditionRelErrors(PaperSexticCoefficients(d), d, NodeOrder::kText);
    for (int c = 0; c < kNumConditions; ++c) EXPECT_LT(e[c], kClosedFormRelTol) << ToString(static_cast<Condition>(c));
    // the independent numerical solve of the same seven conditions
    const SexticCoeffs ref = SolveSexticConditions(d), a = PaperSexticCoefficients(d);
    for (int k = 0; k < 7; ++k) EXPECT_NEAR(a[k], ref[k], 1e-12 * 100.0 / std::pow(std::numbers::pi, 6 - k)) << "a" << k + 1;
  }
}

TEST(ClosedForm, ReportNamesA1AsMisprinted) {
  const ClosedFormReport r = CheckClosedForm(std::max(100, libfit::test::Sweeps()), libfit::test::Seed());
  EXPECT_TRUE(r.implemented_pass);
  EXPECT_LT(r.implemented_vs_reference, kClosedFormRelTol);
  ASSERT_EQ(r.variants.size(), 5u);
  EXPECT_EQ(r.variants[0].a1, A1Form::kImplemented);
  EXPECT_TRUE(r.variants[0].all_pass);
  for (size_t v = 1; v < r.variants.size(); ++v) {
    EXPECT_FALSE(r.variants[v].all_pass) << r.variants[v].name;
    EXPECT_FALSE(r.variants[v].pass[static_cast<int>(Condition::kC1AtPi)]) << r.variants[v].name;
    // the odd part (a2, a4, a6) is printed right: the periodic value holds for every printing
    EXPECT_TRUE(r.variants[v].pass[static_cast<int>(Condition::kPeriodicValue)]) << r.variants[v].name;
  }
  ASSERT_EQ(r.misprinted, (std::vector<std::string>{"a1 (Eq. 6)", "a1 (Eq. 17)"}));
  ASSERT_EQ(r.corrected.size(), 1u);
  EXPECT_EQ(r.corrected[0], ImplementedCoefficientExpression(1));
  // Eq. 17's a1 is right under Eq. 7's node order, where a7 (= delta_i2) is not.
  EXPECT_TRUE(r.coefficients[1].matches_eq7);
  EXPECT_FALSE(r.coefficients[7].matches_eq7);
  EXPECT_FALSE(r.coefficients[0].matches_eq7);  // Eq. 6 (pi^5) is right in neither order
  for (int c = 2; c < 8; ++c) EXPECT_TRUE(r.coefficients[c].matches_text) << r.coefficients[c].name;
}

TEST(ClosedForm, MatchesTheSymPyTable) {
  std::ifstream in(LIBFIT_SOURCE_DIR "/notebooks/closed_form_coeffs.json");
  ASSERT_TRUE(in) << "notebooks/closed_form_coeffs.json (written by notebooks/closed_form.ipynb)";
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_EQ(j.at("format"), "deflect-closed-form/1");
  const auto& rows = j.at("coefficients");
  ASSERT_EQ(rows.size(), 7u);
  for (const auto& row : rows) {
    const int k = row.at("k");
    const int m = row.at("pi_power");
    ASSERT_EQ(m, 7 - k);
    for (int jd = 0; jd < 4; ++jd) {
      std::array<double, 4> e{};
      e[jd] = 1.0;
      const double sym = row.at("numerators_over_9")[jd].get<double>() / (9.0 * std::pow(std::numbers::pi, m));
      EXPECT_NEAR(PaperSexticCoefficients(e)[k - 1], sym, 1e-15 * std::max(1.0, std::abs(sym))) << "a" << k << " d" << jd + 1;
    }
  }
  // SymPy and the C++ check agree on which printed coefficient is wrong.
  EXPECT_EQ(j.at("misprinted"), nlohmann::json::array({"a1"}));
}

TEST(ClosedForm, CorrectedExpressionMatchesSymPy) {
  // The corrected a1 that `deflect validate` prints (recovered from the code)
  // equals SymPy's expression once both are written without spaces and '*'.
  std::ifstream in(LIBFIT_SOURCE_DIR "/notebooks/closed_form_coeffs.json");
  ASSERT_TRUE(in);
  const nlohmann::json j = nlohmann::json::parse(in);
  auto norm = [](std::string x) {
    std::string o;
    for (size_t i = 0; i < x.size(); ++i) {
      if (x.compare(i, 2, "**") == 0) {
        o += '^';
        ++i;
      } else if (x.compare(i, 5, "delta") == 0) {
        o += "d_i";
        i += 4;
      } else if (x[i] != ' ' && x[i] != '*') {
        o += x[i];
      }
    }
    return o;
  };
  const std::string code = ImplementedCoefficientExpression(1);
  EXPECT_EQ(norm(code.substr(code.find('=') + 1)), norm(j.at("coefficients")[0].at("expr").get<std::string>()));
  EXPECT_EQ(ImplementedCoefficientExpression(7), "a7 = d_i2");
  EXPECT_THROW(ImplementedCoefficientExpression(0), std::invalid_argument);
  EXPECT_THROW(CheckClosedForm(0), std::invalid_argument);
}

// deflect validate [--json] [--trials N] [--seed S] (docs/cli.md):
// checks the paper's printed closed form (Eq. 6-7, Eq. 17) against the
// conditions the sextic must meet, names the misprinted coefficient(s) and
// the corrected expression, and verifies the implemented form. Exit 1 when the
// implemented coefficients fail any condition (1e-12 relative).
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "command.hpp"
#include "libfit/model/closed_form_check.hpp"

namespace {

namespace lm = libfit::model;

struct Args {
  bool json = false;
  int trials = 1000;
  std::uint64_t seed = 20051;
};

const char* OrderName(lm::NodeOrder o) { return o == lm::NodeOrder::kText ? "text" : "eq7"; }
const char* A1Key(lm::A1Form a) {
  switch (a) {
    case lm::A1Form::kImplemented: return "implemented";
    case lm::A1Form::kEq6: return "eq6";
    case lm::A1Form::kEq17: return "eq17";
  }
  return "?";
}

nlohmann::json ToJson(const lm::ClosedFormReport& r) {
  nlohmann::json j;
  j["format"] = "deflect-validate/1";
  j["trials"] = r.trials;
  j["seed"] = r.seed;
  j["tolerance_rel"] = r.tolerance;
  j["node_order_text_deg"] = {-90, 0, 90, 180};
  j["node_order_eq7_deg"] = {180, -90, 0, 90};
  nlohmann::json conds = nlohmann::json::array();
  for (int c = 0; c < lm::kNumConditions; ++c) conds.push_back(lm::ToString(static_cast<lm::Condition>(c)));
  j["conditions"] = conds;
  for (const auto& v : r.variants) {
    nlohmann::json e;
    e["name"] = v.name;
    e["a1"] = A1Key(v.a1);
    e["node_order"] = OrderName(v.order);
    for (int c = 0; c < lm::kNumConditions; ++c) {
      const char* name = lm::ToString(static_cast<lm::Condition>(c));
      e["max_rel_error"][name] = v.max_rel_error[c];
      e["pass"][name] = v.pass[c];
    }
    e["all_pass"] = v.all_pass;
    j["variants"].push_back(e);
  }
  for (const auto& c : r.coefficients) {
    j["coefficients"].push_back({{"name", c.name},
                                 {"printed", c.printed},
                                 {"max_rel_dev_text_order", c.max_rel_dev_text},
                                 {"max_rel_dev_eq7_order", c.max_rel_dev_eq7},
                                 {"matches_text_order", c.matches_text},
                                 {"matches_eq7_order", c.matches_eq7}});
  }
  j["misprinted"] = r.misprinted;
  j["corrected"] = r.corrected;
  nlohmann::json impl = nlohmann::json::array();
  for (int k = 1; k <= 7; ++k) impl.push_back(lm::ImplementedCoefficientExpression(k));
  j["implemented"] = impl;
  j["implemented_vs_reference_solve"] = r.implemented_vs_reference;
  j["implemented_pass"] = r.implemented_pass;
  return j;
}

void PrintHuman(const lm::ClosedFormReport& r) {
  fmt::print("Closed-form check of the paper's sextic f(theta) = sum_k a_k theta^(7-k) (Eq. 6-7, Eq. 17)\n");
  fmt::print("{} random delta sets (uniform -50..50 mm, seed {}), pass = max relative error <= {:.0e}\n", r.trials,
             r.seed, r.tolerance);
  fmt::print("node order: text = delta_i1..i4 at -90, 0, 90, 180 deg; Eq. 7 = at +-180, -90, 0, 90 deg\n");
  fmt::print("relative error = |residual| / max|delta|; slopes per unit of theta/pi\n\n");
  fmt::print("{:<46} {:>16} {:>16} {:>16} {:>18}\n", "variant", "node values", "periodic value", "C1 at +-pi",
             "zero slope +-pi");
  for (const auto& v : r.variants) {
    fmt::print("{:<46}", v.name);
    for (int c = 0; c < lm::kNumConditions; ++c)
      fmt::print(" {:>9.2e} {:<4}{}", v.max_rel_error[c], v.pass[c] ? "ok" : "FAIL", c == 3 ? "  " : "");
    fmt::print("\n");
  }
  fmt::print("\n(the first three conditions are the paper's requirements; the six leave a6 free, and the\n"
             " printed a2, a4, a6 choose the zero slope at +-pi, so it is checked as the 7th condition)\n\n");
  fmt::print("printed coefficient vs the 7 conditions solved numerically (max |printed - solved| pi^(7-k) / max|delta|):\n");
  fmt::print("{:<12} {:<48} {:>14} {:>14}\n", "coefficient", "printed", "text order", "Eq. 7 order");
  for (const auto& c : r.coefficients)
    fmt::print("{:<12} {:<48} {:>9.2e} {:<4} {:>9.2e} {:<4}\n", c.name, c.printed, c.max_rel_dev_text,
               c.matches_text ? "ok" : "WRONG", c.max_rel_dev_eq7, c.matches_eq7 ? "ok" : "WRONG");
  fmt::print("\nmisprinted (text node order, which a2..a7 follow): ");
  for (size_t i = 0; i < r.misprinted.size(); ++i) fmt::print("{}{}", i ? ", " : "", r.misprinted[i]);
  if (r.misprinted.empty()) fmt::print("none");
  fmt::print("\n");
  for (const auto& c : r.corrected) fmt::print("corrected:  {}\n", c);
  fmt::print("implemented coefficients vs the numerical solve: max deviation {:.2e}\n", r.implemented_vs_reference);
  fmt::print("\nimplemented form: {}\n", r.implemented_pass ? "PASS (all conditions)" : "FAIL");
}

int Run(const Args& a) {
  const lm::ClosedFormReport r = lm::CheckClosedForm(a.trials, a.seed);
  if (a.json) {
    std::cout << ToJson(r).dump(2) << "\n";
  } else {
    PrintHuman(r);
  }
  return r.implemented_pass ? deflect::kExitOk : deflect::kExitGateFailed;
}

}  // namespace

DEFLECT_COMMAND("validate", "Check the paper's printed closed form (Eq. 6, 7, 17) and the implemented one", [](CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_flag("--json", a->json, "Machine-readable output on stdout");
  sub.add_option("--trials", a->trials, "Random delta sets (default 1000)")->check(CLI::Range(1, 100000000));
  sub.add_option("--seed", a->seed, "Random seed (default 20051)");
  return std::function<int()>([a] { return Run(*a); });
});

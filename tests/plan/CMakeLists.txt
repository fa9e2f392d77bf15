# Planner: prediction against the fit (Ceres covariance, Monte Carlo of the
# fit on simulated noise), the exchange, budget refusal, approach rule, the
# CLI round trip through `deflect simulate`, atomic outputs.
find_package(nlohmann_json REQUIRED)
libfit_test(plan_test plan_test.cpp LIBS libfit::plan libfit::fit libfit::sim libfit::io)
libfit_test(plan_cli_test cli_test.cpp LIBS libfit::plan libfit::sim libfit::io libfit::prep nlohmann_json::nlohmann_json)
if(TARGET deflect)
  add_dependencies(plan_cli_test deflect)
endif()

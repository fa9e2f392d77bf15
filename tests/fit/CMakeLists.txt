libfit_test(fit_cost_test cost_test.cpp LIBS libfit::fit)
libfit_test(fit_kinematics_test kinematics_test.cpp LIBS libfit::fit)  # libfit::model's kinematics with Ceres jets
libfit_test(fit_sim_test sim_test.cpp LIBS libfit::fit libfit::sim)
libfit_test(fit_cli_test cli_test.cpp LIBS libfit::fit libfit::sim libfit::runtime)
libfit_test(fit_holdout_test holdout_test.cpp LIBS libfit::fit libfit::sim)
libfit_test(fit_level_test level_test.cpp LIBS libfit::fit libfit::sim)
find_package(nlohmann_json REQUIRED)
libfit_test(fit_diff_cli_test diff_cli_test.cpp LIBS libfit::runtime libfit::export libfit::model nlohmann_json::nlohmann_json)
libfit_test(fit_export_cli_test export_cli_test.cpp LIBS libfit::fit libfit::sim libfit::runtime libfit::io)
libfit_test(fit_weights_test weights_test.cpp LIBS libfit::fit)
libfit_test(fit_grouping_test grouping_test.cpp LIBS libfit::fit)
libfit_test(fit_ties_test ties_test.cpp LIBS libfit::fit)
libfit_test(fit_timing_test timing_test.cpp LIBS libfit::fit libfit::sim)
# About 30 fits, simulations and checks: not under sanitizers (the same code
# paths run there in fit_cli_test).
if(NOT LIBFIT_SANITIZE)
  libfit_test(fit_predicted_check_test predicted_check_test.cpp LIBS nlohmann_json::nlohmann_json)
endif()

libfit_test(fit_cost_test cost_test.cpp LIBS libfit::fit)
libfit_test(fit_sim_test sim_test.cpp LIBS libfit::fit libfit::sim)
libfit_test(fit_cli_test cli_test.cpp LIBS libfit::fit libfit::sim libfit::runtime)
libfit_test(fit_timing_test timing_test.cpp LIBS libfit::fit libfit::sim)

libfit_test(diag_stats_test stats_test.cpp LIBS libfit::diag)
libfit_test(diag_sim_test sim_test.cpp LIBS libfit::diag libfit::sim)

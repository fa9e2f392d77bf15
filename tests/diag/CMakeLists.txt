libfit_test(diag_stats_test stats_test.cpp LIBS libfit::diag)
libfit_test(diag_sim_test sim_test.cpp LIBS libfit::diag libfit::sim)
find_package(nlohmann_json REQUIRED)
libfit_test(diag_coverage_test coverage_test.cpp LIBS nlohmann_json::nlohmann_json)

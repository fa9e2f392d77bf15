libfit_test(sim_simulator_test sim_test.cpp effects_test.cpp LIBS libfit::sim libfit::io libfit::prep libfit::model)

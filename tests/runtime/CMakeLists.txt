libfit_test(runtime_sha256_test sha256_test.cpp LIBS libfit::runtime)
libfit_test(runtime_json_test json_test.cpp LIBS libfit::runtime)
# The loader's tests build their files with the offline writer (libfit::export).
libfit_test(runtime_comp_file_test comp_file_test.cpp LIBS libfit::runtime libfit::export)
libfit_test(runtime_compensator_test compensator_test.cpp LIBS libfit::runtime libfit::export)
libfit_test(runtime_alloc_test alloc_test.cpp LIBS libfit::runtime libfit::export)
if(TARGET deflect)
  libfit_test(runtime_cli_test cli_test.cpp LIBS libfit::runtime libfit::export)
  add_dependencies(runtime_cli_test deflect)
endif()
# Also the adapter of apps/loop_compensator.hpp (header-only, libfit::interp).
libfit_test(runtime_lag_filter_test lag_filter_test.cpp LIBS libfit::runtime libfit::interp libfit::export)
# The filter against the fitter's lag channels on a bundled log (needs io and prep: the toolkit build).
if(TARGET libfit_prep)
  libfit_test(runtime_lag_prep_test lag_prep_test.cpp LIBS libfit::runtime libfit::export libfit::prep libfit::io)
endif()

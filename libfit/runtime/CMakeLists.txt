# Real-time runtime: compensation file (schema + loader) and the per-cycle
# Compensator. Standard library + libfit::model only: a controller links it
# alone. The writer and the legacy export are offline (libfit/export).
add_library(libfit_runtime
  src/sha256.cpp
  src/json.cpp
  src/envelope_grid.cpp
  src/comp_file.cpp
  src/comp_file_load.cpp
  src/legacy_residual.cpp
  src/compensator.cpp)
libfit_installed_module(runtime)
target_link_libraries(libfit_runtime PUBLIC libfit_model)

# Real-time runtime: compensation file (writer + loader) and the per-cycle
# Compensator. Standard library + libfit::model only: a controller links it alone.
add_library(libfit_runtime
  src/sha256.cpp
  src/json.cpp
  src/envelope_grid.cpp
  src/comp_file.cpp
  src/legacy.cpp
  src/compensator.cpp)
add_library(libfit::runtime ALIAS libfit_runtime)
set_target_properties(libfit_runtime PROPERTIES EXPORT_NAME runtime OUTPUT_NAME libfit_runtime POSITION_INDEPENDENT_CODE ON)
target_include_directories(libfit_runtime PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(libfit_runtime PUBLIC cxx_std_20)
target_link_libraries(libfit_runtime PUBLIC libfit_model)
libfit_warnings(libfit_runtime)
install(TARGETS libfit_runtime EXPORT libfitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

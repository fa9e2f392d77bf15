# Offline export of compensation files: the one writer (SerializeCompFile)
# and the legacy 12-delta projection with its CSV / C-header export. Above
# runtime (the schema, loader and residual check it writes for); Eigen for
# the projection's eigen-solve. Not installed: a controller links runtime.
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(libfit_export
  src/comp_file_writer.cpp
  src/envelope.cpp
  src/legacy.cpp)
add_library(libfit::export ALIAS libfit_export)
target_include_directories(libfit_export PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(libfit_export PUBLIC libfit::runtime libfit::model PRIVATE Eigen3::Eigen)
libfit_warnings(libfit_export)

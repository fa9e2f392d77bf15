# Benchmarks: one executable per tests/bench/<module>_bench.cpp, Google
# Benchmark, not registered with CTest (speed is reported as ratios against a
# baseline measured in the same process). Add a line per benchmark below.
if(NOT LIBFIT_BUILD_BENCH)
  return()
endif()
find_package(benchmark REQUIRED)

# libfit_bench(NAME src... LIBS lib...)
function(libfit_bench name)
  cmake_parse_arguments(B "" "" "LIBS" ${ARGN})
  add_executable(${name} ${B_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE benchmark::benchmark ${B_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)
  libfit_warnings(${name})
endfunction()

libfit_bench(runtime_bench runtime_bench.cpp LIBS libfit::runtime libfit::export)
if(TARGET libfit_io)
  libfit_bench(io_bench io_bench.cpp LIBS libfit::io)
endif()
if(TARGET libfit_interp)
  libfit_bench(interp_bench interp_bench.cpp LIBS libfit::interp libfit::runtime)
  target_compile_definitions(interp_bench PRIVATE LIBFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")  # comp.json
  find_package(orocos_kdl QUIET)
  if(orocos_kdl_FOUND)
    target_include_directories(interp_bench SYSTEM PRIVATE ${orocos_kdl_INCLUDE_DIRS})
    target_link_libraries(interp_bench PRIVATE ${orocos_kdl_LIBRARIES})
    target_compile_definitions(interp_bench PRIVATE LIBFIT_HAVE_KDL=1)
  endif()
endif()
if(TARGET libfit_fit AND TARGET libfit_sim)
  libfit_bench(fit_bench fit_bench.cpp LIBS libfit::fit libfit::sim)
endif()

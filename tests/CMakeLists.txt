find_package(GTest REQUIRED)

# Shared test main: --sweeps=N sets the count of seeded random sweeps
# (default kept small for CI), --seed=S the base seed.
add_library(libfit_test_main STATIC common/test_main.cpp)
target_include_directories(libfit_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(libfit_test_main PUBLIC GTest::gtest)

# libfit_test(NAME src... LIBS lib...) -> one gtest executable, registered with CTest.
function(libfit_test name)
  cmake_parse_arguments(T "" "" "LIBS" ${ARGN})
  add_executable(${name} ${T_UNPARSED_ARGUMENTS})
  target_link_libraries(${name} PRIVATE libfit_test_main ${T_LIBS})
  target_compile_definitions(${name} PRIVATE LIBFIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                             LIBFIT_BINARY_DIR="${PROJECT_BINARY_DIR}")
  libfit_warnings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

include(GoogleTest)
# Real-time modules always; the offline side only when the toolkit is built.
set(LIBFIT_TEST_DIRS model runtime interp export)  # export: the offline writer the runtime tests use
if(LIBFIT_BUILD_APPS)
  list(APPEND LIBFIT_TEST_DIRS io prep sim fit diag plot plan cli docs bad_input)
endif()
foreach(sub ${LIBFIT_TEST_DIRS})
  add_subdirectory(${sub})
endforeach()

# Benchmarks (Google Benchmark), not registered with CTest.
if(LIBFIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# The exported package works for a controller project (not under sanitizers:
# the consumer is built without them).
if(NOT LIBFIT_SANITIZE)
  add_test(NAME package_consumer
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(package_consumer PROPERTIES TIMEOUT 300)
endif()

# The closed loop on logs it was not written from: one seed per scenario of
# both generators (scripts/validate_loop.py --quick; the full table is
# docs/validation.md) against the targets, the known misses of
# tests/blind/known_misses.txt reported but not counted. About 60 fits; not
# under sanitizers; needs the toolkit (not in the real-time-only build).
if(LIBFIT_BUILD_APPS AND NOT LIBFIT_SANITIZE)
  add_test(NAME Validation.QuickLoopMeetsTargets
           COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/scripts/validate_loop.py --quick --check
                   --deflect $<TARGET_FILE:deflect> --known-misses ${PROJECT_SOURCE_DIR}/tests/blind/known_misses.txt)
  set_tests_properties(Validation.QuickLoopMeetsTargets PROPERTIES TIMEOUT 1800)
endif()

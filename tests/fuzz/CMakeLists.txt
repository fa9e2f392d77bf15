# libFuzzer targets (clang only): configure a separate build with
#   CXX=clang++ cmake -S . -B build-fuzz -DLIBFIT_FUZZ=ON -DLIBFIT_BUILD_TESTS=OFF -DLIBFIT_BUILD_BENCH=OFF
# The top-level CMakeLists adds -fsanitize=fuzzer-no-link,address,undefined to
# every target when LIBFIT_FUZZ is ON; the fuzzers link -fsanitize=fuzzer.
# Seeds: corpus/<target>/. Runs: README.md here and scripts/test.sh.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "LIBFIT_FUZZ needs clang (libFuzzer): CXX=clang++")
endif()

function(libfit_fuzzer name src)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  libfit_warnings(${name})
endfunction()

libfit_fuzzer(fuzz_comp_file fuzz_comp_file.cpp libfit::runtime)
if(TARGET libfit_io)
  libfit_fuzzer(fuzz_log_reader fuzz_log_reader.cpp libfit::io)
  libfit_fuzzer(fuzz_path_file fuzz_path_file.cpp libfit::io libfit::interp)
endif()

cmake_minimum_required(VERSION 3.25)
project(libfit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()

option(LIBFIT_BUILD_TESTS "Build the test suite" ON)
option(LIBFIT_BUILD_APPS "Build the deflect CLI (needs Ceres, OpenCV, CLI11, fmt, nlohmann-json)" ON)
option(LIBFIT_BUILD_BENCH "Build the benchmarks" ON)
option(LIBFIT_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(LIBFIT_FUZZ "Build libFuzzer targets (needs clang)" OFF)
option(LIBFIT_WERROR "Treat warnings in project code as errors (scripts/bootstrap.sh turns it on)" OFF)

# Warnings for project code only (targets call libfit_warnings()). The build
# is warning-clean; LIBFIT_WERROR keeps it so.
function(libfit_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic $<$<BOOL:${LIBFIT_WERROR}>:-Werror>)
endfunction()

# The controller-side modules (model, runtime, interp): libfit_<name> with
# alias libfit::<name>, headers in include/, exported in libfitTargets.
function(libfit_installed_module name)
  set(t libfit_${name})
  add_library(libfit::${name} ALIAS ${t})
  set_target_properties(${t} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME ${t} POSITION_INDEPENDENT_CODE ON)
  target_include_directories(${t} PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${t} PUBLIC cxx_std_20)
  libfit_warnings(${t})
  install(TARGETS ${t} EXPORT libfitTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
endfunction()

# Under ASan, Eigen stops trusting glibc's 16-byte malloc alignment
# (__SANITIZE_ADDRESS__) and frees with handmade_aligned_free, while the
# uninstrumented Debian libceres allocates Eigen objects with plain malloc:
# a false heap-buffer-overflow when ours frees theirs. Keep Eigen's glibc
# default (ASan's malloc is 16-byte aligned on x86-64 too).
if(LIBFIT_SANITIZE OR LIBFIT_FUZZ)
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()
if(LIBFIT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer build (tests/fuzz): every target instrumented for coverage + ASan/UBSan.
if(LIBFIT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

add_subdirectory(libfit)
if(LIBFIT_BUILD_APPS)
  add_subdirectory(apps)
endif()
if(LIBFIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(LIBFIT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# Exported package: find_package(libfit) gives libfit::model, libfit::runtime, libfit::interp.
install(EXPORT libfitTargets NAMESPACE libfit:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libfit)
configure_package_config_file(cmake/libfitConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/libfitConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libfit)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/libfitConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/libfitConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/libfitConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/libfit)

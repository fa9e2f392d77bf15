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

# Warnings for project code only (targets call libfit_warnings()).
function(libfit_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
endfunction()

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

# Offline fit engine: dwell groups, joint tracker registration + deflection
# fit (Ceres), covariance, observability, hold-out, report.
find_package(Ceres REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
file(GLOB LIBFIT_FIT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_fit ${LIBFIT_FIT_SOURCES})
add_library(libfit::fit ALIAS libfit_fit)
target_include_directories(libfit_fit PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Ceres is public: cost.hpp (the cost function, gradient-checked in tests) uses it.
target_link_libraries(libfit_fit PUBLIC libfit::model libfit::io libfit::prep Eigen3::Eigen nlohmann_json::nlohmann_json Ceres::ceres)
libfit_warnings(libfit_fit)

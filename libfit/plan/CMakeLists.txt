# Calibration-run planning (offline): optimal dwells by exchange on the fit's
# linearised information, their route on the simulator's motion model.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
file(GLOB LIBFIT_PLAN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_plan ${LIBFIT_PLAN_SOURCES})
add_library(libfit::plan ALIAS libfit_plan)
target_include_directories(libfit_plan PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(libfit_plan PUBLIC libfit::model libfit::sim libfit::io libfit::prep Eigen3::Eigen nlohmann_json::nlohmann_json)
libfit_warnings(libfit_plan)

# Residual diagnosis: residual profiles against every channel, candidate
# effects, forward selection by hold-out error, the verdict.
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(Boost 1.74 REQUIRED)
file(GLOB LIBFIT_DIAG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_diag ${LIBFIT_DIAG_SOURCES})
add_library(libfit::diag ALIAS libfit_diag)
target_include_directories(libfit_diag PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(libfit_diag PUBLIC libfit::fit libfit::model libfit::io Eigen3::Eigen nlohmann_json::nlohmann_json
                      PRIVATE Boost::headers libfit::runtime)
libfit_warnings(libfit_diag)

# Data preparation (offline side), between io and fit: what is done to logs
# already read: clock alignment and merge of tracker and controller logs,
# time base, derived and lag channels, sample classification, settle window.
find_package(Eigen3 REQUIRED NO_MODULE)
file(GLOB LIBFIT_PREP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_prep ${LIBFIT_PREP_SOURCES})
add_library(libfit::prep ALIAS libfit_prep)
target_include_directories(libfit_prep PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Eigen (FFT of the coarse clock search, the reflector-offset least squares) is private.
target_link_libraries(libfit_prep PUBLIC libfit::io libfit::model PRIVATE Eigen3::Eigen)
libfit_warnings(libfit_prep)

# Real-time interpolator (paper Section 2): standard library + libfit::model
# (the reflector kinematics, header only).
file(GLOB LIBFIT_INTERP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_interp ${LIBFIT_INTERP_SOURCES})
libfit_installed_module(interp)
target_link_libraries(libfit_interp PUBLIC libfit_model)

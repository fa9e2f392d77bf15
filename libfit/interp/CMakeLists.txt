# Real-time interpolator (paper Section 2): standard library only.
file(GLOB LIBFIT_INTERP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_interp ${LIBFIT_INTERP_SOURCES})
add_library(libfit::interp ALIAS libfit_interp)
set_target_properties(libfit_interp PROPERTIES EXPORT_NAME interp OUTPUT_NAME libfit_interp POSITION_INDEPENDENT_CODE ON)
target_include_directories(libfit_interp PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(libfit_interp PUBLIC cxx_std_20)
libfit_warnings(libfit_interp)
install(TARGETS libfit_interp EXPORT libfitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

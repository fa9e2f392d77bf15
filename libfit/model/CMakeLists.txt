add_library(libfit_model
  src/basis.cpp
  src/model.cpp
  src/paper.cpp
  src/closed_form_check.cpp
  src/invertibility.cpp)
add_library(libfit::model ALIAS libfit_model)
set_target_properties(libfit_model PROPERTIES EXPORT_NAME model OUTPUT_NAME libfit_model POSITION_INDEPENDENT_CODE ON)
target_include_directories(libfit_model PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_features(libfit_model PUBLIC cxx_std_20)
libfit_warnings(libfit_model)
install(TARGETS libfit_model EXPORT libfitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})

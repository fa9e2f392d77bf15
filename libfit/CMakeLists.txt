# Real-time side (standard library only): a controller links these alone.
add_subdirectory(model)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/runtime/CMakeLists.txt)
  add_subdirectory(runtime)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/interp/CMakeLists.txt)
  add_subdirectory(interp)
endif()

# Offline side (toolkit): log I/O, simulator, fitter, diagnosis, plots.
if(LIBFIT_BUILD_APPS)
  foreach(sub io sim fit diag plot plan)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/CMakeLists.txt)
      add_subdirectory(${sub})
    endif()
  endforeach()
endif()

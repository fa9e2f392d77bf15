# Real-time side (standard library only): a controller links these alone.
add_subdirectory(model)
add_subdirectory(runtime)
add_subdirectory(interp)

# Offline side (toolkit): log I/O, data preparation, simulator, fitter, diagnosis, plots, planner.
if(LIBFIT_BUILD_APPS)
  foreach(sub io prep sim fit diag plot plan)
    add_subdirectory(${sub})
  endforeach()
endif()

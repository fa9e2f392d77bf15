# Real-time side (standard library only): a controller links these alone.
add_subdirectory(model)
add_subdirectory(runtime)
add_subdirectory(interp)

# Offline: the compensation-file writer and the legacy export (Eigen only).
# Also in the real-time-only build when its tests or benchmarks are built:
# they load what the writer writes. Not installed.
if(LIBFIT_BUILD_APPS OR LIBFIT_BUILD_TESTS OR LIBFIT_BUILD_BENCH)
  add_subdirectory(export)
endif()

# Offline side (toolkit): log I/O, data preparation, simulator, fitter, diagnosis, plots, planner.
if(LIBFIT_BUILD_APPS)
  foreach(sub io prep sim fit diag plot plan)
    add_subdirectory(${sub})
  endforeach()
endif()

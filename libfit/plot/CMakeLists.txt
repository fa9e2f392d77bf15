# Plots (PNG via OpenCV) and the self-contained HTML report.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(nlohmann_json REQUIRED)
file(GLOB LIBFIT_PLOT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_plot ${LIBFIT_PLOT_SOURCES})
add_library(libfit::plot ALIAS libfit_plot)
target_include_directories(libfit_plot PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_include_directories(libfit_plot SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_link_libraries(libfit_plot PUBLIC ${OpenCV_LIBS} nlohmann_json::nlohmann_json PRIVATE libfit::io)
libfit_warnings(libfit_plot)

# Glue from the producers' results (fit, interp) to the plain plot data.
target_sources(libfit_plot PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/glue/from_interp.cpp
                                   ${CMAKE_CURRENT_SOURCE_DIR}/src/glue/from_fit.cpp)
target_link_libraries(libfit_plot PUBLIC libfit::interp libfit::fit)

# Field simulator (offline side): synthetic tracker logs with ground truth.
find_package(nlohmann_json REQUIRED)
add_library(libfit_sim
  src/random.cpp
  src/scenario.cpp
  src/motion.cpp
  src/truth.cpp
  src/simulator.cpp)
add_library(libfit::sim ALIAS libfit_sim)
target_include_directories(libfit_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(libfit_sim PUBLIC libfit::model libfit::io nlohmann_json::nlohmann_json)
libfit_warnings(libfit_sim)

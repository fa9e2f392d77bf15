find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
file(GLOB DEFLECT_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(deflect main.cpp ${DEFLECT_COMMANDS})
target_include_directories(deflect PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(deflect PRIVATE DEFLECT_VERSION="${PROJECT_VERSION}")  # command.hpp kVersion
target_link_libraries(deflect PRIVATE CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json
  libfit::model libfit::runtime libfit::export libfit::interp libfit::io libfit::prep libfit::sim libfit::fit libfit::diag libfit::plot libfit::plan)
libfit_warnings(deflect)
install(TARGETS deflect RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

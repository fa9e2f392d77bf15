# Offline I/O: errors with locations, atomic output, progress, log reader.
file(GLOB LIBFIT_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_io ${LIBFIT_IO_SOURCES})
add_library(libfit::io ALIAS libfit_io)
target_include_directories(libfit_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)  # SHA-256 of logs (provenance)
target_link_libraries(libfit_io PUBLIC libfit::model PRIVATE OpenSSL::Crypto)
# Path files (path_file.hpp): the interpolator's Program, parsed with nlohmann-json.
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
target_link_libraries(libfit_io PUBLIC libfit::interp PRIVATE fmt::fmt nlohmann_json::nlohmann_json)
libfit_warnings(libfit_io)

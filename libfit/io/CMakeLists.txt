# Offline I/O: errors with locations, atomic output, progress, log reader.
file(GLOB LIBFIT_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(libfit_io ${LIBFIT_IO_SOURCES})
add_library(libfit::io ALIAS libfit_io)
target_include_directories(libfit_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(libfit_io PUBLIC libfit::model PRIVATE libfit::runtime)  # runtime: JSON line/column, digest hex (ToHex)
# Provenance SHA-256 of inputs (sha256.hpp): OpenSSL's libcrypto (Debian libssl-dev).
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
target_link_libraries(libfit_io PRIVATE OpenSSL::Crypto)
# Path files (path_file.hpp) and the strict JSON reader (json_reader.hpp, public: nlohmann-json).
find_package(fmt REQUIRED)
find_package(nlohmann_json REQUIRED)
target_link_libraries(libfit_io PUBLIC libfit::interp nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
libfit_warnings(libfit_io)

# A controller project: links the real-time targets from the installed package only
# (docs/runtime.md shows this file and main.cpp).
cmake_minimum_required(VERSION 3.25)
project(libfit_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(libfit REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE libfit::runtime libfit::interp)

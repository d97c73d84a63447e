# A program outside the cgmatch tree that uses the installed package: find_package(cgmatch).
cmake_minimum_required(VERSION 3.16)
project(cgmatch_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(cgmatch 0.1 REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE cgmatch::db_io cgmatch::matcher cgmatch::plugin)
target_compile_definitions(consumer PRIVATE CGMATCH_WEIGHTS="${cgmatch_WEIGHTS_DIR}/cgmatch_tiny.safetensors")

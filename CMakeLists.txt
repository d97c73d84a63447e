cmake_minimum_required(VERSION 3.16)
project(cgmatch VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries are also linked into the Python module (a shared object).
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(CGMATCH_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(CGMATCH_WITH_TORCH "Build matcher/ (the network) against libtorch" ON)
option(CGMATCH_WITH_COLMAP "Build localization/ and the cgmatch CLI against the COLMAP library" ON)
set(CGMATCH_COLMAP_PREFIX "/opt/cgmatch/colmap-3.8" CACHE PATH "Install prefix of the COLMAP 3.8 library")

add_compile_options(-Wall -Wextra -Wpedantic)
if(CGMATCH_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # Eigen switches to its own aligned malloc under ASan, which breaks the ABI with the
  # uninstrumented COLMAP library (memory allocated there, freed here). Keep glibc's.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

find_package(SQLite3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(GTest REQUIRED)
enable_testing()
include(GoogleTest)

# Tests that need ../shared/data find it here unless CGMATCH_SHARED_DATA is set.
get_filename_component(CGMATCH_DEFAULT_SHARED_DATA "${CMAKE_SOURCE_DIR}/../shared/data" ABSOLUTE)

add_subdirectory(db_io)
if(CGMATCH_WITH_TORCH)
  add_subdirectory(matcher)
endif()
if(CGMATCH_WITH_COLMAP)
  add_subdirectory(localization)
  add_subdirectory(plugin)
  add_subdirectory(tests)
endif()

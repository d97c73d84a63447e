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
option(CGMATCH_WITH_MPI "`mpirun -np N cgmatch match`: one job over MPI ranks (Open MPI)" ON)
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
# The Python the module is built for and tested with: Debian's (NumPy, PyTorch, h5py).
if(EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python for the cgmatch module")
endif()
find_package(Python3 REQUIRED COMPONENTS Interpreter Development)
if(CGMATCH_WITH_MPI)
  find_package(MPI REQUIRED COMPONENTS C)  # Debian: libopenmpi-dev, openmpi-bin (mpirun)
endif()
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

# ---- cmake --install: headers, libraries, the Python module, the CLI, the shipped weights,
# and a CMake package (find_package(cgmatch)) with exported targets.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set(CGMATCH_INSTALL_WEIGHTS_DIR ${CMAKE_INSTALL_DATADIR}/cgmatch/weights)
# The build tree mirrors the installed layout, so the weights search path finds the
# shipped weights from build/plugin/cgmatch and build/python/ too.
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/cgmatch)
if(NOT EXISTS ${CMAKE_BINARY_DIR}/share/cgmatch/weights)
  file(CREATE_LINK ${PROJECT_SOURCE_DIR}/weights ${CMAKE_BINARY_DIR}/share/cgmatch/weights SYMBOLIC)
endif()
install(FILES weights/cgmatch_tiny.safetensors weights/cgmatch_tiny_lite.safetensors
  DESTINATION ${CGMATCH_INSTALL_WEIGHTS_DIR})
install(DIRECTORY db_io matcher localization DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cgmatch
  FILES_MATCHING PATTERN "*.h"
  PATTERN "training" EXCLUDE PATTERN "testing.h" EXCLUDE PATTERN "fuzzing.h" EXCLUDE)
install(FILES plugin/pipeline.h plugin/reconstruct.h plugin/covisibility_step.h plugin/evaluation.h plugin/weights_search.h plugin/network_match_source.h plugin/image_loading.h
  plugin/new_database_guard.h plugin/retrieval_step.h plugin/step.h plugin/mpi_match.h plugin/refinement_evidence.h
  plugin/import_step.h plugin/match_pair_step.h plugin/database_step.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cgmatch/plugin)
if(CGMATCH_WITH_TORCH AND CGMATCH_WITH_COLMAP)
  set(CGMATCH_EXPORTED cgmatch_atomic_file cgmatch_db_io cgmatch_safetensors cgmatch_image_rotation cgmatch_patch_refinement cgmatch_covisibility cgmatch_local_scale cgmatch_image_warp cgmatch_winograd cgmatch_global_descriptor
      cgmatch_matcher_config cgmatch_rendering cgmatch_matcher cgmatch_localization cgmatch_synthetic cgmatch_evaluation cgmatch_colmap cgmatch_plugin)
  foreach(target ${CGMATCH_EXPORTED})
    string(REPLACE "cgmatch_" "" short ${target})
    set_target_properties(${target} PROPERTIES EXPORT_NAME ${short})
  endforeach()
  install(TARGETS ${CGMATCH_EXPORTED} EXPORT cgmatchTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cgmatch)
  install(EXPORT cgmatchTargets NAMESPACE cgmatch:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cgmatch)
  configure_package_config_file(plugin/cgmatchConfig.cmake.in ${CMAKE_BINARY_DIR}/cgmatchConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cgmatch PATH_VARS CGMATCH_INSTALL_WEIGHTS_DIR)
  write_basic_package_version_file(${CMAKE_BINARY_DIR}/cgmatchConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_BINARY_DIR}/cgmatchConfig.cmake ${CMAKE_BINARY_DIR}/cgmatchConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/cgmatch)
  install(TARGETS cgmatch RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  # Debian's python3 looks in <prefix>/lib/python3.X/dist-packages (for /usr/local).
  set(CGMATCH_PYTHON_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages)
  install(TARGETS cgmatch_python LIBRARY DESTINATION ${CGMATCH_PYTHON_DIR})
  install(FILES plugin/python/cgmatch_hloc.py DESTINATION ${CGMATCH_PYTHON_DIR})
endif()

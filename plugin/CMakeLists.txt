# plugin: the public surface. cgmatch_plugin is the pipeline as library calls (pipeline.h:
# match images into a database, localize queries) over the rooms; the `cgmatch` command line
# parses flags into its Options and prints; the Python module binds it.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(cgmatch_plugin STATIC
  covisibility_step.cc
  database_step.cc
  evaluation.cc
  image_loading.cc
  import_step.cc
  match_pair_step.cc
  network_match_source.cc
  pipeline.cc
  reconstruct.cc
  refinement_evidence.cc
  retrieval_step.cc
  step.cc
  weights_search.cc
)
target_include_directories(cgmatch_plugin PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
find_package(Eigen3 REQUIRED NO_MODULE)
target_link_libraries(cgmatch_plugin PUBLIC cgmatch_localization cgmatch_evaluation cgmatch_synthetic cgmatch_matcher PRIVATE ${OpenCV_LIBS} ${CMAKE_DL_LIBS} Eigen3::Eigen)

add_executable(plugin_tests covisibility_step_test.cc evaluation_test.cc network_match_source_test.cc)
target_link_libraries(plugin_tests PRIVATE cgmatch_plugin cgmatch_training ${OpenCV_LIBS} GTest::gtest_main)
gtest_discover_tests(plugin_tests PROPERTIES LABELS "unit;torch" DISCOVERY_TIMEOUT 60)

# `mpirun -np N cgmatch match` (plugin/mpi_match.h): the ranks' side of the pipeline.
add_library(cgmatch_mpi STATIC mpi_match.cc)
target_link_libraries(cgmatch_mpi PUBLIC cgmatch_plugin)
if(CGMATCH_WITH_MPI)
  target_link_libraries(cgmatch_mpi PRIVATE MPI::MPI_C)
  # OMPI_SKIP_MPICXX: the C API only (mpi.h would pull in the deprecated C++ bindings).
  target_compile_definitions(cgmatch_mpi PRIVATE CGMATCH_WITH_MPI OMPI_SKIP_MPICXX MPICH_SKIP_MPICXX)
endif()

# The cgmatch command line (cli/): flags -> Options -> the library calls above -> printed results.
add_subdirectory(cli)

# The Python module `cgmatch` (pybind11 from Debian's pybind11-dev), built into
# build/python/ and tested with Debian's python3 (NumPy, PyTorch and h5py are Debian's).
find_package(pybind11 CONFIG REQUIRED)
# NO_EXTRAS: no link-time optimization (a minute of serial LTO on 2 cores, for a thin binding).
pybind11_add_module(cgmatch_python NO_EXTRAS python/cgmatch_python.cc)
set_target_properties(cgmatch_python PROPERTIES OUTPUT_NAME cgmatch LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(cgmatch_python PRIVATE cgmatch_plugin)
foreach(test cgmatch_python cgmatch_hloc hloc_quantization)
  add_test(NAME python.${test}
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -rs -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/${test}_test.py)
  set_tests_properties(python.${test} PROPERTIES LABELS "integration_slow"
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python:${CMAKE_CURRENT_SOURCE_DIR}/python;CGMATCH_BIN=$<TARGET_FILE:cgmatch>")
endforeach()
# hloc itself is the user's (CGMATCH_HLOC_DIR or an installed hloc): without it the test
# module skips with one line, and ctest reports the test as skipped, not passed.
set_tests_properties(python.cgmatch_hloc PROPERTIES SKIP_REGULAR_EXPRESSION "hloc not found")

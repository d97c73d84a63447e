# Integration tests: the real `cgmatch` and `colmap` binaries on real data from
# ../shared/data (skipped with a message when it is absent).
# The label "integration_slow" marks the tests that take tens of seconds each (the network on
# real pairs, crash soaks, SfM, retrieval, the Python suites): `ctest -L slow` runs just them,
# `ctest -LE slow` the rest; `-L integration` matches both (ctest labels are regular expressions).
add_executable(integration_tests
  cli_failure_test.cc
  colmap4_interop_test.cc
  colmap_interop_test.cc
  hostile_input_test.cc
  localize_command_test.cc
  output_targets_test.cc
  sfm_commands_test.cc
)
add_executable(slow_integration_tests
  crash_soak_test.cc
  evaluate_commands_test.cc
  match_command_test.cc
  reconstruct_command_test.cc
)
foreach(target integration_tests slow_integration_tests)
  target_link_libraries(${target} PRIVATE cgmatch_evaluation cgmatch_synthetic GTest::gtest_main)
  target_compile_definitions(${target} PRIVATE
    CGMATCH_BIN="$<TARGET_FILE:cgmatch>"
    CGMATCH_KILLABLE_BIN="$<TARGET_FILE:cgmatch_killable>"
    CGMATCH_DEFAULT_SHARED_DATA="${CGMATCH_DEFAULT_SHARED_DATA}"
    CGMATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  add_dependencies(${target} cgmatch cgmatch_killable)
endforeach()
if(CGMATCH_WITH_MPI)
  # mpirun over the real binary: the ranks' database is the single process's.
  target_sources(slow_integration_tests PRIVATE mpi_match_test.cc)
  target_compile_definitions(slow_integration_tests PRIVATE CGMATCH_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()

# `cgmatch` that SIGKILLs itself at an exact point of a run (killable_main.cc), for the
# crash-and-resume tests.
add_executable(cgmatch_killable killable_main.cc)
target_link_libraries(cgmatch_killable PRIVATE cgmatch_cli)
gtest_discover_tests(integration_tests PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)
gtest_discover_tests(slow_integration_tests PROPERTIES LABELS "integration_slow" DISCOVERY_TIMEOUT 60)

# The benchmarks through the library, with the network (torch): asserted on result structs.
add_executable(evaluation_tests evaluation_test.cc)
target_link_libraries(evaluation_tests PRIVATE cgmatch_plugin GTest::gtest_main)
target_compile_definitions(evaluation_tests PRIVATE
  CGMATCH_BIN="$<TARGET_FILE:cgmatch>"
  CGMATCH_DEFAULT_SHARED_DATA="${CGMATCH_DEFAULT_SHARED_DATA}"
  CGMATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(evaluation_tests PROPERTIES LABELS "integration_slow" DISCOVERY_TIMEOUT 60)

# Retrieval on real images: the library's result structs and the real binary (store, hloc file, kills).
add_executable(retrieval_tests retrieval_test.cc)
target_link_libraries(retrieval_tests PRIVATE cgmatch_plugin GTest::gtest_main)
target_compile_definitions(retrieval_tests PRIVATE
  CGMATCH_BIN="$<TARGET_FILE:cgmatch>"
  CGMATCH_KILLABLE_BIN="$<TARGET_FILE:cgmatch_killable>"
  CGMATCH_DEFAULT_SHARED_DATA="${CGMATCH_DEFAULT_SHARED_DATA}"
  CGMATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(retrieval_tests cgmatch cgmatch_killable)
gtest_discover_tests(retrieval_tests PROPERTIES LABELS "integration_slow" DISCOVERY_TIMEOUT 60)

add_test(NAME ConvertEloftrCheckpoint
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/convert_ckpt_test.sh $<TARGET_FILE:cgmatch>
          ${CMAKE_SOURCE_DIR}/../shared/parity ${CMAKE_SOURCE_DIR})
set_tests_properties(ConvertEloftrCheckpoint PROPERTIES LABELS "integration" SKIP_REGULAR_EXPRESSION "SKIP:")

add_test(NAME InstallAndBuildAConsumer
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer_test.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(InstallAndBuildAConsumer PROPERTIES LABELS "integration")

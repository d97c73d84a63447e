# Integration tests: the real `cgmatch` and `colmap` binaries on real data from
# ../shared/data (skipped with a message when it is absent).
add_executable(integration_tests
  cli_failure_test.cc
  colmap_interop_test.cc
)
target_link_libraries(integration_tests PRIVATE cgmatch_localization GTest::gtest_main)
target_compile_definitions(integration_tests PRIVATE
  CGMATCH_BIN="$<TARGET_FILE:cgmatch>"
  CGMATCH_DEFAULT_SHARED_DATA="${CGMATCH_DEFAULT_SHARED_DATA}")
add_dependencies(integration_tests cgmatch)
gtest_discover_tests(integration_tests PROPERTIES LABELS "integration" DISCOVERY_TIMEOUT 60)

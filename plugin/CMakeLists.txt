# plugin: the `cgmatch` command line. It wires the rooms together and holds no algorithms.
add_executable(cgmatch
  blas_info.cc
  database_commands.cc
  example_command.cc
  export_hloc_command.cc
  import_matches_command.cc
  main.cc
  pairs_command.cc
  progress_bar.cc
  version_command.cc
)
target_compile_definitions(cgmatch PRIVATE CGMATCH_VERSION="${PROJECT_VERSION}")
target_link_libraries(cgmatch PRIVATE cgmatch_localization ${CMAKE_DL_LIBS})

# The command line as a library (RunCommandLine, plugin/cli/cli_main.h): `cgmatch` is its main,
# and so is the crash tests' executable (tests/killable_main.cc). Thin callers of cgmatch_plugin:
# CLI11 flags into Options, the step, the results printed.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(cgmatch_cli STATIC
  bench_command.cc
  bench_job_command.cc
  cpu_kernels.cc
  cli_main.cc
  curve_plot.cc
  image_output.cc
  database_commands.cc
  demo_command.cc
  evaluate_command.cc
  example_command.cc
  finite_numbers.cc
  export_hloc_command.cc
  import_matches_command.cc
  localize_command.cc
  match_commands.cc
  pairs_command.cc
  pairs_retrieval_command.cc
  reconstruct_command.cc
  progress_bar.cc
  sfm_commands.cc
  train_command.cc
  training_plot.cc
  version_command.cc
  visualization.cc
)
target_compile_definitions(cgmatch_cli PRIVATE CGMATCH_VERSION="${PROJECT_VERSION}")
target_link_libraries(cgmatch_cli PUBLIC cgmatch_plugin cgmatch_training PRIVATE cgmatch_mpi ${OpenCV_LIBS} ${CMAKE_DL_LIBS})

add_executable(cgmatch main.cc)
target_link_libraries(cgmatch PRIVATE cgmatch_cli)
# Where it always was, build/plugin/cgmatch: the weights search path (plugin/weights_search.h)
# finds the shipped weights from there, and the scripts and docs name that path.
set_target_properties(cgmatch PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/plugin)

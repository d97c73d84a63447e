# plugin: the `cgmatch` command line. It wires the rooms together and holds no algorithms.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_executable(cgmatch
  bench_command.cc
  blas_info.cc
  curve_plot.cc
  database_commands.cc
  demo_command.cc
  evaluate_command.cc
  evaluate_warps_command.cc
  example_command.cc
  export_hloc_command.cc
  homography_benchmark.cc
  image_loading.cc
  import_matches_command.cc
  localize_command.cc
  main.cc
  match_commands.cc
  network_match_source.cc
  pairs_command.cc
  progress_bar.cc
  sfm_commands.cc
  train_command.cc
  training_plot.cc
  version_command.cc
  visualization.cc
)
target_compile_definitions(cgmatch PRIVATE CGMATCH_VERSION="${PROJECT_VERSION}"
  CGMATCH_WEIGHTS_DIR="${PROJECT_SOURCE_DIR}/weights")
target_link_libraries(cgmatch PRIVATE cgmatch_localization cgmatch_training ${OpenCV_LIBS} ${CMAKE_DL_LIBS})

# localization: everything that calls the COLMAP library (image reading through COLMAP's
# Bitmap, reference models, verification, triangulation, mapping, localization, retrieval by
# vocabulary tree); evaluation/ (the metrics and benchmarks of `cgmatch evaluate`) and
# synthetic/ (generated scenes and jobs) are libraries of their own above it.
find_package(COLMAP 3.8 REQUIRED PATHS ${CGMATCH_COLMAP_PREFIX}/share/colmap NO_DEFAULT_PATH)
find_package(OpenMP REQUIRED)

# COLMAP's config exports variables only; wrap them in a target so that only the code
# that links COLMAP sees its include paths.
add_library(cgmatch_colmap INTERFACE)
target_include_directories(cgmatch_colmap SYSTEM INTERFACE ${COLMAP_INCLUDE_DIRS})
target_link_directories(cgmatch_colmap INTERFACE ${COLMAP_LINK_DIRS})
target_link_libraries(cgmatch_colmap INTERFACE ${COLMAP_LIBRARIES} OpenMP::OpenMP_CXX)
target_compile_definitions(cgmatch_colmap INTERFACE OPENMP_ENABLED)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d)
# The COLMAP glue: image files, reference models, verify / triangulate / map, the query
# localizer and its log, the vocabulary-tree retrieval.
add_library(cgmatch_localization STATIC
  colmap_logging.cc
  epipolar_evidence.cc
  image_files.cc
  keypoint_index.cc
  localization_log.cc
  query_localizer.cc
  reference_model.cc
  sfm.cc
  vocab_tree_retrieval.cc
)
target_link_libraries(cgmatch_localization PUBLIC cgmatch_db_io cgmatch_colmap PRIVATE ${OpenCV_LIBS})

# synthetic/: generated scenes with known poses (the example, the demo, the tests) and the
# synthetic large job of `bench-job`.
# Generated data with known geometry, torch-free: matches of a posed model, the large job of
# bench-job, the demo scene and the indoor benchmark's rooms (rendered by matcher/rendering).
add_library(cgmatch_synthetic STATIC
  synthetic/demo_scene.cc
  synthetic/indoor_benchmark.cc
  synthetic/synthetic_job.cc
  synthetic/synthetic_scene.cc
)
target_link_libraries(cgmatch_synthetic PUBLIC cgmatch_localization cgmatch_db_io cgmatch_rendering)

# evaluation/: the protocols and metrics of `cgmatch evaluate` (homography MMA and corner AUC,
# relative pose AUC, Aachen bins, SfM against GT after a similarity alignment), their
# benchmark sets (the generated homographies) and the OpenCV SIFT baseline.
# The generated homography sets render with the training's anti-aliased warp; the SIFT baseline
# reuses the network's patch refinement (torch-free) as a control.
add_library(cgmatch_evaluation STATIC
  evaluation/benchmarks.cc
  evaluation/generated_homographies.cc
  evaluation/homography_evaluation.cc
  evaluation/localization_evaluation.cc
  evaluation/model_alignment.cc
  evaluation/relative_pose_evaluation.cc
  evaluation/sift_baseline.cc
)
target_link_libraries(cgmatch_evaluation PUBLIC cgmatch_localization cgmatch_patch_refinement
  PRIVATE cgmatch_image_warp ${OpenCV_LIBS})

add_executable(localization_tests
  colmap_logging_test.cc
  epipolar_evidence_test.cc
  image_files_test.cc
  keypoint_index_test.cc
  localization_log_test.cc
  query_localizer_test.cc
  reference_model_test.cc
  evaluation/benchmarks_test.cc
  evaluation/generated_homographies_test.cc
  evaluation/homography_evaluation_test.cc
  evaluation/localization_evaluation_test.cc
  evaluation/model_alignment_test.cc
  evaluation/relative_pose_evaluation_test.cc
  evaluation/sift_baseline_test.cc
  synthetic/indoor_benchmark_test.cc
  synthetic/synthetic_job_test.cc
)
target_link_libraries(localization_tests PRIVATE cgmatch_evaluation cgmatch_synthetic ${OpenCV_LIBS} GTest::gtest_main)
gtest_discover_tests(localization_tests PROPERTIES LABELS "unit")

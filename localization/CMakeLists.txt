# localization: everything that calls the COLMAP library (image reading through COLMAP's
# Bitmap, reference models, verification, triangulation, mapping, localization) and the
# evaluation (metrics and the benchmarks of `cgmatch evaluate`, benchmarks.h).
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
add_library(cgmatch_localization STATIC
  benchmarks.cc
  generated_homographies.cc
  colmap_logging.cc
  epipolar_evidence.cc
  homography_evaluation.cc
  image_files.cc
  keypoint_index.cc
  localization_evaluation.cc
  localization_log.cc
  model_alignment.cc
  query_localizer.cc
  reference_model.cc
  relative_pose_evaluation.cc
  sfm.cc
  sift_baseline.cc
  synthetic_job.cc
  synthetic_scene.cc
  vocab_tree_retrieval.cc
)
# The generated homography benchmark renders with the training's anti-aliased warp.
# The SIFT baseline reuses the network's patch refinement (torch-free) as a control.
target_link_libraries(cgmatch_localization PUBLIC cgmatch_db_io cgmatch_colmap cgmatch_patch_refinement PRIVATE cgmatch_image_warp ${OpenCV_LIBS})

add_executable(localization_tests
  benchmarks_test.cc
  generated_homographies_test.cc
  colmap_logging_test.cc
  epipolar_evidence_test.cc
  homography_evaluation_test.cc
  image_files_test.cc
  keypoint_index_test.cc
  localization_evaluation_test.cc
  localization_log_test.cc
  model_alignment_test.cc
  query_localizer_test.cc
  reference_model_test.cc
  relative_pose_evaluation_test.cc
  sift_baseline_test.cc
  synthetic_job_test.cc
)
target_link_libraries(localization_tests PRIVATE cgmatch_localization ${OpenCV_LIBS} GTest::gtest_main)
gtest_discover_tests(localization_tests PROPERTIES LABELS "unit")

# db_io: COLMAP databases, hloc files, pair lists and quantization. SQLite and HDF5 only:
# no libtorch, no COLMAP library.
# How every output file is written (atomic_file.h): plain C++, shared with matcher/'s
# safetensors writer.
add_library(cgmatch_atomic_file STATIC atomic_file.cc)
target_include_directories(cgmatch_atomic_file PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)

add_library(cgmatch_db_io STATIC
  blob.cc
  camera_models.cc
  centroid_quantizer.cc
  colmap_database.cc
  colmap_model_files.cc
  database_summary.cc
  hloc_export.cc
  hloc_files.cc
  hloc_import.cc
  keypoint_refinement.cc
  match_import_job.cc
  pair_order.cc
  pairs.cc
  covisibility_scores.cc
  global_descriptor_store.cc
  retrieval_pairs.cc
  quantizer.cc
  query_list.cc
  raw_matches_text.cc
  scipy_kdtree.cc
  side_tables.cc
  sqlite_handle.cc
)
# hloc's float32 steps must round after every operation, as NumPy does: no fused multiply-add
# even where a -march flag would allow it.
set_source_files_properties(quantizer.cc scipy_kdtree.cc PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
target_include_directories(cgmatch_db_io PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_include_directories(cgmatch_db_io PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(cgmatch_db_io PUBLIC cgmatch_atomic_file SQLite::SQLite3 PRIVATE ${HDF5_C_LIBRARIES})

add_executable(db_io_tests
  atomic_file_test.cc
  blob_test.cc
  camera_models_test.cc
  centroid_quantizer_test.cc
  colmap_database_test.cc
  colmap_model_files_test.cc
  fnv1a_test.cc
  covisibility_scores_test.cc
  hloc_files_test.cc
  hloc_import_test.cc
  keypoint_refinement_test.cc
  match_import_job_test.cc
  pair_order_test.cc
  pairs_test.cc
  retrieval_pairs_test.cc
  global_descriptor_store_test.cc
  parsers_fuzz_test.cc
  quantizer_test.cc
  query_list_test.cc
  raw_matches_text_test.cc
)
target_link_libraries(db_io_tests PRIVATE cgmatch_db_io GTest::gtest_main)
target_include_directories(db_io_tests PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(db_io_tests PRIVATE ${HDF5_C_LIBRARIES})
target_compile_definitions(db_io_tests PRIVATE
  CGMATCH_DEFAULT_SHARED_DATA="${CGMATCH_DEFAULT_SHARED_DATA}"
  CGMATCH_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/tests/fuzz_corpus")
gtest_discover_tests(db_io_tests PROPERTIES LABELS "unit")

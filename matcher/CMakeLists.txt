# matcher: the network, depending on libtorch alone (set Torch_DIR to build against
# another libtorch, e.g. a CUDA one). Torch headers stay inside this folder.
# GLOBAL: the static library's link-only dependency on torch is resolved in plugin/.
find_package(Torch REQUIRED GLOBAL)
# oneDNN itself (the library libtorch's CPU convolutions already run on, Debian's libdnnl-dev):
# the inference path calls it directly for its Winograd kernels (onednn_conv.h).

# The safetensors format itself needs no torch: a small library the sanitizer job covers.
add_library(cgmatch_safetensors STATIC safetensors.cc)
target_include_directories(cgmatch_safetensors PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(cgmatch_safetensors PRIVATE cgmatch_atomic_file)

# Quarter-turn image rotations for rotation search: plain C++, covered by the sanitizer job.
add_library(cgmatch_image_rotation STATIC image_rotation.cc)
target_include_directories(cgmatch_image_rotation PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)

# Lucas–Kanade refinement of matches on the intensities: plain C++, covered by the sanitizer job.
add_library(cgmatch_patch_refinement STATIC patch_refinement.cc)
target_include_directories(cgmatch_patch_refinement PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)

# Local scale of a pair's matches, which decides the scale search: plain C++, covered by the sanitizer job.
add_library(cgmatch_local_scale STATIC local_scale.cc)
target_include_directories(cgmatch_local_scale PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)

# Winograd F(2x2, 3x3) convolutions for CPUs where oneDNN has no Winograd kernels (AVX2):
# plain C++ around oneDNN's sgemm, covered by the sanitizer job.
find_package(dnnl CONFIG REQUIRED)
find_package(OpenMP REQUIRED)
add_library(cgmatch_winograd STATIC winograd_f2x3.cc)
target_include_directories(cgmatch_winograd PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(cgmatch_winograd PRIVATE DNNL::dnnl OpenMP::OpenMP_CXX)

# Co-visibility statistics of confidence maps: plain C++, covered by the sanitizer job.
add_library(cgmatch_covisibility STATIC covisibility.cc)
target_include_directories(cgmatch_covisibility PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)

# Global descriptors for retrieval (VLAD, GeM) from the coarse features: Eigen only, covered by the sanitizer job.
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(cgmatch_global_descriptor STATIC global_descriptor.cc)
target_include_directories(cgmatch_global_descriptor PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(cgmatch_global_descriptor PRIVATE Eigen3::Eigen)

# The anti-aliased perspective warp of the training pairs and the generated benchmarks, and
# their grayscale photo I/O: OpenCV only.
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
add_library(cgmatch_image_warp STATIC image_warp.cc gray_images.cc)
target_include_directories(cgmatch_image_warp PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(cgmatch_image_warp PUBLIC ${OpenCV_LIBS})

# The network's configurations and their resolution from options and weights metadata:
# plain C++, covered by the sanitizer job.
add_library(cgmatch_matcher_config STATIC config.cc config_resolution.cc)
target_include_directories(cgmatch_matcher_config PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(cgmatch_matcher_config PUBLIC cgmatch_image_rotation)

add_library(cgmatch_matcher STATIC
  backbone.cc
  conv3x3.cc
  onednn_conv.cc
  coarse_matching.cc
  coarse_transformer.cc
  confidence.cc
  fine_matching.cc
  fine_preprocess.cc
  matcher.cc
  model.cc
  weights.cc
  winograd_choice.cc
)
# PRIVATE: dependents get the torch libraries at link time but never its headers.
target_link_libraries(cgmatch_matcher PUBLIC cgmatch_matcher_config cgmatch_safetensors cgmatch_image_rotation cgmatch_patch_refinement
  cgmatch_covisibility cgmatch_local_scale cgmatch_winograd cgmatch_global_descriptor PRIVATE ${TORCH_LIBRARIES} DNNL::dnnl)
target_include_directories(cgmatch_matcher PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_precompile_headers(cgmatch_matcher PRIVATE <torch/torch.h>)

# The generators of the training pairs, torch-free (OpenCV and Eigen): homography pairs of
# photos, the ray-caster of boxes and rooms, rendered pairs. The generated benchmarks and the
# demo scene (localization/synthetic) draw from them too.
find_package(Eigen3 REQUIRED NO_MODULE)
add_library(cgmatch_rendering STATIC
  rendering/homography_pairs.cc
  rendering/indoor_scenes.cc
  rendering/rendered_pairs.cc
  rendering/scene_renderer.cc
)
target_include_directories(cgmatch_rendering PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
target_link_libraries(cgmatch_rendering PUBLIC cgmatch_image_warp ${OpenCV_LIBS} Eigen3::Eigen)

# Training: the losses, the supervision and the loop, on libtorch.
add_library(cgmatch_training STATIC
  training/losses.cc
  training/partial_training.cc
  training/supervision.cc
  training/trainer.cc
)
target_link_libraries(cgmatch_training PUBLIC cgmatch_matcher cgmatch_rendering ${TORCH_LIBRARIES} ${OpenCV_LIBS} Eigen3::Eigen)
target_include_directories(cgmatch_training PUBLIC ${PROJECT_SOURCE_DIR})
target_precompile_headers(cgmatch_training REUSE_FROM cgmatch_matcher)

add_executable(safetensors_tests safetensors_test.cc safetensors_fuzz_test.cc)
target_link_libraries(safetensors_tests PRIVATE cgmatch_safetensors GTest::gtest_main)
target_compile_definitions(safetensors_tests PRIVATE CGMATCH_FUZZ_CORPUS="${PROJECT_SOURCE_DIR}/tests/fuzz_corpus")
gtest_discover_tests(safetensors_tests PROPERTIES LABELS "unit")

add_executable(image_rotation_tests image_rotation_test.cc)
target_link_libraries(image_rotation_tests PRIVATE cgmatch_image_rotation GTest::gtest_main)
gtest_discover_tests(image_rotation_tests PROPERTIES LABELS "unit")

add_executable(patch_refinement_tests patch_refinement_test.cc)
target_link_libraries(patch_refinement_tests PRIVATE cgmatch_patch_refinement GTest::gtest_main)
gtest_discover_tests(patch_refinement_tests PROPERTIES LABELS "unit")

add_executable(local_scale_tests local_scale_test.cc)
target_link_libraries(local_scale_tests PRIVATE cgmatch_local_scale GTest::gtest_main)
gtest_discover_tests(local_scale_tests PROPERTIES LABELS "unit")

add_executable(winograd_tests winograd_f2x3_test.cc)
target_link_libraries(winograd_tests PRIVATE cgmatch_winograd GTest::gtest_main)
gtest_discover_tests(winograd_tests PROPERTIES LABELS "unit")

add_executable(matcher_config_tests config_resolution_test.cc)
target_link_libraries(matcher_config_tests PRIVATE cgmatch_matcher_config GTest::gtest_main)
gtest_discover_tests(matcher_config_tests PROPERTIES LABELS "unit")

add_executable(global_descriptor_tests global_descriptor_test.cc)
target_link_libraries(global_descriptor_tests PRIVATE cgmatch_global_descriptor GTest::gtest_main)
gtest_discover_tests(global_descriptor_tests PROPERTIES LABELS "unit")

add_executable(covisibility_tests covisibility_test.cc)
target_link_libraries(covisibility_tests PRIVATE cgmatch_covisibility GTest::gtest_main)
gtest_discover_tests(covisibility_tests PROPERTIES LABELS "unit")

add_executable(matcher_tests
  matcher_test.cc
  model_test.cc
  onednn_conv_test.cc
  parity_test.cc
  training/scene_renderer_test.cc
  training/training_test.cc
)
target_link_libraries(matcher_tests PRIVATE cgmatch_training GTest::gtest_main DNNL::dnnl)
target_compile_definitions(matcher_tests PRIVATE CGMATCH_DEFAULT_SHARED_DATA="${CGMATCH_DEFAULT_SHARED_DATA}")
# Its own header: an executable compiles as PIE, the library (and so its header) as PIC.
target_precompile_headers(matcher_tests PRIVATE <torch/torch.h>)
target_compile_definitions(matcher_tests PRIVATE
  CGMATCH_DEFAULT_SHARED_PARITY="${CMAKE_SOURCE_DIR}/../shared/parity"
  CGMATCH_WEIGHTS_DIR="${PROJECT_SOURCE_DIR}/weights")
gtest_discover_tests(matcher_tests PROPERTIES LABELS "unit;torch" DISCOVERY_TIMEOUT 120)

# The network's unit tests again with oneDNN limited to AVX2 kernels, as on an x86-64 CPU
# without AVX-512 (its convolutions then sum in another order, and without Winograd): CI checks
# both on one machine.
add_test(NAME MatcherTestsWithAvx2Kernels COMMAND matcher_tests --gtest_filter=EloftrParity.*:Model.*:Backbone.*:CoarseMatching.*:FineMatching.*:FinePreprocess.*:OnednnConv.*:Matcher*)
set_tests_properties(MatcherTestsWithAvx2Kernels PROPERTIES LABELS "unit;torch"
  ENVIRONMENT "ONEDNN_MAX_CPU_ISA=AVX2;DNNL_MAX_CPU_ISA=AVX2")
# Parity and the conv paths again on the two other Winograd choices (onednn_conv.h): oneDNN's
# F(4x4, 3x3) (where the CPU has it) and none (libtorch's direct convolutions).
add_test(NAME MatcherTestsWithOnednnWinograd COMMAND matcher_tests --gtest_filter=EloftrParity.*:Backbone.*:FinePreprocess.*:Matcher.CachedFeaturesGiveTheSameMatches)
set_tests_properties(MatcherTestsWithOnednnWinograd PROPERTIES LABELS "unit;torch" ENVIRONMENT "CGMATCH_WINOGRAD=onednn")
add_test(NAME MatcherTestsWithoutWinograd COMMAND matcher_tests --gtest_filter=EloftrParity.*:Backbone.*:FinePreprocess.*:Matcher.CachedFeaturesGiveTheSameMatches)
set_tests_properties(MatcherTestsWithoutWinograd PROPERTIES LABELS "unit;torch" ENVIRONMENT "CGMATCH_WINOGRAD=0")

# weights/ holds only the shipped files; SHA256SUMS pins their bytes.
add_test(NAME WeightsMatchTheirChecksums COMMAND sha256sum --check --strict SHA256SUMS
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}/weights)
set_tests_properties(WeightsMatchTheirChecksums PROPERTIES LABELS "unit")

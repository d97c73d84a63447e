// The benchmarks of `cgmatch evaluate`, each from its data on disk to a result struct that the
// command prints and tests assert on: homography sequences, relative pose on posed pairs,
// sub-pixel accuracy on known warps, Aachen-style localization, and SfM models against ground
// truth. The matcher under evaluation is a function (the network, SIFT: plugin/evaluation.h),
// so the protocols here need no torch and are tested with exact matches.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "db_io/pairs.h"
#include "db_io/points.h"
#include "localization/evaluation/generated_homographies.h"
#include "localization/evaluation/homography_evaluation.h"
#include "localization/evaluation/localization_evaluation.h"
#include "localization/evaluation/model_alignment.h"
#include "localization/evaluation/relative_pose_evaluation.h"
#include "localization/sfm.h"

namespace cgmatch {

// The matches between two image files, in COLMAP pixels of the files.
using ImagePairMatcher = std::function<std::vector<PointMatch>(const std::string& image0, const std::string& image1)>;

// Oxford layout (img1.png.., H1to2p..): img1 against every later image; or a generated
// dataset (homographies.txt, generated_homographies.h): its pairs in the file's order.
struct HomographyBenchmark {
  std::vector<std::string> labels;          // "1-k" (Oxford) or the pair's stem ("pair_007").
  std::vector<int> image_indices;           // Oxford: k of each pair 1-k; empty for a generated set.
  std::vector<GeneratedHomographyPair> generated;  // A generated set: each pair's parameters.
  std::vector<HomographyPairResult> pairs;  // Same order.
  std::vector<double> mean_mma;             // Per HomographyEvalOptions::mma_thresholds.
  std::vector<double> corner_auc;           // Per HomographyEvalOptions::auc_thresholds.
};

// Throws naming the folder when it is neither an Oxford sequence (img1.png, img2.png) nor a
// generated set (homographies.txt, which is then parsed).
void CheckHomographyDataset(const std::string& dataset);
HomographyBenchmark EvaluateHomographySequence(const std::string& dataset, const ImagePairMatcher& match,
                                               const HomographyEvalOptions& options = {});

// ELoFTR's relative-pose protocol on the pairs of a posed COLMAP model.
struct PoseBenchmarkOptions {
  std::string model_path;  // Ground-truth poses.
  std::string image_path;  // Its images.
  std::string pairs_path;  // Empty: every pair within max_view_angle.
  double max_view_angle = 45;
  // Each pair's matches under this many RANSAC sample orders (seeds 1..N); 1: the matcher's
  // own order (seed 0), ELoFTR's protocol.
  int ransac_repeats = 1;
  // The longest side the matcher worked at (0: the originals): ELoFTR's 0.5 px threshold is in
  // pixels of the matching resolution, i.e. more pixels of the originals.
  int resize_max = 0;
  RelativePoseEvalOptions pose;
  void Check() const;
};

struct PosePairResult {
  ImagePair pair;
  RelativePoseResult result;  // Under the first order.
};

struct PoseBenchmark {
  std::vector<PosePairResult> pairs;
  std::vector<std::vector<double>> auc_per_order;  // [order][threshold], orders as ransac_repeats.
  std::vector<double> mean_auc;                    // Per threshold, over the orders.
  std::vector<double> sd_auc;                      // Sample standard deviation (0 with one order).
  double mean_precision = 0;                       // Over the pairs, first order.
};

// on_pair (optional) sees each pair's result as soon as it is measured.
PoseBenchmark EvaluatePosePairs(const PoseBenchmarkOptions& options, const ImagePairMatcher& match,
                                const std::function<void(const PosePairResult&)>& on_pair = {});

// Known affine warps of one photo (sub-pixel shifts, a rotation, a scaling): how precisely the
// matches are localised where the ground truth is exact.
struct WarpResult {
  std::string name;
  HomographyPairResult accuracy;  // MMA at WarpsBenchmark::mma_thresholds.
  // Median distance of the second points from the whole-pixel grid (the network's stage 1
  // puts them on it; how far stage 2 moves them says whether it refines at all).
  double median_off_grid = 0;
  // Median signed error per axis of the matches within 2 px: random error averages out of it,
  // a convention slip does not. nan when no match is that close.
  double bias_x = 0, bias_y = 0;
};

struct WarpsBenchmark {
  int width = 0, height = 0;
  std::vector<double> mma_thresholds;  // 0.25, 0.5, 1, 2 px.
  std::vector<WarpResult> warps;
  double mean_mma_half_pixel = 0;  // Mean MMA@0.5 over the warps.
};

// The warped images are written to keep_dir (kept), or to a temporary folder (removed).
// Throws naming the image when it cannot be read.
WarpsBenchmark EvaluateWarps(const std::string& image_path, const ImagePairMatcher& match,
                             const std::string& keep_dir = "");

// Aachen-style: estimated poses against ground truth, per subset.
struct LocalizationBenchmarkOptions {
  std::string poses_path;    // name qw qx qy qz tx ty tz
  std::string gt_path;       // A COLMAP model folder or a pose file.
  std::string queries_path;  // Optional: subset "all".
  std::vector<std::string> subsets;  // NAME=list.txt
  std::string thresholds;            // "metres,degrees;..." (empty: Aachen's).
};
std::vector<SubsetEvaluation> EvaluateLocalizationFiles(const LocalizationBenchmarkOptions& options);

// An SfM model against a ground-truth model: its statistics and the errors after similarity
// alignment (COLMAP's).
struct ModelBenchmark {
  ModelStats stats;
  ModelAlignment alignment;
};
ModelBenchmark EvaluateModel(const std::string& model_path, const std::string& gt_path);

}  // namespace cgmatch

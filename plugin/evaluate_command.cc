#include <cstdio>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "localization/homography_evaluation.h"
#include "localization/localization_evaluation.h"
#include "localization/model_alignment.h"
#include "localization/sfm.h"
#include "localization/relative_pose_evaluation.h"
#include "plugin/commands.h"
#include "plugin/curve_plot.h"
#include "plugin/evaluation_methods.h"
#include "plugin/homography_benchmark.h"
#include "plugin/image_loading.h"
#include "plugin/matcher_flags.h"
#include "plugin/network_match_source.h"

namespace cgmatch {
namespace {

struct HomographyFlags {
  std::string dataset;
  std::string method = "cgmatch";
  std::string plot;
  MatcherOptions matcher;
};

void EvaluateHomography(const HomographyFlags& flags) {
  const std::unique_ptr<Matcher> matcher = MatcherForMethod(flags.method, flags.matcher);
  const SiftOptions sift = SiftOptionsFromFlags(flags.matcher);
  const HomographyEvalOptions options;
  const HomographyBenchmark b = RunHomographyBenchmark(flags.dataset, matcher.get(), options, sift);
  std::printf("%s on %s\n%-6s %8s %7s %7s %7s %7s %12s\n", MethodName(matcher, sift).c_str(),
              flags.dataset.c_str(), "pair", "matches", "MMA@1", "MMA@3", "MMA@5", "MMA@10", "corner err");
  for (size_t i = 0; i < b.pairs.size(); ++i) {
    const HomographyPairResult& r = b.pairs[i];
    std::printf("1-%-4d %8zu %7.3f %7.3f %7.3f %7.3f %12.2f\n", b.image_indices[i], r.num_matches, r.mma[0], r.mma[2],
                r.mma[4], r.mma[9], r.corner_error);
  }
  const std::vector<double>& mma = b.mean_mma;
  std::printf("mean   MMA@1 %.3f  MMA@3 %.3f  MMA@5 %.3f  MMA@10 %.3f | corner AUC@3 %.3f  @5 %.3f  @10 %.3f\n",
              mma[0], mma[2], mma[4], mma[9], b.corner_auc[0], b.corner_auc[1], b.corner_auc[2]);
  if (!flags.plot.empty()) {
    WriteCurvePlot(flags.plot, {Curve{MethodName(matcher, sift), options.mma_thresholds, mma}},
                   {"MMA on " + std::filesystem::path(flags.dataset).filename().string(), "threshold (px)", "MMA"});
    std::printf("plot: %s\n", flags.plot.c_str());
  }
}

struct PairsFlags {
  std::string model_path, image_path, pairs_path, method = "cgmatch", plot;
  double max_view_angle = 45;
  int ransac_repeats = 1;
  RelativePoseEvalOptions options;
  MatcherOptions matcher;
};

std::vector<PointMatch> NetworkMatches(MatchSource& source, const ImagePair& pair) {
  std::vector<PointMatch> matches;
  for (const auto& m : source.Load(pair)) matches.push_back({m.x0, m.y0, m.x1, m.y1});
  return matches;
}

std::vector<PointMatch> SiftMatchesColmap(const std::string& root, const ImagePair& pair, const SiftOptions& sift) {
  namespace fs = std::filesystem;
  auto matches = SiftMatches((fs::path(root) / pair.name0).string(), (fs::path(root) / pair.name1).string(), sift);
  for (auto& m : matches) m = {m.x0 + 0.5, m.y0 + 0.5, m.x1 + 0.5, m.y1 + 0.5};  // OpenCV -> COLMAP pixels.
  return matches;
}

double DownscaleFactor(const Camera& camera, int resize_max) {
  const double longest = static_cast<double>(std::max(camera.width, camera.height));
  return resize_max > 0 && longest > resize_max ? longest / resize_max : 1.0;
}

void EvaluatePairs(const PairsFlags& flags) {
  flags.options.Check();
  const auto images = ReadPosedImages(flags.model_path);
  std::map<std::string, const PosedImage*> by_name;
  std::set<std::string> names;
  for (const auto& image : images) by_name[image.name] = &image, names.insert(image.name);
  const auto pairs =
      flags.pairs_path.empty() ? OverlappingPairs(images, flags.max_view_angle) : ReadPairsFile(flags.pairs_path, names);
  if (pairs.empty()) throw std::runtime_error(flags.model_path + ": no pairs to evaluate");
  const std::unique_ptr<Matcher> matcher = MatcherForMethod(flags.method, flags.matcher);
  const SiftOptions sift = SiftOptionsFromFlags(flags.matcher);
  std::unique_ptr<NetworkMatchSource> source;
  if (matcher) source = std::make_unique<NetworkMatchSource>(*matcher, flags.image_path, size_t{4} << 30);
  std::printf("%s on %zu pairs of %s\n%-24s %8s %8s %9s %8s %8s\n", MethodName(matcher, sift).c_str(), pairs.size(),
              flags.model_path.c_str(), "pair", "matches", "inliers", "precision", "R err", "t err");
  // errors[r][k]: pair k under RANSAC order seed r + 1 (seed 0, the given order, alone when
  // --ransac_repeats is 1).
  const int repeats = flags.ransac_repeats;
  std::vector<std::vector<double>> errors(static_cast<size_t>(repeats));
  double precision = 0;
  for (const auto& pair : pairs) {
    const auto matches = source ? NetworkMatches(*source, pair)
                                : SiftMatchesColmap(flags.image_path, pair, sift);
    // ELoFTR evaluates on the resized images with their scaled intrinsics: its 0.5 px
    // threshold is 0.5 px of the matching resolution, i.e. more pixels of the originals.
    const PosedImage &image0 = *by_name.at(pair.name0), &image1 = *by_name.at(pair.name1);
    RelativePoseEvalOptions options = flags.options;
    options.ransac_threshold_px *= 0.5 * (DownscaleFactor(image0.camera, flags.matcher.resize_max) +
                                          DownscaleFactor(image1.camera, flags.matcher.resize_max));
    for (int rep = 0; rep < repeats; ++rep) {
      if (repeats > 1) options.ransac_order_seed = static_cast<unsigned>(rep + 1);
      const auto r = EvaluateRelativePose(matches, image0, image1, options);
      if (rep == 0) {
        std::printf("%-24s %8zu %8zu %9.3f %8.2f %8.2f\n", (pair.name0 + " " + pair.name1).c_str(), r.num_matches,
                    r.num_inliers, r.precision, r.rotation_error_deg, r.translation_error_deg);
        std::fflush(stdout);
        precision += r.precision;
      }
      errors[static_cast<size_t>(rep)].push_back(r.PoseError());
    }
  }
  std::vector<std::vector<double>> aucs;
  for (const auto& e : errors) aucs.push_back(ErrorAuc(e, flags.options.auc_thresholds));
  if (repeats > 1) {
    for (int rep = 0; rep < repeats; ++rep) {
      std::printf("order seed %d: pose AUC", rep + 1);
      for (size_t t = 0; t < aucs[rep].size(); ++t) std::printf("  @%g %.3f", flags.options.auc_thresholds[t], aucs[rep][t]);
      std::printf("\n");
    }
  }
  std::printf("pose AUC");
  for (size_t t = 0; t < flags.options.auc_thresholds.size(); ++t) {
    double mean = 0, sq = 0;
    for (const auto& a : aucs) mean += a[t] / repeats;
    for (const auto& a : aucs) sq += (a[t] - mean) * (a[t] - mean);
    std::printf("  @%g %.3f", flags.options.auc_thresholds[t], mean);
    if (repeats > 1) std::printf(" (sd %.3f)", std::sqrt(sq / (repeats - 1)));
  }
  std::printf(" | precision %.3f | %zu pairs%s\n", precision / static_cast<double>(pairs.size()), pairs.size(),
              repeats > 1 ? (" | mean of " + std::to_string(repeats) + " RANSAC orders").c_str() : "");
  if (!flags.plot.empty()) {
    Curve curve{MethodName(matcher, sift), {}, {}};
    std::vector<double> sorted = errors[0];
    std::sort(sorted.begin(), sorted.end());
    for (double threshold = 0; threshold <= flags.options.auc_thresholds.back(); threshold += 0.25) {
      curve.x.push_back(threshold);
      curve.y.push_back(static_cast<double>(std::upper_bound(sorted.begin(), sorted.end(), threshold) - sorted.begin()) /
                        static_cast<double>(sorted.size()));
    }
    WriteCurvePlot(flags.plot, {curve}, {"relative pose on " + flags.model_path, "pose error (deg)", "share of pairs"});
    std::printf("plot: %s\n", flags.plot.c_str());
  }
}

struct LocalizationFlags {
  std::string poses_path, gt_path, queries_path, thresholds;
  std::vector<std::string> subsets;
};

void EvaluateLocalizationCommand(const LocalizationFlags& flags) {
  LocalizationEvaluationOptions options;
  if (!flags.thresholds.empty()) options.thresholds = ParsePoseThresholds(flags.thresholds);
  std::vector<QuerySubset> subsets;
  if (!flags.queries_path.empty()) subsets.push_back({"all", ReadNameList(flags.queries_path)});
  for (const auto& spec : flags.subsets) {
    const auto eq = spec.find('=');
    if (eq == std::string::npos || eq == 0) throw std::invalid_argument("--subset '" + spec + "': expected NAME=list.txt");
    subsets.push_back({spec.substr(0, eq), ReadNameList(spec.substr(eq + 1))});
  }
  if (subsets.empty()) throw std::invalid_argument("give --queries or at least one --subset: the queries to evaluate");
  const auto results =
      EvaluateLocalization(ReadPoses(flags.poses_path), ReadGroundTruthPoses(flags.gt_path), subsets, options);
  std::printf("%-10s %8s %8s", "subset", "queries", "missing");
  for (const auto& t : options.thresholds) {
    std::ostringstream label;
    label << "(" << t.position << "m," << t.rotation_deg << "deg)";
    std::printf(" %14s", label.str().c_str());
  }
  std::printf(" %12s %12s\n", "median pos", "median rot");
  for (const auto& r : results) {
    std::printf("%-10s %8zu %8zu", r.name.c_str(), r.num_queries, r.num_missing);
    for (double v : r.recall) std::printf(" %13.1f%%", 100 * v);
    std::printf(" %11.3fm %10.3fdeg\n", r.median_position, r.median_rotation_deg);
  }
}

void EvaluateModel(const std::string& model_path, const std::string& gt_path) {
  const ModelStats stats = AnalyzeModel(model_path);
  const ModelAlignment a = AlignModelToGroundTruth(model_path, gt_path);
  std::printf("%-24s %12s %12s\n", "image", "centre err", "rot err");
  for (const auto& image : a.images) {
    std::printf("%-24s %12.4f %11.3fd\n", image.name.c_str(), image.position, image.rotation_deg);
  }
  std::printf("%zu/%zu ground-truth images registered, %zu points, mean reprojection error %.3f px\n", a.num_common,
              a.num_ground_truth, stats.num_points, stats.mean_reprojection_error);
  std::printf("after similarity alignment (scale %.4g): camera centre error median %.4f max %.4f, rotation error "
              "median %.3f max %.3f deg\n",
              a.scale, a.median_position, a.max_position, a.median_rotation_deg, a.max_rotation_deg);
}

}  // namespace

void RegisterEvaluateCommands(CLI::App& app) {
  auto* evaluate = app.add_subcommand("evaluate", "Benchmarks with ground truth");
  evaluate->require_subcommand(1);
  auto flags = std::make_shared<HomographyFlags>();
  auto* homography = evaluate->add_subcommand(
      "homography", "MMA and homography corner-error AUC on an Oxford-style sequence (img1 vs imgN, H1toNp)");
  homography->add_option("--dataset", flags->dataset, "Folder with img1.png.. and H1to2p..")->required();
  homography->add_option("--method", flags->method, "cgmatch or sift")->capture_default_str();
  homography->add_option("--plot", flags->plot, "PNG of the MMA curve");
  AddMatcherFlags(homography, &flags->matcher);
  homography->callback([=] { EvaluateHomography(*flags); });
  RegisterEvaluateWarpsCommand(evaluate);

  auto pairs_flags = std::make_shared<PairsFlags>();
  auto* pairs = evaluate->add_subcommand(
      "pairs", "Relative pose AUC and matching precision against a ground-truth model (ELoFTR's protocol)");
  pairs->add_option("--model_path", pairs_flags->model_path, "COLMAP model with the ground-truth poses")->required();
  pairs->add_option("--image_path", pairs_flags->image_path, "Images of the model")->required();
  pairs->add_option("--pairs", pairs_flags->pairs_path, "Pairs to evaluate (default: all with --max_view_angle)");
  pairs->add_option("--max_view_angle", pairs_flags->max_view_angle, "Overlap: optical axes within (deg)")
      ->capture_default_str();
  pairs->add_option("--method", pairs_flags->method, "cgmatch or sift (SIFT also honours --resize_max)")
      ->capture_default_str();
  pairs->add_option("--plot", pairs_flags->plot, "PNG of the pose-error recall curve");
  pairs->add_option("--ransac_repeats", pairs_flags->ransac_repeats,
                    "Evaluate each pair's matches under this many RANSAC sample orders (seeds 1..N) and report "
                    "the mean AUC and its spread (1: the matcher's order, ELoFTR's protocol)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  pairs->add_option("--ransac_threshold", pairs_flags->options.ransac_threshold_px,
                    "E RANSAC threshold in pixels of the matching resolution (ELoFTR: 0.5)")
      ->capture_default_str();
  AddMatcherFlags(pairs, &pairs_flags->matcher);
  pairs->callback([=] { EvaluatePairs(*pairs_flags); });

  auto loc_flags = std::make_shared<LocalizationFlags>();
  auto* loc = evaluate->add_subcommand(
      "localization", "Share of queries within (position, rotation) thresholds, per subset (Aachen style)");
  loc->add_option("--poses", loc_flags->poses_path, "Estimated poses: name qw qx qy qz tx ty tz")->required();
  loc->add_option("--gt", loc_flags->gt_path, "Ground truth: COLMAP model folder or a pose file")->required();
  loc->add_option("--queries", loc_flags->queries_path, "Query list (names in the first field): subset 'all'");
  loc->add_option("--subset", loc_flags->subsets, "NAME=list.txt, repeatable (e.g. day=..., night=...)");
  loc->add_option("--thresholds", loc_flags->thresholds, "metres,degrees;... (default 0.25,2;0.5,5;5,10)");
  loc->callback([=] { EvaluateLocalizationCommand(*loc_flags); });

  auto model_path = std::make_shared<std::string>();
  auto model_gt = std::make_shared<std::string>();
  auto* model = evaluate->add_subcommand(
      "model", "An SfM model against ground truth: similarity alignment (COLMAP), camera centre/rotation errors");
  model->add_option("--model_path", *model_path, "Model to evaluate (e.g. cgmatch map's OUT/0)")->required();
  model->add_option("--gt", *model_gt, "Ground-truth COLMAP model")->required();
  model->callback([=] { EvaluateModel(*model_path, *model_gt); });
}

}  // namespace cgmatch

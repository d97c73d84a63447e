// `cgmatch evaluate`: flags into the benchmarks' options (localization/evaluation/benchmarks.h), the
// matcher under test (plugin/evaluation.h), and the results printed as tables.
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "localization/evaluation/benchmarks.h"
#include "plugin/cli/commands.h"
#include "plugin/cli/curve_plot.h"
#include "plugin/evaluation.h"
#include "localization/synthetic/indoor_benchmark.h"
#include "matcher/rendering/homography_pairs.h"
#include "plugin/cli/matcher_flags.h"

namespace cgmatch {
namespace {

struct MethodFlags {
  std::string method = "cgmatch";
  MatcherOptions matcher;
  EvaluatedMatcher Make() const {
    const EvaluationMethod m = EvaluationMethodFromString(method);
    return MakeEvaluatedMatcher(m, m == EvaluationMethod::kNetwork ? ResolveMatcherOptions(matcher) : matcher);
  }
};

void AddMethodFlags(CLI::App* cmd, MethodFlags* flags, const std::string& sift_note = "") {
  cmd->add_option("--method", flags->method, "cgmatch or sift" + sift_note)->capture_default_str();
  AddMatcherFlags(cmd, &flags->matcher);
}

struct HomographyFlags {
  std::string dataset, plot;
  MethodFlags method;
};

void EvaluateHomography(const HomographyFlags& flags) {
  const EvaluatedMatcher m = flags.method.Make();
  const HomographyEvalOptions options;
  const HomographyBenchmark b = EvaluateHomographySequence(flags.dataset, m.match, options);
  const bool generated = !b.generated.empty();
  std::printf("%s on %s\n%-9s %8s %7s %7s %7s %7s %12s%s\n", m.description.c_str(), flags.dataset.c_str(), "pair",
              "matches", "MMA@1", "MMA@3", "MMA@5", "MMA@10", "corner err",
              generated ? "   scale    tilt     rot" : "");
  for (size_t i = 0; i < b.pairs.size(); ++i) {
    const HomographyPairResult& r = b.pairs[i];
    std::printf("%-9s %8zu %7.3f %7.3f %7.3f %7.3f %12.2f", b.labels[i].c_str(), r.num_matches, r.mma[0], r.mma[2],
                r.mma[4], r.mma[9], r.corner_error);
    if (generated) {
      const GeneratedHomographyPair& p = b.generated[i];
      std::printf(" %7.2f %7.2f %7.1f", p.scale, p.tilt, p.rotation_deg);
    }
    std::printf("\n");
  }
  if (generated) {
    // Where a matcher wins or loses: the pairs by their scale change.
    const std::vector<std::pair<const char*, std::pair<double, double>>> bins{
        {"zoom out (scale < 0.71)", {0, 0.71}}, {"scale 0.71-1.41", {0.71, 1.41}}, {"zoom in (scale > 1.41)", {1.41, 1e9}}};
    for (const auto& [name, range] : bins) {
      double sum = 0;
      int n = 0;
      for (size_t i = 0; i < b.pairs.size(); ++i) {
        if (b.generated[i].scale >= range.first && b.generated[i].scale < range.second) sum += b.pairs[i].mma[2], ++n;
      }
      if (n > 0) std::printf("%-24s %3d pairs  MMA@3 %.3f\n", name, n, sum / n);
    }
  }
  const std::vector<double>& mma = b.mean_mma;
  std::printf("mean   MMA@1 %.3f  MMA@3 %.3f  MMA@5 %.3f  MMA@10 %.3f | corner AUC@3 %.3f  @5 %.3f  @10 %.3f\n",
              mma[0], mma[2], mma[4], mma[9], b.corner_auc[0], b.corner_auc[1], b.corner_auc[2]);
  if (!flags.plot.empty()) {
    WriteCurvePlot(flags.plot, {Curve{m.description, options.mma_thresholds, mma}},
                   {"MMA on " + std::filesystem::path(flags.dataset).filename().string(), "threshold (px)", "MMA"});
    std::printf("plot: %s\n", flags.plot.c_str());
  }
}

// Files as given, folders as their photos (sorted, recursive: ListPhotos).
std::vector<std::string> PhotoFiles(const std::vector<std::string>& arguments) {
  std::vector<std::string> photos;
  for (const std::string& p : arguments) {
    for (const std::string& path : std::filesystem::is_directory(p) ? ListPhotos(p) : std::vector<std::string>{p}) {
      photos.push_back(path);
    }
  }
  return photos;
}

struct GenerateHomographiesFlags {
  std::vector<std::string> photos;
  std::string output, preset = "strong";
  int num_pairs = 100, width = 640, height = 480;
  unsigned seed = 0;
};

void GenerateHomographies(const GenerateHomographiesFlags& flags) {
  GeneratedHomographyOptions options = GeneratedHomographyPreset(flags.preset);
  options.num_pairs = flags.num_pairs, options.width = flags.width, options.height = flags.height;
  options.seed = flags.seed;
  const std::vector<std::string> photos = PhotoFiles(flags.photos);
  const std::vector<GeneratedHomographyPair> pairs = GenerateHomographyDataset(photos, flags.output, options);
  std::printf("%zu pairs (%s, seed %u) from %zu photos in %s\n", pairs.size(), flags.preset.c_str(), flags.seed,
              photos.size(), flags.output.c_str());
}

struct GenerateIndoorFlags {
  std::vector<std::string> photos;
  std::string output;
  IndoorBenchmarkOptions options;
};

void GenerateIndoor(const GenerateIndoorFlags& flags) {
  const std::vector<std::string> photos = PhotoFiles(flags.photos);
  const std::vector<IndoorBenchmarkPair> pairs = WriteIndoorBenchmark(photos, flags.output, flags.options);
  double rotation = 0, covisible = 0;
  for (const auto& p : pairs) rotation += p.rotation_deg / pairs.size(), covisible += p.covisible / pairs.size();
  std::printf("%zu pairs (seed %u, mean rotation %.1f deg, mean covisible share %.2f) in %s: evaluate with\n"
              "  cgmatch evaluate pairs --model_path %s/model --image_path %s/images --pairs %s/pairs.txt\n",
              pairs.size(), flags.options.seed, rotation, covisible, flags.output.c_str(), flags.output.c_str(),
              flags.output.c_str(), flags.output.c_str());
}

struct PairsFlags {
  PoseBenchmarkOptions options;
  std::string plot;
  MethodFlags method;
};

void EvaluatePairs(PairsFlags flags) {
  flags.options.resize_max = flags.method.matcher.resize_max;
  flags.options.Check();
  const EvaluatedMatcher m = flags.method.Make();
  const PoseBenchmarkOptions& o = flags.options;
  std::printf("%s on the pairs of %s\n%-24s %8s %8s %9s %8s %8s\n", m.description.c_str(), o.model_path.c_str(), "pair",
              "matches", "inliers", "precision", "R err", "t err");
  const PoseBenchmark b = EvaluatePosePairs(o, m.match, [](const PosePairResult& p) {
    const RelativePoseResult& r = p.result;
    std::printf("%-24s %8zu %8zu %9.3f %8.2f %8.2f\n", (p.pair.name0 + " " + p.pair.name1).c_str(), r.num_matches,
                r.num_inliers, r.precision, r.rotation_error_deg, r.translation_error_deg);
    std::fflush(stdout);
  });
  const std::vector<double>& thresholds = o.pose.auc_thresholds;
  const int repeats = o.ransac_repeats;
  if (repeats > 1) {
    for (int rep = 0; rep < repeats; ++rep) {
      std::printf("order seed %d: pose AUC", rep + 1);
      for (size_t t = 0; t < thresholds.size(); ++t) std::printf("  @%g %.3f", thresholds[t], b.auc_per_order[rep][t]);
      std::printf("\n");
    }
  }
  std::printf("pose AUC");
  for (size_t t = 0; t < thresholds.size(); ++t) {
    std::printf("  @%g %.3f", thresholds[t], b.mean_auc[t]);
    if (repeats > 1) std::printf(" (sd %.3f)", b.sd_auc[t]);
  }
  std::printf(" | precision %.3f | %zu pairs%s\n", b.mean_precision, b.pairs.size(),
              repeats > 1 ? (" | mean of " + std::to_string(repeats) + " RANSAC orders").c_str() : "");
  if (!flags.plot.empty()) {
    Curve curve{m.description, {}, {}};
    std::vector<double> sorted;
    for (const auto& p : b.pairs) sorted.push_back(p.result.PoseError());
    std::sort(sorted.begin(), sorted.end());
    for (double threshold = 0; threshold <= thresholds.back(); threshold += 0.25) {
      curve.x.push_back(threshold);
      curve.y.push_back(static_cast<double>(std::upper_bound(sorted.begin(), sorted.end(), threshold) - sorted.begin()) /
                        static_cast<double>(sorted.size()));
    }
    WriteCurvePlot(flags.plot, {curve}, {"relative pose on " + o.model_path, "pose error (deg)", "share of pairs"});
    std::printf("plot: %s\n", flags.plot.c_str());
  }
}

struct WarpsFlags {
  std::string image, keep;
  MethodFlags method;
};

void EvaluateWarpsCommand(const WarpsFlags& flags) {
  const EvaluatedMatcher m = flags.method.Make();
  const WarpsBenchmark b = EvaluateWarps(flags.image, m.match, flags.keep);
  std::printf("%s on warps of %s (%dx%d)\n%-20s %8s %9s %8s %8s %8s %10s %14s\n", m.description.c_str(),
              flags.image.c_str(), b.width, b.height, "warp", "matches", "MMA@0.25", "MMA@0.5", "MMA@1", "MMA@2",
              "off grid", "bias x,y");
  for (const WarpResult& w : b.warps) {
    const HomographyPairResult& r = w.accuracy;
    std::printf("%-20s %8zu %9.3f %8.3f %8.3f %8.3f %10.3f %7.3f,%6.3f\n", w.name.c_str(), r.num_matches, r.mma[0],
                r.mma[1], r.mma[2], r.mma[3], w.median_off_grid, w.bias_x, w.bias_y);
  }
  std::printf("mean MMA@0.5 %.3f\n", b.mean_mma_half_pixel);
}

void EvaluateLocalizationCommand(const LocalizationBenchmarkOptions& options) {
  const std::vector<SubsetEvaluation> results = EvaluateLocalizationFiles(options);
  const std::vector<PoseThreshold> thresholds =
      options.thresholds.empty() ? LocalizationEvaluationOptions().thresholds : ParsePoseThresholds(options.thresholds);
  std::printf("%-10s %8s %8s", "subset", "queries", "missing");
  for (const auto& t : thresholds) {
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

void EvaluateModelCommand(const std::string& model_path, const std::string& gt_path) {
  const ModelBenchmark b = EvaluateModel(model_path, gt_path);
  const ModelAlignment& a = b.alignment;
  std::printf("%-24s %12s %12s\n", "image", "centre err", "rot err");
  for (const auto& image : a.images) {
    std::printf("%-24s %12.4f %11.3fd\n", image.name.c_str(), image.position, image.rotation_deg);
  }
  std::printf("%zu/%zu ground-truth images registered, %zu points, mean reprojection error %.3f px\n", a.num_common,
              a.num_ground_truth, b.stats.num_points, b.stats.mean_reprojection_error);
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
      "homography", "MMA and homography corner-error AUC on an Oxford-style sequence (img1 vs imgN, H1toNp) or a "
      "generated set (evaluate generate-homographies)");
  homography->add_option("--dataset", flags->dataset,
                         "Oxford sequence (img1.png.., H1to2p..) or a generated set (homographies.txt)")->required();
  homography->add_option("--plot", flags->plot, "PNG of the MMA curve");
  AddMethodFlags(homography, &flags->method);
  homography->callback([=] { EvaluateHomography(*flags); });

  auto gen = std::make_shared<GenerateHomographiesFlags>();
  auto* generate = evaluate->add_subcommand(
      "generate-homographies",
      "Write a homography benchmark (image pairs, homographies.txt with H and every parameter) from photos, for "
      "`evaluate homography --dataset`");
  generate->add_option("--photos", gen->photos, "Photo files or folders (repeatable)")->required();
  generate->add_option("--output", gen->output, "Dataset folder to write")->required();
  generate->add_option("--preset", gen->preset, "strong (scale 0.5-2, tilt 2.5, perspective, lighting) or mild")
      ->capture_default_str()
      ->check(CLI::IsMember({"strong", "mild"}));
  generate->add_option("--num_pairs", gen->num_pairs, "Pairs (the photos in turn)")->capture_default_str()->check(CLI::Range(1, 100000));
  generate->add_option("--width", gen->width, "Image width")->capture_default_str()->check(CLI::Range(64, 8192));
  generate->add_option("--height", gen->height, "Image height")->capture_default_str()->check(CLI::Range(64, 8192));
  generate->add_option("--seed", gen->seed, "Seed: the same seed, photos and preset give the same files")->capture_default_str();
  generate->callback([=] { GenerateHomographies(*gen); });

  auto indoor = std::make_shared<GenerateIndoorFlags>();
  auto* generate_indoor = evaluate->add_subcommand(
      "generate-indoor",
      "Write a rendered indoor benchmark (rooms of low-texture planes, furniture, posters, moving light; pairs with "
      "large baselines and roll): images, a ground-truth COLMAP model and pairs.txt, for `evaluate pairs`");
  generate_indoor->add_option("--photos", indoor->photos, "Photo files or folders for the textures (default: procedural)");
  generate_indoor->add_option("--output", indoor->output, "Dataset folder to write")->required();
  generate_indoor->add_option("--num_pairs", indoor->options.num_pairs, "Pairs (one room each)")->capture_default_str()->check(CLI::Range(1, 100000));
  generate_indoor->add_option("--seed", indoor->options.seed, "Seed: the same seed and photos give the same files")->capture_default_str();
  generate_indoor->callback([=] { GenerateIndoor(*indoor); });

  auto warps_flags = std::make_shared<WarpsFlags>();
  auto* warps = evaluate->add_subcommand(
      "warps", "Sub-pixel accuracy: MMA at 0.25-2 px on known affine warps (sub-pixel shifts, rotation, scale) of one image");
  warps->add_option("--image", warps_flags->image, "The photo to warp")->required();
  warps->add_option("--keep", warps_flags->keep, "Folder to keep the warped images in (default: a removed temp folder)");
  AddMethodFlags(warps, &warps_flags->method);
  warps->callback([=] { EvaluateWarpsCommand(*warps_flags); });

  auto pairs_flags = std::make_shared<PairsFlags>();
  PoseBenchmarkOptions& pose = pairs_flags->options;
  auto* pairs = evaluate->add_subcommand(
      "pairs", "Relative pose AUC and matching precision against a ground-truth model (ELoFTR's protocol)");
  pairs->add_option("--model_path", pose.model_path, "COLMAP model with the ground-truth poses")->required();
  pairs->add_option("--image_path", pose.image_path, "Images of the model")->required();
  pairs->add_option("--pairs", pose.pairs_path, "Pairs to evaluate (default: all with --max_view_angle)");
  pairs->add_option("--max_view_angle", pose.max_view_angle, "Overlap: optical axes within (deg)")->capture_default_str();
  pairs->add_option("--plot", pairs_flags->plot, "PNG of the pose-error recall curve");
  pairs->add_option("--ransac_repeats", pose.ransac_repeats,
                    "Evaluate each pair's matches under this many RANSAC sample orders (seeds 1..N) and report "
                    "the mean AUC and its spread (1: the matcher's order, ELoFTR's protocol)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  pairs->add_option("--ransac_threshold", pose.pose.ransac_threshold_px,
                    "E RANSAC threshold in pixels of the matching resolution (ELoFTR: 0.5)")
      ->capture_default_str();
  AddMethodFlags(pairs, &pairs_flags->method, " (SIFT also honours --resize_max)");
  pairs->callback([=] { EvaluatePairs(*pairs_flags); });

  auto loc_flags = std::make_shared<LocalizationBenchmarkOptions>();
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
  model->callback([=] { EvaluateModelCommand(*model_path, *model_gt); });
}

}  // namespace cgmatch

#include <cstdio>
#include <filesystem>

#include "localization/homography_evaluation.h"
#include "plugin/commands.h"
#include "plugin/image_loading.h"
#include "plugin/matcher_flags.h"

namespace cgmatch {
namespace {

struct HomographyFlags {
  std::string dataset;
  std::string method = "cgmatch";
  MatcherOptions matcher;
};

void EvaluateHomography(const HomographyFlags& flags) {
  namespace fs = std::filesystem;
  const fs::path root(flags.dataset);
  if (!fs::exists(root / "img1.png")) throw std::runtime_error(flags.dataset + ": no img1.png (Oxford layout expected)");
  std::unique_ptr<Matcher> matcher;
  if (flags.method == "cgmatch") {
    matcher = std::make_unique<Matcher>(ResolveMatcherOptions(flags.matcher));
  } else if (flags.method != "sift") {
    throw std::invalid_argument("--method must be cgmatch or sift");
  }
  const HomographyEvalOptions options;
  const GrayImage reference = LoadGrayImage((root / "img1.png").string());
  std::vector<double> corner_errors, mma(options.mma_thresholds.size(), 0.0);
  std::printf("%s on %s\n%-6s %8s %7s %7s %7s %7s %12s\n", matcher ? matcher->Describe().c_str() : "OpenCV SIFT + ratio 0.8",
              flags.dataset.c_str(), "pair", "matches", "MMA@1", "MMA@3", "MMA@5", "MMA@10", "corner err");
  int pairs = 0;
  for (int k = 2; fs::exists(root / ("img" + std::to_string(k) + ".png")); ++k) {
    const std::string other = (root / ("img" + std::to_string(k) + ".png")).string();
    const Matrix3 H = ReadOxfordHomography((root / ("H1to" + std::to_string(k) + "p")).string());
    std::vector<PointMatch> matches;
    if (matcher) {
      const MatchResult r = matcher->Match(reference, LoadGrayImage(other));
      for (size_t i = 0; i < r.scores.size(); ++i) {
        // COLMAP coordinates -> 0-based pixel centres of the Oxford homographies.
        matches.push_back({r.keypoints0[i].x - 0.5, r.keypoints0[i].y - 0.5, r.keypoints1[i].x - 0.5,
                           r.keypoints1[i].y - 0.5});
      }
    } else {
      matches = SiftMatches((root / "img1.png").string(), other);
    }
    const auto r = EvaluateHomographyPair(matches, H, reference.width, reference.height, options);
    std::printf("1-%-4d %8zu %7.3f %7.3f %7.3f %7.3f %12.2f\n", k, r.num_matches, r.mma[0], r.mma[2], r.mma[4], r.mma[9],
                r.corner_error);
    for (size_t t = 0; t < mma.size(); ++t) mma[t] += r.mma[t];
    corner_errors.push_back(r.corner_error);
    ++pairs;
  }
  if (pairs == 0) throw std::runtime_error(flags.dataset + ": no img2.png ...");
  const auto auc = ErrorAuc(corner_errors, options.auc_thresholds);
  std::printf("mean   MMA@1 %.3f  MMA@3 %.3f  MMA@5 %.3f  MMA@10 %.3f | corner AUC@3 %.3f  @5 %.3f  @10 %.3f\n",
              mma[0] / pairs, mma[2] / pairs, mma[4] / pairs, mma[9] / pairs, auc[0], auc[1], auc[2]);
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
  AddMatcherFlags(homography, &flags->matcher);
  homography->callback([=] { EvaluateHomography(*flags); });
}

}  // namespace cgmatch

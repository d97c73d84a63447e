#include "plugin/homography_benchmark.h"

#include <filesystem>
#include <stdexcept>

#include "plugin/evaluation_methods.h"
#include "plugin/image_loading.h"

namespace cgmatch {

namespace fs = std::filesystem;

void CheckHomographyDataset(const std::string& dataset) {
  const fs::path root(dataset);
  if (!fs::exists(root / "img1.png")) throw std::runtime_error(dataset + ": no img1.png (Oxford layout expected)");
  if (!fs::exists(root / "img2.png")) throw std::runtime_error(dataset + ": no img2.png ...");
}

HomographyBenchmark RunHomographyBenchmark(const std::string& dataset, const Matcher* matcher,
                                           const HomographyEvalOptions& options, const SiftOptions& sift) {
  CheckHomographyDataset(dataset);
  const fs::path root(dataset);
  const GrayImage reference = LoadGrayImage((root / "img1.png").string());
  HomographyBenchmark out;
  out.mean_mma.assign(options.mma_thresholds.size(), 0.0);
  std::vector<double> corner_errors;
  for (int k = 2; fs::exists(root / ("img" + std::to_string(k) + ".png")); ++k) {
    const std::string other = (root / ("img" + std::to_string(k) + ".png")).string();
    const Matrix3 H = ReadOxfordHomography((root / ("H1to" + std::to_string(k) + "p")).string());
    const std::vector<PointMatch> matches = matcher ? NetworkMatchesZeroBased(*matcher, reference, LoadGrayImage(other))
                                                    : SiftMatches((root / "img1.png").string(), other, sift);
    out.pairs.push_back(EvaluateHomographyPair(matches, H, reference.width, reference.height, options));
    out.image_indices.push_back(k);
    for (size_t t = 0; t < out.mean_mma.size(); ++t) out.mean_mma[t] += out.pairs.back().mma[t];
    corner_errors.push_back(out.pairs.back().corner_error);
  }
  for (double& m : out.mean_mma) m /= static_cast<double>(out.pairs.size());
  out.corner_auc = ErrorAuc(corner_errors, options.auc_thresholds);
  return out;
}

}  // namespace cgmatch

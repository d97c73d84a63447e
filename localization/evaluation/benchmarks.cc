#include "localization/evaluation/benchmarks.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iterator>
#include <map>
#include <set>
#include <stdexcept>
#include <utility>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "db_io/query_list.h"

namespace cgmatch {

namespace fs = std::filesystem;

void CheckHomographyDataset(const std::string& dataset) {
  const fs::path root(dataset);
  if (fs::exists(root / kGeneratedHomographiesFile)) {
    ReadGeneratedHomographies((root / kGeneratedHomographiesFile).string());
    return;
  }
  if (!fs::exists(root / "img1.png")) {
    throw std::runtime_error(dataset + ": no img1.png (an Oxford sequence) and no " +
                             std::string(kGeneratedHomographiesFile) + " (a generated set)");
  }
  if (!fs::exists(root / "img2.png")) throw std::runtime_error(dataset + ": no img2.png ...");
}

namespace {

cv::Size ImageSize(const std::string& path) {
  const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw std::runtime_error(path + ": cannot read the image");
  return image.size();
}

}  // namespace

HomographyBenchmark EvaluateHomographySequence(const std::string& dataset, const ImagePairMatcher& match,
                                               const HomographyEvalOptions& options) {
  const fs::path root(dataset);
  const bool generated = fs::exists(root / kGeneratedHomographiesFile);
  if (!generated) CheckHomographyDataset(dataset);  // A generated set is checked as it is read.
  HomographyBenchmark out;
  out.mean_mma.assign(options.mma_thresholds.size(), 0.0);
  std::vector<double> corner_errors;
  auto add = [&](const std::string& label, const std::string& image0, const cv::Size& size, const std::string& image1,
                 const Matrix3& H) {
    out.pairs.push_back(EvaluateHomographyPair(match(image0, image1), H, size.width, size.height, options));
    out.labels.push_back(label);
    for (size_t t = 0; t < out.mean_mma.size(); ++t) out.mean_mma[t] += out.pairs.back().mma[t];
    corner_errors.push_back(out.pairs.back().corner_error);
  };
  if (generated) {
    out.generated = ReadGeneratedHomographies((root / kGeneratedHomographiesFile).string());
    for (const GeneratedHomographyPair& p : out.generated) {
      const std::string image0 = (root / p.name0).string(), image1 = (root / p.name1).string();
      const std::string stem = fs::path(p.name0).stem().string();
      add(stem.size() > 2 && stem.compare(stem.size() - 2, 2, "_0") == 0 ? stem.substr(0, stem.size() - 2) : stem,
          image0, ImageSize(image0), image1, p.H);
    }
  } else {
    const std::string reference = (root / "img1.png").string();
    const cv::Size reference_size = ImageSize(reference);
    for (int k = 2; fs::exists(root / ("img" + std::to_string(k) + ".png")); ++k) {
      const std::string other = (root / ("img" + std::to_string(k) + ".png")).string();
      add("1-" + std::to_string(k), reference, reference_size, other,
          ReadOxfordHomography((root / ("H1to" + std::to_string(k) + "p")).string()));
      out.image_indices.push_back(k);
    }
  }
  for (double& m : out.mean_mma) m /= static_cast<double>(out.pairs.size());
  out.corner_auc = ErrorAuc(corner_errors, options.auc_thresholds);
  return out;
}

void PoseBenchmarkOptions::Check() const {
  pose.Check();
  if (ransac_repeats < 1 || ransac_repeats > 100) throw std::invalid_argument("ransac_repeats must be in [1, 100]");
  if (resize_max < 0) throw std::invalid_argument("resize_max must be >= 0");
  if (!(max_view_angle > 0)) throw std::invalid_argument("max_view_angle must be > 0");
}

namespace {

double DownscaleFactor(const Camera& camera, int resize_max) {
  const double longest = static_cast<double>(std::max(camera.width, camera.height));
  return resize_max > 0 && longest > resize_max ? longest / resize_max : 1.0;
}

}  // namespace

PoseBenchmark EvaluatePosePairs(const PoseBenchmarkOptions& options, const ImagePairMatcher& match,
                                const std::function<void(const PosePairResult&)>& on_pair) {
  options.Check();
  const auto images = ReadPosedImages(options.model_path);
  std::map<std::string, const PosedImage*> by_name;
  std::set<std::string> names;
  for (const auto& image : images) by_name[image.name] = &image, names.insert(image.name);
  const auto pairs = options.pairs_path.empty() ? OverlappingPairs(images, options.max_view_angle)
                                                : ReadPairsFile(options.pairs_path, names);
  if (pairs.empty()) throw std::runtime_error(options.model_path + ": no pairs to evaluate");
  const int repeats = options.ransac_repeats;
  // errors[r][k]: pair k under RANSAC order seed r + 1 (seed 0, the given order, alone when
  // there is one order).
  std::vector<std::vector<double>> errors(static_cast<size_t>(repeats));
  PoseBenchmark out;
  for (const auto& pair : pairs) {
    const auto matches =
        match((fs::path(options.image_path) / pair.name0).string(), (fs::path(options.image_path) / pair.name1).string());
    const PosedImage &image0 = *by_name.at(pair.name0), &image1 = *by_name.at(pair.name1);
    RelativePoseEvalOptions pose = options.pose;
    pose.ransac_threshold_px *= 0.5 * (DownscaleFactor(image0.camera, options.resize_max) +
                                       DownscaleFactor(image1.camera, options.resize_max));
    for (int rep = 0; rep < repeats; ++rep) {
      if (repeats > 1) pose.ransac_order_seed = static_cast<unsigned>(rep + 1);
      const RelativePoseResult r = EvaluateRelativePose(matches, image0, image1, pose);
      if (rep == 0) {
        out.pairs.push_back({pair, r});
        out.mean_precision += r.precision;
        if (on_pair) on_pair(out.pairs.back());
      }
      errors[static_cast<size_t>(rep)].push_back(r.PoseError());
    }
  }
  out.mean_precision /= static_cast<double>(pairs.size());
  for (const auto& e : errors) out.auc_per_order.push_back(ErrorAuc(e, options.pose.auc_thresholds));
  const size_t num_thresholds = options.pose.auc_thresholds.size();
  out.mean_auc.assign(num_thresholds, 0.0);
  out.sd_auc.assign(num_thresholds, 0.0);
  for (size_t t = 0; t < num_thresholds; ++t) {
    double sq = 0;
    for (const auto& a : out.auc_per_order) out.mean_auc[t] += a[t] / repeats;
    for (const auto& a : out.auc_per_order) sq += (a[t] - out.mean_auc[t]) * (a[t] - out.mean_auc[t]);
    if (repeats > 1) out.sd_auc[t] = std::sqrt(sq / (repeats - 1));
  }
  return out;
}

namespace {

// x1 = A x0 + b in COLMAP pixels: sub-pixel translations, which the network's stage 1 can
// only round, and a rotation and a scaling.
struct Warp {
  const char* name;
  double scale, degrees, tx, ty;
};
constexpr Warp kWarps[] = {{"shift 3.25,1.75", 1, 0, 3.25, 1.75},
                           {"shift 0.5,0.5", 1, 0, 0.5, 0.5},
                           {"rotate 15", 1, 15, 0, 0},
                           {"scale 0.8 rotate 10", 0.8, 10, 5.3, -2.7}};

// The warp in hloc's (0-based) pixel centres, as OpenCV warps and the homography metrics
// read it: x_colmap = HlocToColmap(x_hloc) on both sides of x1 = A x0 + b.
Matrix3 WarpMatrix(const Warp& w, int width, int height) {
  const double t = w.degrees * M_PI / 180, c = w.scale * std::cos(t), s = w.scale * std::sin(t);
  const double cx = width / 2.0, cy = height / 2.0;
  const double bx = cx - (c * cx - s * cy) + w.tx, by = cy - (s * cx + c * cy) + w.ty;  // About the centre.
  const double h = kHalfPixel;
  return {c, -s, bx + h * (c - s) - h, s, c, by + h * (s + c) - h, 0, 0, 1};
}

std::pair<double, double> MedianSignedError(const std::vector<PointMatch>& matches, const Matrix3& H) {
  std::vector<double> dx, dy;
  for (const auto& m : matches) {
    const auto p = ApplyHomography(H, ColmapToHloc(m.x0), ColmapToHloc(m.y0));
    const double ex = ColmapToHloc(m.x1) - p[0], ey = ColmapToHloc(m.y1) - p[1];
    if (std::hypot(ex, ey) < 2) dx.push_back(ex), dy.push_back(ey);
  }
  if (dx.empty()) return {std::nan(""), std::nan("")};
  return {Median(std::move(dx)), Median(std::move(dy))};
}

double MedianOffGrid(const std::vector<PointMatch>& matches) {
  // Whole COLMAP pixels are where the network's stage 1 puts its keypoints.
  std::vector<double> off;
  for (const auto& m : matches) {
    for (double v : {m.x1, m.y1}) off.push_back(std::abs(v - std::round(v)));
  }
  if (off.empty()) return 0;
  std::nth_element(off.begin(), off.begin() + off.size() / 2, off.end());
  return off[off.size() / 2];
}

}  // namespace

WarpsBenchmark EvaluateWarps(const std::string& image_path, const ImagePairMatcher& match, const std::string& keep_dir) {
  const cv::Mat reference = cv::imread(image_path, cv::IMREAD_GRAYSCALE);
  if (reference.empty()) throw std::runtime_error(image_path + ": cannot read the image");
  const fs::path dir =
      keep_dir.empty() ? fs::temp_directory_path() / ("cgmatch_warps_" + std::to_string(::getpid())) : fs::path(keep_dir);
  fs::create_directories(dir);
  // Every matcher reads the same 8-bit grey files.
  const std::string reference_path = (dir / "reference.png").string();
  if (!cv::imwrite(reference_path, reference)) throw std::runtime_error(reference_path + ": cannot write the image");
  WarpsBenchmark out;
  out.width = reference.cols;
  out.height = reference.rows;
  HomographyEvalOptions options;
  options.mma_thresholds = {0.25, 0.5, 1, 2};
  out.mma_thresholds = options.mma_thresholds;
  for (const Warp& w : kWarps) {
    const Matrix3 H = WarpMatrix(w, reference.cols, reference.rows);
    const cv::Mat M = (cv::Mat_<double>(2, 3) << H[0], H[1], H[2], H[3], H[4], H[5]);
    cv::Mat warped;
    cv::warpAffine(reference, warped, M, reference.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    const std::string warped_path = (dir / ("warp" + std::to_string(&w - kWarps) + ".png")).string();
    if (!cv::imwrite(warped_path, warped)) throw std::runtime_error(warped_path + ": cannot write the image");
    const std::vector<PointMatch> matches = match(reference_path, warped_path);
    WarpResult r;
    r.name = w.name;
    r.accuracy = EvaluateHomographyPair(matches, H, reference.cols, reference.rows, options);
    r.median_off_grid = MedianOffGrid(matches);
    std::tie(r.bias_x, r.bias_y) = MedianSignedError(matches, H);
    out.mean_mma_half_pixel += r.accuracy.mma[1] / std::size(kWarps);
    out.warps.push_back(std::move(r));
  }
  if (keep_dir.empty()) fs::remove_all(dir);
  return out;
}

std::vector<SubsetEvaluation> EvaluateLocalizationFiles(const LocalizationBenchmarkOptions& options) {
  LocalizationEvaluationOptions evaluation;
  if (!options.thresholds.empty()) evaluation.thresholds = ParsePoseThresholds(options.thresholds);
  std::vector<QuerySubset> subsets;
  if (!options.queries_path.empty()) subsets.push_back({"all", ReadNameList(options.queries_path)});
  for (const auto& spec : options.subsets) {
    const auto eq = spec.find('=');
    if (eq == std::string::npos || eq == 0) throw std::invalid_argument("--subset '" + spec + "': expected NAME=list.txt");
    subsets.push_back({spec.substr(0, eq), ReadNameList(spec.substr(eq + 1))});
  }
  if (subsets.empty()) throw std::invalid_argument("give --queries or at least one --subset: the queries to evaluate");
  return EvaluateLocalization(ReadPoses(options.poses_path), ReadGroundTruthPoses(options.gt_path), subsets, evaluation);
}

ModelBenchmark EvaluateModel(const std::string& model_path, const std::string& gt_path) {
  return {AnalyzeModel(model_path), AlignModelToGroundTruth(model_path, gt_path)};
}

}  // namespace cgmatch

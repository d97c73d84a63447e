// `cgmatch evaluate warps`: sub-pixel accuracy on synthetic affine warps of one photo.
// graf's MMA@1 mixes sub-pixel error with viewpoint failures; here the ground truth is exact
// and the warps are mild, so what is left is how precisely the matches are localised.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iterator>
#include <utility>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "localization/homography_evaluation.h"
#include "localization/localization_evaluation.h"
#include "plugin/commands.h"
#include "plugin/evaluation_methods.h"
#include "plugin/image_loading.h"
#include "plugin/matcher_flags.h"

namespace cgmatch {
namespace {

struct WarpsFlags {
  std::string image, method = "cgmatch", keep;
  MatcherOptions matcher;
};

// x1 = A x0 + b in COLMAP pixels (first pixel centre 0.5): sub-pixel translations, which
// the network's stage 1 can only round, and a rotation and a scaling.
struct Warp {
  const char* name;
  double scale, degrees, tx, ty;
};
constexpr Warp kWarps[] = {{"shift 3.25,1.75", 1, 0, 3.25, 1.75},
                           {"shift 0.5,0.5", 1, 0, 0.5, 0.5},
                           {"rotate 15", 1, 15, 0, 0},
                           {"scale 0.8 rotate 10", 0.8, 10, 5.3, -2.7}};

// The warp in 0-based pixel centres (OpenCV's and the homography metrics'): x_o = x_c - 0.5.
Matrix3 WarpMatrix(const Warp& w, int width, int height) {
  const double t = w.degrees * M_PI / 180, c = w.scale * std::cos(t), s = w.scale * std::sin(t);
  const double cx = width / 2.0, cy = height / 2.0;
  const double bx = cx - (c * cx - s * cy) + w.tx, by = cy - (s * cx + c * cy) + w.ty;  // About the centre.
  return {c, -s, bx + 0.5 * (c - s) - 0.5, s, c, by + 0.5 * (s + c) - 0.5, 0, 0, 1};
}

// Median of x1 - H x0 per axis over the matches within 2 px: random error averages out of
// it, a convention slip (half a pixel somewhere) does not. nan when no match is that close.
std::pair<double, double> MedianSignedError(const std::vector<PointMatch>& matches, const Matrix3& H) {
  std::vector<double> dx, dy;
  for (const auto& m : matches) {
    const auto p = ApplyHomography(H, m.x0, m.y0);
    const double ex = m.x1 - p[0], ey = m.y1 - p[1];
    if (std::hypot(ex, ey) < 2) dx.push_back(ex), dy.push_back(ey);
  }
  if (dx.empty()) return {std::nan(""), std::nan("")};
  return {Median(std::move(dx)), Median(std::move(dy))};
}

void EvaluateWarps(const WarpsFlags& flags) {
  namespace fs = std::filesystem;
  const cv::Mat reference = cv::imread(flags.image, cv::IMREAD_GRAYSCALE);
  if (reference.empty()) throw std::runtime_error(flags.image + ": cannot read the image");
  const fs::path dir = flags.keep.empty() ? fs::temp_directory_path() / ("cgmatch_warps_" + std::to_string(::getpid()))
                                          : fs::path(flags.keep);
  fs::create_directories(dir);
  const std::unique_ptr<Matcher> matcher = MatcherForMethod(flags.method, flags.matcher);
  const SiftOptions sift = SiftOptionsFromFlags(flags.matcher);
  // SIFT reads files; the network gets the same 8-bit grey pixels, loaded once.
  const std::string reference_path = (dir / "reference.png").string();
  cv::imwrite(reference_path, reference);
  const GrayImage reference_gray = LoadGrayImage(reference_path);
  HomographyEvalOptions options;
  options.mma_thresholds = {0.25, 0.5, 1, 2};
  std::printf("%s on warps of %s (%dx%d)\n%-20s %8s %9s %8s %8s %8s %10s %14s\n",
              MethodName(matcher, sift).c_str(), flags.image.c_str(), reference.cols,
              reference.rows, "warp", "matches", "MMA@0.25", "MMA@0.5", "MMA@1", "MMA@2", "off grid", "bias x,y");
  double mean_half = 0;
  for (const Warp& w : kWarps) {
    const Matrix3 H = WarpMatrix(w, reference.cols, reference.rows);
    const cv::Mat M = (cv::Mat_<double>(2, 3) << H[0], H[1], H[2], H[3], H[4], H[5]);
    cv::Mat warped;
    cv::warpAffine(reference, warped, M, reference.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, 0);
    const std::string warped_path = (dir / (std::string("warp") + std::to_string(&w - kWarps) + ".png")).string();
    cv::imwrite(warped_path, warped);
    const std::vector<PointMatch> matches = matcher
                                                ? NetworkMatchesZeroBased(*matcher, reference_gray, LoadGrayImage(warped_path))
                                                : SiftMatches(reference_path, warped_path, sift);
    // The network's stage 1 puts keypoints on whole COLMAP pixels; how far stage 2 moves
    // them off that grid (median over x and y) says whether it refines at all.
    std::vector<double> off;
    for (const auto& m : matches) {
      for (double v : {m.x1 + 0.5, m.y1 + 0.5}) off.push_back(std::abs(v - std::round(v)));
    }
    double median_off = 0;
    if (!off.empty()) {
      std::nth_element(off.begin(), off.begin() + off.size() / 2, off.end());
      median_off = off[off.size() / 2];
    }
    const auto r = EvaluateHomographyPair(matches, H, reference.cols, reference.rows, options);
    const auto [bias_x, bias_y] = MedianSignedError(matches, H);
    std::printf("%-20s %8zu %9.3f %8.3f %8.3f %8.3f %10.3f %7.3f,%6.3f\n", w.name, r.num_matches, r.mma[0], r.mma[1],
                r.mma[2], r.mma[3], median_off, bias_x, bias_y);
    mean_half += r.mma[1] / std::size(kWarps);
  }
  std::printf("mean MMA@0.5 %.3f\n", mean_half);
  if (flags.keep.empty()) fs::remove_all(dir);
}

}  // namespace

void RegisterEvaluateWarpsCommand(CLI::App* evaluate) {
  auto flags = std::make_shared<WarpsFlags>();
  auto* warps = evaluate->add_subcommand(
      "warps", "Sub-pixel accuracy: MMA at 0.25-2 px on known affine warps (sub-pixel shifts, rotation, scale) of one image");
  warps->add_option("--image", flags->image, "The photo to warp")->required();
  warps->add_option("--method", flags->method, "cgmatch or sift")->capture_default_str();
  warps->add_option("--keep", flags->keep, "Folder to keep the warped images in (default: a removed temp folder)");
  AddMatcherFlags(warps, &flags->matcher);
  warps->callback([=] { EvaluateWarps(*flags); });
}

}  // namespace cgmatch

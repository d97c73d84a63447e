#include "localization/evaluation/sift_baseline.h"

#include <algorithm>
#include <cmath>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "matcher/patch_refinement.h"

namespace cgmatch {

namespace {

// Returns the factor that maps downscaled pixel centres back: x_full + 0.5 = s (x + 0.5).
double Downscale(cv::Mat* image, int resize_max) {
  const int longest = std::max(image->cols, image->rows);
  if (resize_max <= 0 || longest <= resize_max) return 1.0;
  const double scale = static_cast<double>(resize_max) / longest;
  const cv::Size size(static_cast<int>(std::lround(image->cols * scale)), static_cast<int>(std::lround(image->rows * scale)));
  const double back = static_cast<double>(image->cols) / size.width;
  cv::resize(*image, *image, size, 0, 0, cv::INTER_AREA);
  return back;
}

FloatImage ToFloatImage(const cv::Mat& gray) {
  FloatImage out;
  out.width = gray.cols;
  out.height = gray.rows;
  out.pixels.reserve(static_cast<size_t>(gray.cols) * gray.rows);
  for (int r = 0; r < gray.rows; ++r) {
    for (int c = 0; c < gray.cols; ++c) out.pixels.push_back(gray.at<uchar>(r, c) / 255.0f);
  }
  return out;
}

}  // namespace

std::vector<PointMatch> SiftMatches(const std::string& image0, const std::string& image1, const SiftOptions& options) {
  cv::Mat a = cv::imread(image0, cv::IMREAD_GRAYSCALE), b = cv::imread(image1, cv::IMREAD_GRAYSCALE);
  if (a.empty() || b.empty()) throw std::runtime_error("cannot read " + (a.empty() ? image0 : image1));
  const double sa = Downscale(&a, options.resize_max), sb = Downscale(&b, options.resize_max);
  auto sift = cv::SIFT::create();
  std::vector<cv::KeyPoint> ka, kb;
  cv::Mat da, db;
  sift->detectAndCompute(a, cv::noArray(), ka, da);
  sift->detectAndCompute(b, cv::noArray(), kb, db);
  std::vector<PointMatch> out;
  if (da.empty() || db.empty()) return out;
  cv::BFMatcher matcher(cv::NORM_L2);
  std::vector<std::vector<cv::DMatch>> ab, ba;
  matcher.knnMatch(da, db, ab, 2);
  matcher.knnMatch(db, da, ba, 1);
  // Matches in the matched (downscaled) images' 0-based pixel centres.
  std::vector<Point2f> points0, points1;
  for (const auto& m : ab) {
    if (m.size() < 2 || m[0].distance > 0.8f * m[1].distance) continue;
    if (ba[m[0].trainIdx].empty() || ba[m[0].trainIdx][0].trainIdx != m[0].queryIdx) continue;  // Mutual.
    const cv::Point2f& p = ka[m[0].queryIdx].pt;
    const cv::Point2f& q = kb[m[0].trainIdx].pt;
    points0.push_back({p.x, p.y});
    points1.push_back({q.x, q.y});
  }
  if (options.patch_refinement && !points0.empty()) {
    RefineMatchesOnPatches(ToFloatImage(a), ToFloatImage(b), points0, &points1);
  }
  out.reserve(points0.size());
  for (size_t i = 0; i < points0.size(); ++i) {
    // OpenCV's pixel centres are hloc's; scaling maps COLMAP coordinates (pixel corners) exactly.
    const double x0 = points0[i].x, y0 = points0[i].y, x1 = points1[i].x, y1 = points1[i].y;
    out.push_back({sa * HlocToColmap(x0), sa * HlocToColmap(y0), sb * HlocToColmap(x1), sb * HlocToColmap(y1)});
  }
  return out;
}

}  // namespace cgmatch

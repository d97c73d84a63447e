#include "localization/evaluation/sift_baseline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "db_io/testing.h"

namespace cgmatch {
namespace {

using testing::TempDir;

// A blurred random texture and its image under a known rotation, scale and sub-pixel shift.
struct RotatedPair {
  TempDir dir;
  cv::Mat motion;  // 2×3, first-image pixel centres → second's (OpenCV's integer-centre convention).
  RotatedPair(double angle_deg, double scale) {
    cv::Mat noise(360, 480, CV_32F);
    cv::RNG rng(7);
    rng.fill(noise, cv::RNG::UNIFORM, 0, 1);
    cv::Mat texture;
    cv::GaussianBlur(noise, texture, cv::Size(0, 0), 2.5);
    cv::normalize(texture, texture, 0, 255, cv::NORM_MINMAX);
    texture.convertTo(texture, CV_8U);
    motion = cv::getRotationMatrix2D(cv::Point2f(240, 180), angle_deg, scale);
    motion.at<double>(0, 2) += 0.37;
    motion.at<double>(1, 2) -= 0.21;
    cv::Mat warped;
    cv::warpAffine(texture, warped, motion, texture.size(), cv::INTER_CUBIC, cv::BORDER_REFLECT);
    cv::imwrite(dir.File("a.png"), texture);
    cv::imwrite(dir.File("b.png"), warped);
  }
  // Median distance of the second points from where the motion puts the first, over the
  // matches whose points lie away from the reflected border.
  double MedianError(const std::vector<PointMatch>& matches) const {
    std::vector<double> errors;
    for (const auto& colmap : matches) {
      // The motion is in OpenCV's pixel centres, hloc's convention.
      const PointMatch m{ColmapToHloc(colmap.x0), ColmapToHloc(colmap.y0), ColmapToHloc(colmap.x1),
                         ColmapToHloc(colmap.y1)};
      if (m.x1 < 20 || m.y1 < 20 || m.x1 > 460 || m.y1 > 340) continue;
      const double x = motion.at<double>(0, 0) * m.x0 + motion.at<double>(0, 1) * m.y0 + motion.at<double>(0, 2);
      const double y = motion.at<double>(1, 0) * m.x0 + motion.at<double>(1, 1) * m.y0 + motion.at<double>(1, 2);
      errors.push_back(std::hypot(x - m.x1, y - m.y1));
    }
    if (errors.empty()) return 1e9;
    std::nth_element(errors.begin(), errors.begin() + errors.size() / 2, errors.end());
    return errors[errors.size() / 2];
  }
};

// SIFT's own sub-pixel localisation (a quadratic fit of the DoG extremum) against the
// network's patch refinement on the same matches, under rotation and scale.
TEST(SiftBaseline, PatchRefinementSharpensRotatedMatches) {
  const RotatedPair pair(25, 0.85);
  const auto plain = SiftMatches(pair.dir.File("a.png"), pair.dir.File("b.png"));
  SiftOptions options;
  options.patch_refinement = true;
  const auto refined = SiftMatches(pair.dir.File("a.png"), pair.dir.File("b.png"), options);
  ASSERT_GT(plain.size(), 100u);
  ASSERT_EQ(refined.size(), plain.size());
  const double before = pair.MedianError(plain), after = pair.MedianError(refined);
  std::printf("median error: SIFT %.3f px, refined %.3f px (%zu matches)\n", before, after, plain.size());
  EXPECT_LT(after, 0.6 * before);
  EXPECT_LT(before, 0.3);  // Measured 0.158 px: a half-pixel slip between conventions would be 0.7.
}

TEST(SiftBaseline, DownscaledMatchesComeBackAtFullResolution) {
  const RotatedPair pair(10, 1.0);
  SiftOptions options;
  options.resize_max = 240;  // Half size.
  const auto matches = SiftMatches(pair.dir.File("a.png"), pair.dir.File("b.png"), options);
  ASSERT_GT(matches.size(), 20u);
  EXPECT_LT(pair.MedianError(matches), 1.5);
  EXPECT_THROW(SiftMatches(pair.dir.File("missing.png"), pair.dir.File("b.png")), std::runtime_error);
}

}  // namespace
}  // namespace cgmatch

#include "localization/evaluation/homography_evaluation.h"

#include <gtest/gtest.h>

namespace cgmatch {
namespace {

TEST(HomographyEvaluation, AucOfKnownErrors) {
  // Errors 1 and 3 of two pairs: recall 0.5 from 1 to 3, 1 after 3.
  const auto auc = ErrorAuc({1, 3}, {2, 4});
  EXPECT_NEAR(auc[0], (1 * 0.5) / 2, 1e-12);
  EXPECT_NEAR(auc[1], (2 * 0.5 + 1 * 1.0) / 4, 1e-12);
  EXPECT_EQ(ErrorAuc({}, {3})[0], 0);
}

// H maps 0-based pixel centres (Oxford's); matches come in COLMAP's convention.
std::vector<PointMatch> ExactMatches(const Matrix3& H) {
  std::vector<PointMatch> matches;
  for (int y = 10; y < 300; y += 37) {
    for (int x = 10; x < 400; x += 41) {
      const auto p = ApplyHomography(H, x, y);
      matches.push_back({HlocToColmap(double(x)), HlocToColmap(double(y)), HlocToColmap(p[0]), HlocToColmap(p[1])});
    }
  }
  return matches;
}

TEST(HomographyEvaluation, ExactMatchesGiveFullAccuracyAndZeroCornerError) {
  const Matrix3 H{1.1, 0.05, 10, -0.02, 0.95, -5, 1e-4, 0, 1};
  std::vector<PointMatch> matches = ExactMatches(H);
  matches.push_back({5, 5, 300, 200});  // One outlier.
  const auto r = EvaluateHomographyPair(matches, H, 400, 300, HomographyEvalOptions{});
  EXPECT_NEAR(r.mma[0], 1.0 - 1.0 / matches.size(), 1e-12);
  EXPECT_LT(r.corner_error, 0.05);
}

// Matches half a pixel off in the second image (a convention slip) fail MMA at 0.5 px.
TEST(HomographyEvaluation, AHalfPixelSlipIsMeasured) {
  const Matrix3 H{1.1, 0.05, 10, -0.02, 0.95, -5, 1e-4, 0, 1};
  std::vector<PointMatch> slipped = ExactMatches(H);
  for (auto& m : slipped) m.x1 = ColmapToHloc(m.x1), m.y1 = ColmapToHloc(m.y1);
  HomographyEvalOptions options;
  options.mma_thresholds = {0.5, 1};
  const auto r = EvaluateHomographyPair(slipped, H, 400, 300, options);
  EXPECT_EQ(r.mma[0], 0.0);  // sqrt(0.5) px off.
  EXPECT_EQ(r.mma[1], 1.0);
}

}  // namespace
}  // namespace cgmatch

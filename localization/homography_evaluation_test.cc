#include "localization/homography_evaluation.h"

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

TEST(HomographyEvaluation, ExactMatchesGiveFullAccuracyAndZeroCornerError) {
  const Matrix3 H{1.1, 0.05, 10, -0.02, 0.95, -5, 1e-4, 0, 1};
  std::vector<PointMatch> matches;
  for (int y = 10; y < 300; y += 37) {
    for (int x = 10; x < 400; x += 41) {
      const double w = H[6] * x + H[7] * y + H[8];
      matches.push_back({double(x), double(y), (H[0] * x + H[1] * y + H[2]) / w, (H[3] * x + H[4] * y + H[5]) / w});
    }
  }
  matches.push_back({5, 5, 300, 200});  // One outlier.
  const auto r = EvaluateHomographyPair(matches, H, 400, 300, HomographyEvalOptions{});
  EXPECT_NEAR(r.mma[0], 1.0 - 1.0 / matches.size(), 1e-12);
  EXPECT_LT(r.corner_error, 0.05);
}

}  // namespace
}  // namespace cgmatch

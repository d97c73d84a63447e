#include "localization/colmap_logging.h"

#include <glog/logging.h>
#include <gtest/gtest.h>
#include <optim/ransac.h>

namespace cgmatch {
namespace {

// The check that a query list with a focal length of -1e30 used to reach (a fuzzer's
// find): COLMAP's RANSAC options with a non-positive pixel threshold.
void CheckRansacWithZeroThreshold() {
  InstallColmapLogging();
  colmap::RANSACOptions options;
  options.max_error = 0;
  options.Check();
}

TEST(ColmapLoggingDeathTest, AFailedColmapCheckIsOneLineAndExitCodeOne) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(CheckRansacWithZeroThreshold(), ::testing::ExitedWithCode(1),
              "^cgmatch: error: the COLMAP library stopped on an input it cannot handle: Check failed: max_error > 0 "
              "\\(0 vs\\. 0\\) *\\(ransac\\.h:[0-9]+\\)\n$");
}

TEST(ColmapLoggingDeathTest, WarningsStayOneLineAndTheProcessGoesOn) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        InstallColmapLogging();
        LOG(WARNING) << "something odd";
        LOG(INFO) << "not shown";
        std::fprintf(stderr, "still running\n");
        std::exit(3);
      },
      ::testing::ExitedWithCode(3), "^cgmatch: warning \\(COLMAP\\): something odd\nstill running\n$");
}

}  // namespace
}  // namespace cgmatch

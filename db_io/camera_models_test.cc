#include "db_io/camera_models.h"

#include <gtest/gtest.h>

namespace cgmatch {
namespace {

TEST(CameraModels, DefaultIsColmapSimpleRadialWithPriorFactor) {
  const Camera c = CameraFromImageSize("SIMPLE_RADIAL", 640, 480, std::nullopt);
  EXPECT_EQ(c.model_id, 2);
  EXPECT_EQ(c.params, (std::vector<double>{1.2 * 640, 320, 240, 0}));
  EXPECT_FALSE(c.has_prior_focal_length);
}

TEST(CameraModels, ExifFocalBecomesAPrior) {
  const Camera c = CameraFromImageSize("PINHOLE", 100, 200, 150.0);
  EXPECT_EQ(c.model_id, 1);
  EXPECT_EQ(c.params, (std::vector<double>{150, 150, 50, 100}));
  EXPECT_TRUE(c.has_prior_focal_length);
}

TEST(CameraModels, ParameterCountsFollowColmap) {
  EXPECT_EQ(CameraModelByName("SIMPLE_PINHOLE").num_params, 3);
  EXPECT_EQ(CameraModelByName("OPENCV").num_params, 8);
  EXPECT_EQ(CameraModelById(10).name, std::string("THIN_PRISM_FISHEYE"));
  EXPECT_EQ(InitializeCameraParams(CameraModelByName("OPENCV"), 10, 4, 2),
            (std::vector<double>{10, 10, 2, 1, 0, 0, 0, 0}));
  EXPECT_EQ(InitializeCameraParams(CameraModelByName("FOV"), 10, 4, 2), (std::vector<double>{10, 10, 2, 1, 1e-2}));
}

TEST(CameraModels, RejectsBadInput) {
  EXPECT_THROW(CameraModelByName("PINHOLE_X"), std::invalid_argument);
  EXPECT_THROW(CameraModelById(42), std::invalid_argument);
  EXPECT_THROW(CameraFromParams("PINHOLE", 10, 10, {1, 2, 3}), std::invalid_argument);
  EXPECT_THROW(CameraFromImageSize("PINHOLE", 0, 10, std::nullopt), std::invalid_argument);
}

}  // namespace
}  // namespace cgmatch

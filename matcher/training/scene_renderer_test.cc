#include "matcher/rendering/scene_renderer.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "matcher/rendering/rendered_pairs.h"
#include "matcher/training/supervision.h"

namespace cgmatch {
namespace {

// A textured wall y = 0 spanning x, z in [-5, 5], and a box in front of it.
PlanarScene WallAndBox() {
  std::mt19937_64 rng(1);
  PlanarScene scene = RandomScene({}, {0, 0.3, 1.0, 2.0}, rng);  // Noise textures, no boxes.
  scene.faces.clear();
  scene.faces.push_back({{-5, 0, -5}, {10, 0, 0}, {0, 0, 10}, 0, 3});
  AddBox(&scene, {1.5, -1.5, 0}, {0.5, 0.5, 0.5}, 0.3, 1, 1);
  return scene;
}

PinholeCamera Camera() { return {160, 120, 150, 150, 79.5, 59.5}; }

TEST(SceneRenderer, DepthOfAFrontoParallelWallIsItsDistance) {
  const PlanarScene scene = WallAndBox();
  const ViewPose pose = LookAt({-1.5, -5, 0}, {-1.5, 0, 0}, Eigen::Vector3d::UnitZ());
  const RenderedView view = RenderView(scene, Camera(), pose);
  // The left part of the image sees only the wall, 5 m away along the optical axis.
  for (int r = 0; r < 120; r += 17) {
    for (int c = 0; c < 40; c += 13) EXPECT_NEAR(view.depth.at<float>(r, c), 5.0, 1e-4) << r << "," << c;
  }
  double lo, hi;
  cv::minMaxLoc(view.image, &lo, &hi);
  EXPECT_GE(lo, 0);
  EXPECT_LE(hi, 1);
  EXPECT_GT(hi - lo, 0.3);  // Textured, not flat.
}

TEST(SceneRenderer, ReprojectionAgreesWithAnIndependentRayPlaneIntersection) {
  const PlanarScene scene = WallAndBox();
  const PinholeCamera camera = Camera();
  const ViewPose pose0 = LookAt({-2, -5, 0.5}, {-2, 0, 0}, Eigen::Vector3d::UnitZ());
  const ViewPose pose1 = LookAt({-1.2, -4.5, 0.3}, {-1.8, 0, 0.2}, Eigen::Vector3d(0.1, 0, 1));
  const RenderedView v0 = RenderView(scene, camera, pose0), v1 = RenderView(scene, camera, pose1);
  int checked = 0;
  for (int r = 5; r < 120; r += 23) {
    for (int c = 5; c < 60; c += 11) {
      // The wall point seen through pixel (c, r): intersect the ray with y = 0 by hand.
      const Eigen::Vector3d ray = pose0.R.transpose() * Eigen::Vector3d((c - camera.cx) / camera.fx, (r - camera.cy) / camera.fy, 1);
      const Eigen::Vector3d X = pose0.Centre() + ray * (-pose0.Centre().y() / ray.y());
      const Eigen::Vector3d x1 = pose1.R * X + pose1.t;
      const Eigen::Vector2d expected(camera.fx * x1.x() / x1.z() + camera.cx, camera.fy * x1.y() / x1.z() + camera.cy);
      Eigen::Vector2d q;
      if (!ReprojectWithDepth({c, r}, v0.depth, camera, pose0, v1.depth, camera, pose1, 0.2, &q)) continue;
      EXPECT_NEAR((q - expected).norm(), 0, 1e-3) << r << "," << c;
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);
}

TEST(SceneRenderer, OccludedPointsHaveNoCorrespondence) {
  const PlanarScene scene = WallAndBox();
  const PinholeCamera camera = Camera();
  // View 0 looks at the wall behind the box from the side, view 1 straight through the box.
  const ViewPose pose0 = LookAt({5, -5, 0}, {1.5, 0, 0}, Eigen::Vector3d::UnitZ());
  const ViewPose pose1 = LookAt({1.5, -6, 0}, {1.5, 0, 0}, Eigen::Vector3d::UnitZ());
  const RenderedView v0 = RenderView(scene, camera, pose0), v1 = RenderView(scene, camera, pose1);
  // The wall point (1.5, 0, 0) is hidden by the box from view 1; find its pixel in view 0.
  const Eigen::Vector3d x0 = pose0.R * Eigen::Vector3d(1.5, 0, 0) + pose0.t;
  const Eigen::Vector2d p(std::round(camera.fx * x0.x() / x0.z() + camera.cx), std::round(camera.fy * x0.y() / x0.z() + camera.cy));
  ASSERT_NEAR(v0.depth.at<float>(static_cast<int>(p.y()), static_cast<int>(p.x())), x0.z(), 0.05);  // View 0 sees the wall there.
  Eigen::Vector2d q;
  EXPECT_FALSE(ReprojectWithDepth(p, v0.depth, camera, pose0, v1.depth, camera, pose1, 0.2, &q));
  EXPECT_NEAR(q.x(), 79.5, 1.0);  // It does land in view 1, on the box.
}

// The depth ground truth of rendered pairs (boxes, or rooms with indoor_fraction 1) goes back
// and forth within a pixel and links pixels of like intensity: at most `intensity_ratio` of
// the difference between unrelated pixels (rooms: a light that may move, low-texture walls).
void ExpectConsistentGroundTruth(double indoor_fraction, double intensity_ratio) {
  std::vector<cv::Mat> photos;  // Procedural textures only (no files in unit tests).
  HomographyPairOptions options;
  options.max_brightness = options.max_contrast = options.max_gamma = options.max_blur_sigma = 0;
  options.max_noise_std = options.jpeg_probability = 0;
  options.indoor_fraction = indoor_fraction;
  const RenderedPairSampler sampler(photos, options, 3);
  int pairs_with_overlap = 0;
  for (uint64_t k = 0; k < 4; ++k) {
    const TrainingPair pair = sampler.Sample(k);
    ASSERT_TRUE(pair.depth.has_value());
    const TrainingPair again = sampler.Sample(k);
    EXPECT_EQ(cv::norm(pair.image0, again.image0, cv::NORM_INF), 0);  // Deterministic.
    std::vector<float> grid;
    for (int r = 4; r < options.height; r += 8) {
      for (int c = 4; c < options.width; c += 8) grid.insert(grid.end(), {static_cast<float>(c), static_cast<float>(r)});
    }
    const torch::Tensor points = torch::from_blob(grid.data(), {static_cast<int64_t>(grid.size() / 2), 2}).clone();
    const torch::Tensor forward = WarpByDepth(points, *pair.depth, false);
    const torch::Tensor back = WarpByDepth(forward, *pair.depth, true);
    const torch::Tensor valid = torch::isfinite(forward).all(1) & torch::isfinite(back).all(1);
    const int64_t n = valid.sum().item<int64_t>();
    if (n < 50) continue;
    ++pairs_with_overlap;
    // Back and forth lands within a pixel (the depth is looked up at the nearest pixel),
    // except next to depth edges whose two sides pass the 20 % depth check (as in ELoFTR).
    const torch::Tensor cycle = (back.index({valid}) - points.index({valid})).norm(2, 1);
    EXPECT_GT((cycle < 1.5).to(torch::kFloat64).mean().item<double>(), 0.9) << "pair " << k;
    // Intensities agree at corresponding points, far better than at random ones.
    const auto f = forward.index({valid}), p = points.index({valid});
    double same = 0, shuffled = 0;
    for (int64_t i = 0; i < n; ++i) {
      cv::Mat patch;
      cv::getRectSubPix(pair.image1, {1, 1}, {f[i][0].item<float>(), f[i][1].item<float>()}, patch);
      const float a = pair.image0.at<float>(static_cast<int>(p[i][1].item<float>()), static_cast<int>(p[i][0].item<float>()));
      const auto j = (i * 7919 + 13) % n;
      const float b = pair.image0.at<float>(static_cast<int>(p[j][1].item<float>()), static_cast<int>(p[j][0].item<float>()));
      same += std::abs(a - patch.at<float>(0, 0));
      shuffled += std::abs(b - patch.at<float>(0, 0));
    }
    EXPECT_LT(same / n, intensity_ratio * shuffled / n) << "pair " << k;
  }
  EXPECT_GE(pairs_with_overlap, 3);
}

TEST(RenderedPairs, GroundTruthIsPhotoConsistentAndCycleConsistent) { ExpectConsistentGroundTruth(0, 0.5); }

TEST(RenderedPairs, RoomsGroundTruthIsPhotoConsistentAndCycleConsistent) { ExpectConsistentGroundTruth(1, 0.7); }

}  // namespace
}  // namespace cgmatch

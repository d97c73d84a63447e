#include "matcher/rendering/rendered_pairs.h"

#include <cmath>

#include "matcher/rendering/indoor_scenes.h"

namespace cgmatch {

RenderedPairSampler::RenderedPairSampler(const std::vector<cv::Mat>& photos, const HomographyPairOptions& options,
                                         unsigned seed)
    : photos_(photos), options_(options), seed_(seed) {
  options_.Check();
}

TrainingPair RenderedPairSampler::SampleIndoor(std::mt19937_64& rng) const {
  std::uniform_real_distribution<double> u01(0, 1);
  IndoorRoom room;
  const PlanarScene scene = IndoorScene(photos_, rng, &room);
  PinholeCamera camera;
  camera.width = options_.width;
  camera.height = options_.height;
  camera.fx = camera.fy = options_.width * (0.6 + 0.4 * u01(rng));  // 64-80 deg across: room cameras.
  camera.cx = (camera.width - 1) / 2.0;
  camera.cy = (camera.height - 1) / 2.0;
  const IndoorViews views = IndoorViewPair(room, {}, rng);
  DepthGeometry geometry;
  geometry.camera0 = geometry.camera1 = camera;
  geometry.pose0 = views.pose0;
  geometry.pose1 = views.pose1;
  RenderedView view0 = RenderView(scene, camera, views.pose0, views.light0);
  RenderedView view1 = RenderView(scene, camera, views.pose1, views.light1);
  geometry.depth0 = view0.depth;
  geometry.depth1 = view1.depth;
  TrainingPair pair;
  pair.image0 = PhotometricAugment(cv::min(view0.image, 1.0), options_, rng);
  pair.image1 = PhotometricAugment(cv::min(view1.image, 1.0), options_, rng);
  pair.depth = std::move(geometry);
  return pair;
}

TrainingPair RenderedPairSampler::Sample(uint64_t index) const {
  std::mt19937_64 rng((static_cast<uint64_t>(seed_) << 32) ^ (index * 0xD1B54A32D192ED03ull) ^ 0x5bd1e995ull);
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  if (options_.indoor_fraction > 0 && u01(rng) < options_.indoor_fraction) return SampleIndoor(rng);
  RandomSceneOptions scene_options;
  scene_options.num_boxes = 3 + static_cast<int>(u01(rng) * 5);
  const PlanarScene scene = RandomScene(photos_, scene_options, rng);

  PinholeCamera camera;
  camera.width = options_.width;
  camera.height = options_.height;
  camera.fx = camera.fy = options_.width * (0.8 + 0.5 * u01(rng));
  camera.cx = (camera.width - 1) / 2.0;
  camera.cy = (camera.height - 1) / 2.0;
  // View 0 looks at a point among the boxes from 4-7 m in front, 20-60 cm of elevation per
  // metre; view 1 moves 0.3-1.5 m and looks at a point near the first target, which gives
  // 5-25 degrees of rotation and the parallax of a walking camera.
  const Eigen::Vector3d target0(u(rng), u(rng), 0.3 + 0.9 * u01(rng));
  const double azimuth = u(rng) * M_PI / 3, distance = 4 + 3 * u01(rng), elevation = 0.2 + 0.4 * u01(rng);
  const Eigen::Vector3d centre0 =
      target0 + distance * Eigen::Vector3d(std::sin(azimuth), -std::cos(azimuth), elevation).normalized();
  Eigen::Vector3d step(u(rng), u(rng), 0.3 * u(rng));
  step = step.normalized() * (0.3 + 1.2 * u01(rng));
  const Eigen::Vector3d target1 = target0 + 0.3 * Eigen::Vector3d(u(rng), u(rng), u(rng));
  // A little roll on the second view (the homography data covers large in-plane rotation).
  const double roll = 0.15 * u(rng);
  const Eigen::Vector3d up(std::sin(roll), 0, std::cos(roll));

  DepthGeometry geometry;
  geometry.camera0 = geometry.camera1 = camera;
  geometry.pose0 = LookAt(centre0, target0, Eigen::Vector3d::UnitZ());
  geometry.pose1 = LookAt(centre0 + step, target1, up);
  RenderedView view0 = RenderView(scene, camera, geometry.pose0);
  RenderedView view1 = RenderView(scene, camera, geometry.pose1);
  geometry.depth0 = view0.depth;
  geometry.depth1 = view1.depth;

  TrainingPair pair;
  pair.image0 = PhotometricAugment(view0.image, options_, rng);
  pair.image1 = PhotometricAugment(view1.image, options_, rng);
  pair.depth = std::move(geometry);
  return pair;
}

}  // namespace cgmatch

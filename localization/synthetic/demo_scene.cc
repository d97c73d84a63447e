#include "localization/synthetic/demo_scene.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <stdexcept>

#include "db_io/camera_models.h"
#include "db_io/points.h"
#include "localization/synthetic/rendered_poses.h"
#include "localization/synthetic/synthetic_scene.h"
#include "matcher/gray_images.h"
#include "matcher/rendering/homography_pairs.h"
#include "matcher/rendering/scene_renderer.h"

namespace cgmatch {

std::vector<std::string> RenderDemoScene(const DemoSceneOptions& options) {
  namespace fs = std::filesystem;
  if (options.num_views < 2) throw std::invalid_argument("the demo scene needs at least 2 views");
  const std::vector<cv::Mat> photos =
      options.photo_path.empty() ? std::vector<cv::Mat>{} : ReadGrayPhotos(ListPhotos(options.photo_path));
  std::mt19937_64 rng(options.seed);
  RandomSceneOptions scene_options;
  scene_options.num_boxes = 6;
  const PlanarScene scene = RandomScene(photos, scene_options, rng);
  const PinholeCamera camera{640, 480, 500, 500, 319.5, 239.5};
  const Eigen::Vector3d target(0, 0, 0.6);
  fs::create_directories(fs::path(options.output_path) / "images");
  std::vector<std::pair<std::string, CameraPose>> posed;
  for (int i = 0; i < options.num_views; ++i) {
    // An 80-degree arc 7 m in front of the boxes, slightly above them.
    const double azimuth = (-40.0 + 80.0 * i / (options.num_views - 1)) * M_PI / 180.0;
    const Eigen::Vector3d centre = target + 7.0 * Eigen::Vector3d(std::sin(azimuth), -std::cos(azimuth), 0.35).normalized();
    const ViewPose pose = LookAt(centre, target, Eigen::Vector3d::UnitZ());
    const RenderedView view = RenderView(scene, camera, pose);
    char name[32];
    std::snprintf(name, sizeof(name), "view_%02d.png", i);
    cv::Mat bytes;
    view.image.convertTo(bytes, CV_8U, 255);
    const std::string path = (fs::path(options.output_path) / "images" / name).string();
    if (!cv::imwrite(path, bytes)) throw std::runtime_error(path + ": cannot write image");
    posed.emplace_back(name, ToCameraPose(pose));
  }
  // The renderer puts the first pixel's centre at (0, 0), as hloc does (db_io/points.h).
  const Camera colmap_camera = CameraFromParams("PINHOLE", camera.width, camera.height,
                                                {camera.fx, camera.fy, HlocToColmap(camera.cx), HlocToColmap(camera.cy)});
  WritePosedModel((fs::path(options.output_path) / "gt_model").string(), colmap_camera, posed);
  std::vector<std::string> names;
  for (const auto& [name, pose] : posed) names.push_back(name);
  return names;
}

}  // namespace cgmatch

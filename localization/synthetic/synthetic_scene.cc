#include "localization/synthetic/synthetic_scene.h"

#include <base/pose.h>
#include <base/projection.h>
#include <base/reconstruction.h>
#include <util/bitmap.h>

#include <filesystem>
#include <map>
#include <random>
#include <stdexcept>

#include "localization/reference_model.h"

namespace cgmatch {
namespace fs = std::filesystem;

void SyntheticMatchOptions::Check() const {
  if (num_points < 1) throw std::invalid_argument("num_points must be >= 1");
  if (noise_px < 0 || outlier_ratio < 0) throw std::invalid_argument("noise and outlier ratio must be >= 0");
}

namespace {

// Least-squares point closest to all optical axes: where converging cameras look.
Eigen::Vector3d CommonFocus(const colmap::Reconstruction& model) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& [id, image] : model.Images()) {
    const Eigen::Vector3d c = image.ProjectionCenter();
    const Eigen::Vector3d d = image.ViewingDirection().normalized();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P;
    b += P * c;
  }
  return A.ldlt().solve(b);
}

}  // namespace

std::vector<PairMatches> SynthesizeMatches(const std::string& model_path, const std::vector<ImagePair>& pairs,
                                           const SyntheticMatchOptions& options) {
  options.Check();
  CheckModelFolder(model_path);
  colmap::Reconstruction model;
  model.Read(model_path);
  std::map<std::string, const colmap::Image*> by_name;
  for (const auto& [id, image] : model.Images()) by_name[image.Name()] = &image;

  const Eigen::Vector3d focus = CommonFocus(model);
  double radius = options.scene_radius;
  if (radius <= 0) {
    double mean = 0;
    for (const auto& [id, image] : model.Images()) mean += (image.ProjectionCenter() - focus).norm();
    radius = 0.25 * mean / static_cast<double>(model.NumImages());
  }
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> noise(0, options.noise_px);
  std::vector<Eigen::Vector3d> points;
  while (static_cast<int>(points.size()) < options.num_points) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    if (p.squaredNorm() <= 1) points.push_back(focus + radius * p);
  }
  // Visible projection of every point in every image (NaN when not visible).
  auto project = [&](const colmap::Image& image, const Eigen::Vector3d& X, Eigen::Vector2d* xy) {
    const auto& camera = model.Camera(image.CameraId());
    const Eigen::Matrix3x4d P = image.ProjectionMatrix();
    if (!colmap::HasPointPositiveDepth(P, X)) return false;
    *xy = colmap::ProjectPointToImage(X, P, camera);
    return xy->x() >= 0 && xy->y() >= 0 && xy->x() <= camera.Width() && xy->y() <= camera.Height();
  };
  std::vector<PairMatches> out;
  for (const auto& pair : pairs) {
    const auto it0 = by_name.find(pair.name0), it1 = by_name.find(pair.name1);
    if (it0 == by_name.end() || it1 == by_name.end()) {
      throw std::runtime_error(model_path + ": pair '" + pair.name0 + " " + pair.name1 + "' names an image not in the model");
    }
    const auto& cam0 = model.Camera(it0->second->CameraId());
    const auto& cam1 = model.Camera(it1->second->CameraId());
    PairMatches block{pair, {}};
    for (const auto& X : points) {
      Eigen::Vector2d a, b;
      if (!project(*it0->second, X, &a) || !project(*it1->second, X, &b)) continue;
      auto clampf = [](double v, double hi) { return static_cast<float>(std::clamp(v, 0.0, hi)); };
      block.matches.push_back(RawMatchFromColmap(
          clampf(a.x() + noise(rng), cam0.Width()), clampf(a.y() + noise(rng), cam0.Height()),
          clampf(b.x() + noise(rng), cam1.Width()), clampf(b.y() + noise(rng), cam1.Height()), 1.0f));
    }
    const auto num_outliers = static_cast<size_t>(options.outlier_ratio * static_cast<double>(block.matches.size()));
    std::uniform_real_distribution<float> ux0(0, cam0.Width()), uy0(0, cam0.Height());
    std::uniform_real_distribution<float> ux1(0, cam1.Width()), uy1(0, cam1.Height());
    for (size_t i = 0; i < num_outliers; ++i) {
      block.matches.push_back(RawMatchFromColmap(ux0(rng), uy0(rng), ux1(rng), uy1(rng), 0.5f));
    }
    out.push_back(std::move(block));
  }
  return out;
}

void WriteSyntheticScene(const std::string& output_path, const SyntheticSceneOptions& options) {
  if (options.num_images < 2) throw std::invalid_argument("a synthetic scene needs >= 2 images");
  const fs::path root(output_path);
  fs::create_directories(root / "images");
  fs::create_directories(root / "gt_model");
  colmap::Reconstruction model;
  colmap::Camera camera;
  camera.SetCameraId(1);
  camera.InitializeWithName("PINHOLE", options.focal, options.width, options.height);
  model.AddCamera(camera);
  std::mt19937 rng(options.seed);
  std::uniform_int_distribution<int> pixel(0, 255);
  for (int i = 0; i < options.num_images; ++i) {
    // Cameras on a 4 m ring, 1 m above the ground plane, looking at the origin; 30 degrees apart.
    const double angle = i * (30.0 * M_PI / 180.0);
    const Eigen::Vector3d centre(4 * std::cos(angle), 4 * std::sin(angle), 1.0);
    const Eigen::Vector3d z = (-centre).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;  // world -> camera rows are the camera axes.
    R.row(0) = x;
    R.row(1) = y;
    R.row(2) = z;
    colmap::Image image;
    image.SetImageId(static_cast<colmap::image_t>(i + 1));
    char name[32];
    std::snprintf(name, sizeof(name), "view_%02d.png", i);
    image.SetName(name);
    image.SetCameraId(1);
    image.SetQvec(colmap::RotationMatrixToQuaternion(R));
    image.SetTvec(-R * centre);
    model.AddImage(image);
    model.RegisterImage(image.ImageId());

    colmap::Bitmap bitmap;
    bitmap.Allocate(options.width, options.height, /*as_rgb=*/false);
    for (int yy = 0; yy < options.height; ++yy) {
      for (int xx = 0; xx < options.width; ++xx) {
        const auto v = static_cast<uint8_t>(pixel(rng));
        bitmap.SetPixel(xx, yy, colmap::BitmapColor<uint8_t>(v));
      }
    }
    if (!bitmap.Write((root / "images" / name).string())) {
      throw std::runtime_error((root / "images" / name).string() + ": cannot write image");
    }
  }
  model.WriteText((root / "gt_model").string());
}

void WritePosedModel(const std::string& model_path, const Camera& camera,
                     const std::vector<std::pair<std::string, CameraPose>>& images) {
  colmap::Reconstruction model;
  colmap::Camera c;
  c.SetCameraId(1);
  c.SetModelId(camera.model_id);
  c.SetWidth(camera.width);
  c.SetHeight(camera.height);
  c.SetParams(camera.params);
  model.AddCamera(c);
  colmap::image_t id = 0;
  for (const auto& [name, pose] : images) {
    colmap::Image image;
    image.SetImageId(++id);
    image.SetName(name);
    image.SetCameraId(1);
    image.SetQvec(Eigen::Vector4d(pose.qvec[0], pose.qvec[1], pose.qvec[2], pose.qvec[3]));
    image.SetTvec(Eigen::Vector3d(pose.tvec[0], pose.tvec[1], pose.tvec[2]));
    model.AddImage(image);
    model.RegisterImage(id);
  }
  fs::create_directories(model_path);
  model.WriteText(model_path);
}

}  // namespace cgmatch

#include "matcher/rendering/indoor_scenes.h"

#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace cgmatch {

void IndoorViewOptions::Check() const {
  if (!(min_baseline > 0 && max_baseline >= min_baseline)) throw std::invalid_argument("indoor: bad baseline range");
  if (!(max_roll_deg >= 0 && max_roll_deg <= 90)) throw std::invalid_argument("indoor: max_roll_deg must be in [0, 90]");
  if (!(light_move_probability >= 0 && light_move_probability <= 1)) {
    throw std::invalid_argument("indoor: light_move_probability must be in [0, 1]");
  }
}

namespace {

// Paint, plaster, carpet: the texture's detail kept at a low contrast and often blurred, so a
// wall has little to match on but is not blank.
cv::Mat LowTexture(const cv::Mat& texture, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0, 1);
  cv::Mat out;
  const double sigma = 0.5 + 4 * u01(rng);
  cv::GaussianBlur(texture, out, cv::Size(0, 0), sigma);
  const double mean = cv::mean(out)[0], contrast = 0.05 + 0.25 * u01(rng), level = 0.35 + 0.45 * u01(rng);
  out = (out - mean) * contrast + level;
  return out;
}

bool InsideBox(const IndoorRoom& room, const Eigen::Vector3d& p, double margin) {
  for (size_t k = 0; k < room.box_centres.size(); ++k) {
    const Eigen::Vector3d d = (p - room.box_centres[k]).cwiseAbs();
    // The footprints are tested with their largest half size: boxes are rotated by yaw.
    const double r = std::max(room.box_half_sizes[k].x(), room.box_half_sizes[k].y()) * std::sqrt(2.0) + margin;
    if (d.x() < r && d.y() < r && p.z() < 2 * room.box_half_sizes[k].z() + margin) return true;
  }
  return false;
}

}  // namespace

PlanarScene IndoorScene(const std::vector<cv::Mat>& photos, std::mt19937_64& rng, IndoorRoom* room) {
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  std::uniform_int_distribution<size_t> pick(0, photos.empty() ? 0 : photos.size() - 1);
  PlanarScene scene;
  auto texture = [&](bool low) {
    const cv::Mat t = photos.empty() ? NoiseTexture(rng, 256) : PhotoCrop(photos[pick(rng)], rng, 256);
    scene.textures.push_back(low ? LowTexture(t, rng) : t);
    return static_cast<int>(scene.textures.size() - 1);
  };
  IndoorRoom r;
  r.half_x = 2 + 2 * u01(rng), r.half_y = 2 + 2 * u01(rng), r.height = 2.4 + 0.8 * u01(rng);
  const double hx = r.half_x, hy = r.half_y, h = r.height;
  // Textures at several scales: a tile repeats 1-8 times across a plane.
  auto repeats = [&] { return std::exp(std::log(8.0) * u01(rng)); };
  scene.faces.push_back({{-hx, -hy, 0}, {2 * hx, 0, 0}, {0, 2 * hy, 0}, texture(u01(rng) < 0.6), repeats()});  // Floor.
  scene.faces.push_back({{-hx, -hy, h}, {2 * hx, 0, 0}, {0, 2 * hy, 0}, texture(true), repeats()});  // Ceiling.
  const int wall_texture = texture(true);  // Rooms often have one paint; sometimes a wall differs.
  auto wall = [&] { return u01(rng) < 0.7 ? wall_texture : texture(true); };
  scene.faces.push_back({{-hx, -hy, 0}, {2 * hx, 0, 0}, {0, 0, h}, wall(), repeats()});
  scene.faces.push_back({{-hx, hy, 0}, {2 * hx, 0, 0}, {0, 0, h}, wall(), repeats()});
  scene.faces.push_back({{-hx, -hy, 0}, {0, 2 * hy, 0}, {0, 0, h}, wall(), repeats()});
  scene.faces.push_back({{hx, -hy, 0}, {0, 2 * hy, 0}, {0, 0, h}, wall(), repeats()});
  // Posters, frames and windows: photo texture 1 cm in front of a wall.
  const int posters = 1 + static_cast<int>(u01(rng) * 4);
  for (int k = 0; k < posters; ++k) {
    const double w = 0.4 + 0.9 * u01(rng), ph = 0.3 + 0.7 * u01(rng), z = 0.8 + u01(rng) * (h - 0.9 - ph);
    const int side = static_cast<int>(u01(rng) * 4) % 4;
    const double along = u(rng);
    const int t = texture(false);
    if (side < 2) {  // y = -+hy
      const double y = side == 0 ? -hy + 0.01 : hy - 0.01, x = along * (hx - w / 2 - 0.1) - w / 2;
      scene.faces.push_back({{x, y, z}, {w, 0, 0}, {0, 0, ph}, t, 1});
    } else {  // x = -+hx
      const double x = side == 2 ? -hx + 0.01 : hx - 0.01, y = along * (hy - w / 2 - 0.1) - w / 2;
      scene.faces.push_back({{x, y, z}, {0, w, 0}, {0, 0, ph}, t, 1});
    }
  }
  // Furniture: boxes on the floor, against a wall or free-standing, some low-textured.
  const int boxes = 2 + static_cast<int>(u01(rng) * 5);
  for (int k = 0; k < boxes; ++k) {
    const Eigen::Vector3d half(0.2 + 0.6 * u01(rng), 0.2 + 0.5 * u01(rng), 0.2 + 0.6 * u01(rng));
    const bool against_wall = u01(rng) < 0.6;
    Eigen::Vector3d centre(u(rng) * (hx - 1), u(rng) * (hy - 1), half.z());
    double yaw = u01(rng) * M_PI;
    if (against_wall) {
      if (u01(rng) < 0.5) centre.y() = (u(rng) < 0 ? -1 : 1) * (hy - half.y() - 0.02);
      else centre.x() = (u(rng) < 0 ? -1 : 1) * (hx - half.x() - 0.02);
      yaw = 0;
    }
    AddBox(&scene, centre, half, yaw, texture(u01(rng) < 0.4), 1 + std::floor(u01(rng) * 3));
    r.box_centres.push_back(centre);
    r.box_half_sizes.push_back(half);
  }
  if (room != nullptr) *room = r;
  return scene;
}

IndoorViews IndoorViewPair(const IndoorRoom& room, const IndoorViewOptions& options, std::mt19937_64& rng) {
  options.Check();
  std::uniform_real_distribution<double> u(-1, 1), u01(0, 1);
  const double margin = 0.4;
  auto inside_room = [&](const Eigen::Vector3d& p) {
    return std::abs(p.x()) < room.half_x - margin && std::abs(p.y()) < room.half_y - margin && p.z() > 0.5 &&
           p.z() < room.height - 0.3 && !InsideBox(room, p, 0.15);
  };
  for (int attempt = 0; attempt < 1000; ++attempt) {
    const Eigen::Vector3d centre0(u(rng) * (room.half_x - margin), u(rng) * (room.half_y - margin), 1.0 + 0.8 * u01(rng));
    if (!inside_room(centre0)) continue;
    // A point across the room, from the floor to above eye level.
    const Eigen::Vector3d target(u(rng) * room.half_x, u(rng) * room.half_y, 0.2 + 1.8 * u01(rng));
    if ((target - centre0).head<2>().norm() < 1.5) continue;
    Eigen::Vector3d step(u(rng), u(rng), 0.25 * u(rng));
    step = step.normalized() * (options.min_baseline + (options.max_baseline - options.min_baseline) * u01(rng));
    const Eigen::Vector3d centre1 = centre0 + step;
    if (!inside_room(centre1) || (target - centre1).head<2>().norm() < 1.0) continue;
    const Eigen::Vector3d target1 = target + 0.4 * Eigen::Vector3d(u(rng), u(rng), 0.5 * u(rng));
    const double roll0 = 0.1 * u(rng), roll1 = options.max_roll_deg * M_PI / 180 * u(rng);
    IndoorViews v;
    v.pose0 = LookAt(centre0, target, Eigen::Vector3d::UnitZ());
    v.pose1 = LookAt(centre1, target1, Eigen::Vector3d::UnitZ());
    // Roll about each camera's own optical axis.
    v.pose0.R = Eigen::AngleAxisd(roll0, Eigen::Vector3d::UnitZ()).toRotationMatrix() * v.pose0.R;
    v.pose0.t = -v.pose0.R * centre0;
    v.pose1.R = Eigen::AngleAxisd(roll1, Eigen::Vector3d::UnitZ()).toRotationMatrix() * v.pose1.R;
    v.pose1.t = -v.pose1.R * centre1;
    // A ceiling lamp; it moves (or another is switched on) between the views at random.
    auto lamp = [&] {
      PointLight light;
      light.position = Eigen::Vector3d(u(rng) * room.half_x * 0.8, u(rng) * room.half_y * 0.8, room.height - 0.2);
      light.ambient = 0.35 + 0.3 * u01(rng);
      light.strength = 0.6 + 0.8 * u01(rng);
      light.falloff = 2 + 2 * u01(rng);
      return light;
    };
    v.light0 = lamp();
    v.light1 = u01(rng) < options.light_move_probability ? lamp() : v.light0;
    return v;
  }
  throw std::runtime_error("indoor: no camera pair fits the room");
}

}  // namespace cgmatch

#include "matcher/rendering/scene_renderer.h"

#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace cgmatch {
namespace {

// Bilinear lookup with wrap-around (textures tile).
float SampleTexture(const cv::Mat& texture, double a, double b, double repeats) {
  const double x = a * repeats * texture.cols - 0.5, y = b * repeats * texture.rows - 0.5;
  const double fx = std::floor(x), fy = std::floor(y);
  const double wx = x - fx, wy = y - fy;
  auto at = [&](long r, long c) {
    r %= texture.rows;
    c %= texture.cols;
    if (r < 0) r += texture.rows;
    if (c < 0) c += texture.cols;
    return texture.at<float>(static_cast<int>(r), static_cast<int>(c));
  };
  const long x0 = static_cast<long>(fx), y0 = static_cast<long>(fy);
  return static_cast<float>((1 - wy) * ((1 - wx) * at(y0, x0) + wx * at(y0, x0 + 1)) +
                            wy * ((1 - wx) * at(y0 + 1, x0) + wx * at(y0 + 1, x0 + 1)));
}

// Nearest hit of the ray centre + s * dir (s > 0) with any face: distance along dir and
// the face's (a, b), or s = inf.
struct Hit {
  double s = std::numeric_limits<double>::infinity();
  int face = -1;
  double a = 0, b = 0;
};

struct FaceCache {
  Eigen::Vector3d normal;  // u x v (not normalized).
  Eigen::Matrix<double, 2, 3> to_ab;  // (a, b) of a point on the plane, relative to origin.
};

std::vector<FaceCache> Precompute(const PlanarScene& scene) {
  std::vector<FaceCache> cache;
  for (const auto& f : scene.faces) {
    FaceCache c;
    c.normal = f.u.cross(f.v);
    Eigen::Matrix<double, 3, 2> basis;
    basis << f.u, f.v;
    c.to_ab = (basis.transpose() * basis).inverse() * basis.transpose();
    cache.push_back(c);
  }
  return cache;
}

Hit Cast(const PlanarScene& scene, const std::vector<FaceCache>& cache, const Eigen::Vector3d& centre,
         const Eigen::Vector3d& dir) {
  Hit hit;
  for (size_t k = 0; k < scene.faces.size(); ++k) {
    const double denom = cache[k].normal.dot(dir);
    if (std::abs(denom) < 1e-12) continue;
    const double s = cache[k].normal.dot(scene.faces[k].origin - centre) / denom;
    if (s <= 1e-6 || s >= hit.s) continue;
    const Eigen::Vector2d ab = cache[k].to_ab * (centre + s * dir - scene.faces[k].origin);
    if (ab.x() < 0 || ab.x() > 1 || ab.y() < 0 || ab.y() > 1) continue;
    hit = {s, static_cast<int>(k), ab.x(), ab.y()};
  }
  return hit;
}

}  // namespace

cv::Mat NoiseTexture(std::mt19937_64& rng, int size) {
  // Sum of blurred noise octaves: blobs at several scales, like natural texture.
  cv::Mat texture = cv::Mat::zeros(size, size, CV_32F);
  std::uniform_real_distribution<float> u(0, 1);
  for (int octave = 0; octave < 4; ++octave) {
    const int cells = 4 << octave;
    cv::Mat coarse(cells, cells, CV_32F);
    for (int r = 0; r < cells; ++r) {
      for (int c = 0; c < cells; ++c) coarse.at<float>(r, c) = u(rng);
    }
    cv::Mat up;
    cv::resize(coarse, up, cv::Size(size, size), 0, 0, cv::INTER_CUBIC);
    texture += up * (1.0 / (1 << octave));
  }
  cv::normalize(texture, texture, 0, 1, cv::NORM_MINMAX);
  return texture;
}

cv::Mat PhotoCrop(const cv::Mat& photo, std::mt19937_64& rng, int size) {
  const int side = std::min({photo.cols, photo.rows, std::max(size, std::min(photo.cols, photo.rows) / 2)});
  std::uniform_int_distribution<int> x(0, photo.cols - side), y(0, photo.rows - side);
  cv::Mat crop;
  cv::resize(photo(cv::Rect(x(rng), y(rng), side, side)), crop, cv::Size(size, size), 0, 0, cv::INTER_AREA);
  return crop;
}


ViewPose LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, const Eigen::Vector3d& up) {
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(up).normalized();
  if (!x.allFinite()) throw std::invalid_argument("LookAt: viewing direction parallel to up");
  const Eigen::Vector3d y = z.cross(x);
  ViewPose pose;
  pose.R.row(0) = x;
  pose.R.row(1) = y;
  pose.R.row(2) = z;
  pose.t = -pose.R * centre;
  return pose;
}

static double Shading(const PointLight& light, const FaceCache& face, const Eigen::Vector3d& point) {
  if (light.strength == 0) return 1;
  const Eigen::Vector3d to_light = light.position - point;
  const double d2 = to_light.squaredNorm();
  const double cosine = std::abs(face.normal.dot(to_light)) / (face.normal.norm() * std::sqrt(d2) + 1e-12);
  return light.ambient + light.strength * cosine / (1 + d2 / (light.falloff * light.falloff));
}

RenderedView RenderView(const PlanarScene& scene, const PinholeCamera& camera, const ViewPose& pose,
                        const PointLight& light) {
  const auto cache = Precompute(scene);
  const Eigen::Vector3d centre = pose.Centre();
  const Eigen::Matrix3d to_world = pose.R.transpose();
  RenderedView view;
  view.image = cv::Mat(camera.height, camera.width, CV_32F);
  view.depth = cv::Mat(camera.height, camera.width, CV_32F);
  constexpr float kBackground = 0.5f;
  for (int r = 0; r < camera.height; ++r) {
    for (int c = 0; c < camera.width; ++c) {
      float sum = 0;
      // 2x2 supersampling for the image; depth from the pixel-centre ray.
      for (int sy = 0; sy < 2; ++sy) {
        for (int sx = 0; sx < 2; ++sx) {
          const double x = c - 0.25 + 0.5 * sx, y = r - 0.25 + 0.5 * sy;
          const Eigen::Vector3d dir = to_world * Eigen::Vector3d((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1);
          const Hit hit = Cast(scene, cache, centre, dir);
          sum += hit.face < 0 ? kBackground
                              : static_cast<float>(
                                    SampleTexture(scene.textures[scene.faces[hit.face].texture], hit.a, hit.b,
                                                  scene.faces[hit.face].repeats) *
                                    Shading(light, cache[hit.face], centre + hit.s * dir));
        }
      }
      view.image.at<float>(r, c) = 0.25f * sum;
      const Eigen::Vector3d dir = to_world * Eigen::Vector3d((c - camera.cx) / camera.fx, (r - camera.cy) / camera.fy, 1);
      const Hit hit = Cast(scene, cache, centre, dir);
      // dir has camera z = 1, so the ray parameter is the depth.
      view.depth.at<float>(r, c) = hit.face < 0 ? 0.f : static_cast<float>(hit.s);
    }
  }
  return view;
}

void AddBox(PlanarScene* scene, const Eigen::Vector3d& centre, const Eigen::Vector3d& half_size, double yaw,
            int texture, double repeats) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d ex = R.col(0) * half_size.x(), ey = R.col(1) * half_size.y(), ez = R.col(2) * half_size.z();
  const Eigen::Vector3d corner = centre - ex - ey - ez;
  // Three faces through the lower corner, three through the opposite one.
  scene->faces.push_back({corner, 2 * ex, 2 * ey, texture, repeats});
  scene->faces.push_back({corner, 2 * ex, 2 * ez, texture, repeats});
  scene->faces.push_back({corner, 2 * ey, 2 * ez, texture, repeats});
  const Eigen::Vector3d far = centre + ex + ey + ez;
  scene->faces.push_back({far, -2 * ex, -2 * ey, texture, repeats});
  scene->faces.push_back({far, -2 * ex, -2 * ez, texture, repeats});
  scene->faces.push_back({far, -2 * ey, -2 * ez, texture, repeats});
}

void RandomSceneOptions::Check() const {
  if (num_boxes < 0) throw std::invalid_argument("scene: num_boxes must be >= 0");
  if (!(box_min > 0 && box_max >= box_min)) throw std::invalid_argument("scene: need 0 < box_min <= box_max");
  if (!(area > 0)) throw std::invalid_argument("scene: area must be positive");
}

PlanarScene RandomScene(const std::vector<cv::Mat>& photos, const RandomSceneOptions& options, std::mt19937_64& rng) {
  options.Check();
  PlanarScene scene;
  std::uniform_int_distribution<size_t> pick(0, photos.empty() ? 0 : photos.size() - 1);
  auto new_texture = [&] {
    scene.textures.push_back(photos.empty() ? NoiseTexture(rng, 256) : PhotoCrop(photos[pick(rng)], rng, 256));
    return static_cast<int>(scene.textures.size() - 1);
  };
  std::uniform_real_distribution<double> u(0, 1);
  const double extent = 4 * options.area;
  // Ground z = 0 and a wall behind the boxes (y = area + 1), both large and tiled.
  scene.faces.push_back({{-extent, -extent, 0}, {2 * extent, 0, 0}, {0, 2 * extent, 0}, new_texture(), 6});
  scene.faces.push_back({{-extent, options.area + 1, 0}, {2 * extent, 0, 0}, {0, 0, extent}, new_texture(), 5});
  for (int k = 0; k < options.num_boxes; ++k) {
    const Eigen::Vector3d half(options.box_min + u(rng) * (options.box_max - options.box_min),
                               options.box_min + u(rng) * (options.box_max - options.box_min),
                               options.box_min + u(rng) * (options.box_max - options.box_min));
    const Eigen::Vector3d centre((2 * u(rng) - 1) * options.area, (2 * u(rng) - 1) * options.area, half.z());
    AddBox(&scene, centre, half, u(rng) * M_PI, new_texture(), 1 + std::floor(u(rng) * 2));
  }
  return scene;
}

bool ReprojectWithDepth(const Eigen::Vector2d& p, const cv::Mat& depth0, const PinholeCamera& camera0,
                        const ViewPose& pose0, const cv::Mat& depth1, const PinholeCamera& camera1,
                        const ViewPose& pose1, double max_relative_depth, Eigen::Vector2d* q) {
  const long c0 = std::lround(p.x()), r0 = std::lround(p.y());
  if (c0 < 0 || r0 < 0 || c0 >= depth0.cols || r0 >= depth0.rows) return false;
  const double d0 = depth0.at<float>(static_cast<int>(r0), static_cast<int>(c0));
  if (!(d0 > 0)) return false;
  const Eigen::Vector3d x0(d0 * (p.x() - camera0.cx) / camera0.fx, d0 * (p.y() - camera0.cy) / camera0.fy, d0);
  const Eigen::Vector3d X = pose0.R.transpose() * (x0 - pose0.t);
  const Eigen::Vector3d x1 = pose1.R * X + pose1.t;
  if (!(x1.z() > 1e-9)) return false;
  *q = {camera1.fx * x1.x() / x1.z() + camera1.cx, camera1.fy * x1.y() / x1.z() + camera1.cy};
  const long c1 = std::lround(q->x()), r1 = std::lround(q->y());
  if (c1 < 0 || r1 < 0 || c1 >= depth1.cols || r1 >= depth1.rows) return false;
  const double d1 = depth1.at<float>(static_cast<int>(r1), static_cast<int>(c1));
  return d1 > 0 && std::abs(d1 - x1.z()) / d1 < max_relative_depth;
}

}  // namespace cgmatch

// A small ray-caster for piecewise-planar scenes: textured boxes standing on a textured
// ground in front of a textured wall, seen by pinhole cameras. It renders the image and
// the depth map of a view, which give ground-truth correspondences and co-visibility the
// way ELoFTR derives them from MegaDepth depth and poses (reprojection + depth check).
// Used for training pairs with real parallax and occlusion, and for `cgmatch demo`.
// No torch, no COLMAP: OpenCV images and Eigen geometry only.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <random>
#include <vector>

namespace cgmatch {

// Pixel coordinates are 0-based pixel centres here: pixel (row r, col c) is (c, r).
struct PinholeCamera {
  int width = 320, height = 256;
  double fx = 300, fy = 300, cx = 159.5, cy = 127.5;
};

struct ViewPose {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // World -> camera.
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d Centre() const { return -R.transpose() * t; }
};

// A camera at `centre` looking at `target`; the image y axis points along -up (upright).
ViewPose LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, const Eigen::Vector3d& up);

// A parallelogram origin + a u + b v for (a, b) in [0, 1]^2, textured by `texture` with
// `repeats` tiles along each edge.
struct TexturedFace {
  Eigen::Vector3d origin, u, v;
  int texture = 0;
  double repeats = 1;
};

struct PlanarScene {
  std::vector<TexturedFace> faces;
  std::vector<cv::Mat> textures;  // CV_32F in [0, 1].
};

struct RenderedView {
  cv::Mat image;  // CV_32F in [0, 1], supersampled 2x2.
  cv::Mat depth;  // CV_32F camera z of the surface at each pixel centre; 0 where nothing is hit.
};

// Diffuse shading by one point light: a surface point X of normal n is scaled by
// ambient + strength * |n . l| / (1 + |X - light|^2 / falloff^2), l the unit direction to the
// light. strength 0 (the default): no shading, the texture as it is.
struct PointLight {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double ambient = 1, strength = 0, falloff = 3;
};

RenderedView RenderView(const PlanarScene& scene, const PinholeCamera& camera, const ViewPose& pose,
                        const PointLight& light = {});

// Adds the six faces of a box with the given centre, half sizes and yaw about the z axis (up).
void AddBox(PlanarScene* scene, const Eigen::Vector3d& centre, const Eigen::Vector3d& half_size, double yaw,
            int texture, double repeats);

struct RandomSceneOptions {
  int num_boxes = 5;
  double box_min = 0.3, box_max = 1.0;  // Half-size range (m).
  double area = 2.5;                    // Boxes stand in [-area, area]^2 on the ground z = 0.
  void Check() const;
};

// A square texture of blurred noise octaves (blobs at several scales, like natural texture).
cv::Mat NoiseTexture(std::mt19937_64& rng, int size);
// A random square crop of `photo` (CV_32F) of at least half its shorter side, resized to size.
cv::Mat PhotoCrop(const cv::Mat& photo, std::mt19937_64& rng, int size);

// Ground, wall and random boxes, each face textured by a random crop of `photos` (CV_32F)
// or, without photos, by procedural noise textures.
PlanarScene RandomScene(const std::vector<cv::Mat>& photos, const RandomSceneOptions& options, std::mt19937_64& rng);

// Where pixel `p` (0-based) of view 0 lands in view 1, using the depth of view 0 at the
// nearest pixel; false when that depth is missing, the point falls outside view 1, or
// view 1 sees another surface there (relative depth difference above `max_relative_depth`,
// ELoFTR's 0.2 check against occlusion).
bool ReprojectWithDepth(const Eigen::Vector2d& p, const cv::Mat& depth0, const PinholeCamera& camera0,
                        const ViewPose& pose0, const cv::Mat& depth1, const PinholeCamera& camera1,
                        const ViewPose& pose1, double max_relative_depth, Eigen::Vector2d* q);

}  // namespace cgmatch

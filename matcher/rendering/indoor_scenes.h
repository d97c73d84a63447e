// Rendered indoor-like scenes (scene_renderer.h) where SIFT and a box-trained matcher are weak:
// a room of large low-texture planes (floor, ceiling, four walls), furniture-like boxes,
// posters of photo texture on the walls, textures at several scales, a point light that may
// move between the views, and two cameras inside the room with a large baseline, a large
// change of viewing direction and in-plane rotation. Used for training pairs
// (rendered_pairs.h, `indoor_fraction`) and the indoor benchmark (`cgmatch evaluate
// generate-indoor`). OpenCV and Eigen only.
#pragma once

#include <random>
#include <vector>

#include "matcher/rendering/scene_renderer.h"

namespace cgmatch {

struct IndoorViewOptions {
  double min_baseline = 0.8, max_baseline = 2.5;  // Metres between the two camera centres.
  double max_roll_deg = 30;                       // In-plane rotation of view 1.
  double light_move_probability = 0.5;            // The light moves between the views.
  void Check() const;
};

// A room and the boxes standing in it (their footprints keep the cameras out of them).
struct IndoorRoom {
  double half_x = 3, half_y = 3, height = 2.7;
  std::vector<Eigen::Vector3d> box_centres, box_half_sizes;
};

// Textures are crops of `photos` (CV_32F), or procedural without photos.
PlanarScene IndoorScene(const std::vector<cv::Mat>& photos, std::mt19937_64& rng, IndoorRoom* room);

struct IndoorViews {
  ViewPose pose0, pose1;
  PointLight light0, light1;
};

// Two views of `room` seen by `camera`: view 0 from inside the room towards a point on its
// far side, view 1 moved by the baseline, looking near the same point, rolled.
IndoorViews IndoorViewPair(const IndoorRoom& room, const IndoorViewOptions& options, std::mt19937_64& rng);

}  // namespace cgmatch

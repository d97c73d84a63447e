// A rendered view's pose (matcher/rendering/scene_renderer.h, world to camera) as the pose of a
// COLMAP image, for the ground-truth models of `cgmatch demo` and the indoor benchmark.
#pragma once

#include <Eigen/Geometry>

#include "db_io/query_list.h"
#include "matcher/rendering/scene_renderer.h"

namespace cgmatch {

inline CameraPose ToCameraPose(const ViewPose& pose) {
  const Eigen::Quaterniond q(pose.R);
  CameraPose p;
  p.qvec = {q.w(), q.x(), q.y(), q.z()};
  p.tvec = {pose.t.x(), pose.t.y(), pose.t.z()};
  return p;
}

}  // namespace cgmatch

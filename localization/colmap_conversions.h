// Conversions between cgmatch's COLMAP-free types (db_io) and the COLMAP library's, for
// the .cc files of localization/ only (it includes COLMAP headers).
#pragma once

#include <base/camera.h>
#include <base/image.h>

#include "db_io/camera_models.h"
#include "db_io/query_list.h"

namespace cgmatch {

inline colmap::Camera ToColmapCamera(const Camera& camera) {
  colmap::Camera c;
  c.SetModelId(camera.model_id);
  c.SetWidth(camera.width);
  c.SetHeight(camera.height);
  c.SetParams(camera.params);
  return c;
}

inline CameraPose PoseOf(const colmap::Image& image) {
  CameraPose pose;
  for (int k = 0; k < 4; ++k) pose.qvec[k] = image.Qvec()(k);
  for (int k = 0; k < 3; ++k) pose.tvec[k] = image.Tvec()(k);
  return pose;
}

}  // namespace cgmatch

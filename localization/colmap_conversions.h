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
  if (camera.camera_id != 0) c.SetCameraId(camera.camera_id);  // 0: not in a database.
  c.SetModelId(camera.model_id);
  c.SetWidth(camera.width);
  c.SetHeight(camera.height);
  c.SetParams(camera.params);
  c.SetPriorFocalLength(camera.has_prior_focal_length);
  return c;
}

inline CameraPose PoseOf(const colmap::Image& image) {
  CameraPose pose;
  for (int k = 0; k < 4; ++k) pose.qvec[k] = image.Qvec()(k);
  for (int k = 0; k < 3; ++k) pose.tvec[k] = image.Tvec()(k);
  return pose;
}

}  // namespace cgmatch

#include "db_io/camera_models.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>

namespace cgmatch {
namespace {

constexpr std::array<CameraModelInfo, 11> kModels = {{
    {0, "SIMPLE_PINHOLE", 3},
    {1, "PINHOLE", 4},
    {2, "SIMPLE_RADIAL", 4},
    {3, "RADIAL", 5},
    {4, "OPENCV", 8},
    {5, "OPENCV_FISHEYE", 8},
    {6, "FULL_OPENCV", 12},
    {7, "FOV", 5},
    {8, "SIMPLE_RADIAL_FISHEYE", 4},
    {9, "RADIAL_FISHEYE", 5},
    {10, "THIN_PRISM_FISHEYE", 12},
}};

// Models whose first two parameters are fx, fy (the others have a single f).
bool HasTwoFocals(int id) { return id == 1 || id == 4 || id == 5 || id == 6 || id == 7 || id == 10; }

}  // namespace

const CameraModelInfo& CameraModelByName(const std::string& name) {
  for (const auto& m : kModels) {
    if (name == m.name) return m;
  }
  std::string known;
  for (const auto& m : kModels) known += std::string(known.empty() ? "" : ", ") + m.name;
  throw std::invalid_argument("unknown camera model '" + name + "' (known: " + known + ")");
}

const CameraModelInfo& CameraModelById(int id) {
  for (const auto& m : kModels) {
    if (m.id == id) return m;
  }
  throw std::invalid_argument("unknown camera model id " + std::to_string(id));
}

std::vector<double> InitializeCameraParams(const CameraModelInfo& model, double focal_length,
                                           uint64_t width, uint64_t height) {
  std::vector<double> params(static_cast<size_t>(model.num_params), 0.0);
  size_t i = 0;
  params[i++] = focal_length;
  if (HasTwoFocals(model.id)) params[i++] = focal_length;
  params[i++] = width / 2.0;
  params[i++] = height / 2.0;
  if (model.id == 7) params[i] = 1e-2;  // FOV's omega must not start at 0.
  return params;
}

Camera CameraFromImageSize(const std::string& model_name, uint64_t width, uint64_t height,
                           std::optional<double> exif_focal_px) {
  if (width == 0 || height == 0) throw std::invalid_argument("camera with an empty image size");
  const auto& model = CameraModelByName(model_name);
  Camera camera;
  camera.model_id = model.id;
  camera.width = width;
  camera.height = height;
  camera.has_prior_focal_length = exif_focal_px.has_value() && *exif_focal_px > 0;
  const double focal = camera.has_prior_focal_length
                           ? *exif_focal_px
                           : kDefaultFocalLengthFactor * static_cast<double>(std::max(width, height));
  camera.params = InitializeCameraParams(model, focal, width, height);
  return camera;
}

void CheckCameraIntrinsics(const Camera& camera) {
  const auto& model = CameraModelById(camera.model_id);
  if (static_cast<int>(camera.params.size()) != model.num_params) {
    throw std::invalid_argument(std::string("camera model ") + model.name + " takes " +
                                std::to_string(model.num_params) + " parameters, got " +
                                std::to_string(camera.params.size()));
  }
  if (camera.width == 0 || camera.height == 0) throw std::invalid_argument("camera with an empty image size");
  for (size_t i = 0; i < camera.params.size(); ++i) {
    if (!std::isfinite(camera.params[i])) {
      throw std::invalid_argument("camera parameter " + std::to_string(i + 1) + " is not a finite number");
    }
  }
  const double size = static_cast<double>(std::max(camera.width, camera.height));
  const int num_focals = HasTwoFocals(model.id) ? 2 : 1;
  for (int i = 0; i < num_focals; ++i) {
    const double f = camera.params[static_cast<size_t>(i)];
    if (!(f >= 1e-3 * size && f <= 1e3 * size)) {
      throw std::invalid_argument("focal length " + std::to_string(f) + " is outside [1e-3, 1e3] x " +
                                  std::to_string(static_cast<uint64_t>(size)) + " px (the image's larger side)");
    }
  }
}

Camera CameraFromParams(const std::string& model_name, uint64_t width, uint64_t height,
                        const std::vector<double>& params) {
  const auto& model = CameraModelByName(model_name);
  if (static_cast<int>(params.size()) != model.num_params) {
    throw std::invalid_argument("camera model " + model_name + " takes " +
                                std::to_string(model.num_params) + " parameters, got " +
                                std::to_string(params.size()));
  }
  Camera camera;
  camera.model_id = model.id;
  camera.width = width;
  camera.height = height;
  camera.params = params;
  camera.has_prior_focal_length = true;  // Given intrinsics are trusted like an EXIF prior.
  CheckCameraIntrinsics(camera);
  return camera;
}

}  // namespace cgmatch

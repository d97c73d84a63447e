// COLMAP's camera model ids, names and parameter counts, and how COLMAP initialises a
// camera from an image size (feature_extractor's defaults).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace cgmatch {

struct CameraModelInfo {
  int id;
  const char* name;
  int num_params;
};

// Returns the model or throws with the list of known names.
const CameraModelInfo& CameraModelByName(const std::string& name);
const CameraModelInfo& CameraModelById(int id);

// COLMAP's default focal when no EXIF focal is known (ImageReaderOptions::default_focal_length_factor).
constexpr double kDefaultFocalLengthFactor = 1.2;

struct Camera {
  uint32_t camera_id = 0;  // 0: not yet in a database.
  int model_id = 2;        // SIMPLE_RADIAL, COLMAP's default.
  uint64_t width = 0;
  uint64_t height = 0;
  std::vector<double> params;
  bool has_prior_focal_length = false;
};

// COLMAP's CameraModelInitializeParams: focal on every focal slot, principal point at the
// image centre (w/2, h/2), distortion zero (FOV: 1e-2).
std::vector<double> InitializeCameraParams(const CameraModelInfo& model, double focal_length,
                                           uint64_t width, uint64_t height);

// A camera for an image of the given size: EXIF focal (pixels) where known, else
// 1.2 * max(w, h) as COLMAP does; `has_prior_focal_length` records which.
Camera CameraFromImageSize(const std::string& model_name, uint64_t width, uint64_t height,
                           std::optional<double> exif_focal_px);

// Intrinsics COLMAP can work with: a known model with its number of parameters, a
// non-empty size, finite parameters, and focal lengths within [1e-3, 1e3] x max(width,
// height) (fields of view between ~0.06 and ~180 degrees). A focal of 0, -1 or 1e30 makes
// COLMAP's pixel thresholds zero, negative or denormal, and its RANSAC aborts in a CHECK.
// Throws std::invalid_argument saying which value is wrong.
void CheckCameraIntrinsics(const Camera& camera);

// Explicit intrinsics (e.g. "PINHOLE 640 480 500 500 320 240"), checked as above.
Camera CameraFromParams(const std::string& model_name, uint64_t width, uint64_t height,
                        const std::vector<double>& params);

}  // namespace cgmatch

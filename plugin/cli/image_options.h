// The image-reader flags shared by every command that adds images to a database,
// spelled like COLMAP's ImageReader options where COLMAP has them.
#pragma once

#include <CLI/CLI.hpp>
#include <sstream>
#include <string>

#include "localization/image_files.h"
#include "plugin/cli/progress_bar.h"

namespace cgmatch {

struct ImageOptionFlags {
  // The flags' defaults are the step's (COLMAP's unless the step says otherwise).
  explicit ImageOptionFlags(const ImageImportOptions& defaults = {})
      : camera_model(defaults.camera_model),
        camera_mode(CameraModeName(defaults.camera_mode)),
        skip_bad_images(defaults.skip_bad_images) {}
  std::string camera_model;
  std::string camera_mode;
  std::string camera_params;
  bool skip_bad_images = false;

  ImageImportOptions ToOptions() const {
    ImageImportOptions options;
    options.camera_model = camera_model;
    options.camera_mode = CameraModeFromString(camera_mode);
    std::string text = camera_params;
    for (auto& c : text) {
      if (c == ',') c = ' ';
    }
    std::istringstream values(text);
    for (double v; values >> v;) options.camera_params.push_back(v);
    if (!values.eof()) throw std::invalid_argument("--camera_params: '" + camera_params + "' is not a list of numbers");
    options.skip_bad_images = skip_bad_images;
    options.Check();
    return options;
  }
};

// AddImagesToDatabase with a progress bar on stderr.
inline ImageImportResult AddImagesWithProgress(ColmapDatabase* db, const std::string& image_path,
                                               const std::vector<std::string>& names, const ImageImportOptions& options) {
  ProgressBar bar("reading images", "images");
  auto result = AddImagesToDatabase(db, image_path, names, options, [&](size_t d, size_t t) { bar.Update(d, t); });
  bar.Finish();
  return result;
}

inline void AddImageOptionFlags(CLI::App* cmd, ImageOptionFlags* flags) {
  cmd->add_option("--camera_model", flags->camera_model, "COLMAP camera model of new cameras")->capture_default_str();
  cmd->add_option("--camera_mode", flags->camera_mode, "per_image, per_folder, single, or grouped (one camera per size and EXIF camera: make, model, focal length, or none)")->capture_default_str();
  cmd->add_option("--camera_params", flags->camera_params, "Given intrinsics for all images, e.g. \"f,cx,cy,k\"");
  cmd->add_flag("--skip_bad_images", flags->skip_bad_images, "Report missing/corrupt images and go on");
}

}  // namespace cgmatch

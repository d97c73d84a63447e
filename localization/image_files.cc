#include "localization/image_files.h"

#include <util/bitmap.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>
#include <stdexcept>

namespace cgmatch {
namespace fs = std::filesystem;

std::vector<std::string> ListImages(const std::string& image_path) {
  if (!fs::is_directory(image_path)) throw std::runtime_error(image_path + ": not a directory");
  static const std::set<std::string> kExtensions = {".jpg", ".jpeg", ".png", ".bmp", ".tif",
                                                    ".tiff", ".ppm", ".pgm", ".webp"};
  std::vector<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(image_path)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (kExtensions.count(ext)) names.push_back(fs::relative(entry.path(), image_path).generic_string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

ImageFileInfo ReadImageFileInfo(const std::string& image_path, const std::string& name) {
  const std::string path = (fs::path(image_path) / name).string();
  if (!fs::exists(path)) throw std::runtime_error(path + ": no such image file");
  colmap::Bitmap bitmap;
  if (!bitmap.Read(path, /*as_rgb=*/false)) throw std::runtime_error(path + ": cannot decode image");
  ImageFileInfo info;
  info.name = name;
  info.width = static_cast<uint64_t>(bitmap.Width());
  info.height = static_cast<uint64_t>(bitmap.Height());
  double focal = 0;
  if (bitmap.ExifFocalLength(&focal) && focal > 0) info.exif_focal_px = focal;
  return info;
}

CameraMode CameraModeFromString(const std::string& mode) {
  if (mode == "per_image") return CameraMode::kPerImage;
  if (mode == "per_folder") return CameraMode::kPerFolder;
  if (mode == "single") return CameraMode::kSingle;
  throw std::invalid_argument("unknown camera mode '" + mode + "' (per_image, per_folder, single)");
}

void ImageImportOptions::Check() const {
  const auto& model = CameraModelByName(camera_model);
  if (!camera_params.empty() && static_cast<int>(camera_params.size()) != model.num_params) {
    throw std::invalid_argument("camera model " + camera_model + " takes " + std::to_string(model.num_params) +
                                " parameters, --camera_params has " + std::to_string(camera_params.size()));
  }
}

ImageImportResult AddImagesToDatabase(ColmapDatabase* database, const std::string& image_path,
                                      const std::vector<std::string>& names, const ImageImportOptions& options,
                                      const std::function<void(size_t, size_t)>& progress) {
  options.Check();
  ImageImportResult result;
  std::vector<ImageFileInfo> infos;
  size_t done = 0;
  for (const auto& name : names) {
    if (progress) progress(done++, names.size());
    if (database->FindImage(name)) {
      ++result.num_existing;
      continue;
    }
    try {
      infos.push_back(ReadImageFileInfo(image_path, name));
    } catch (const std::runtime_error& e) {
      if (!options.skip_bad_images) throw;
      result.skipped.push_back(e.what());
    }
  }
  if (progress) progress(names.size(), names.size());
  SqliteTransaction txn(database->connection());
  std::map<std::string, camera_t> shared_cameras;  // folder (or "") -> camera
  for (const auto& info : infos) {
    const std::string group = options.camera_mode == CameraMode::kSingle ? std::string()
                              : options.camera_mode == CameraMode::kPerFolder
                                  ? fs::path(info.name).parent_path().generic_string()
                                  : info.name;
    auto it = shared_cameras.find(group);
    if (it == shared_cameras.end()) {
      const Camera camera = options.camera_params.empty()
                                ? CameraFromImageSize(options.camera_model, info.width, info.height, info.exif_focal_px)
                                : CameraFromParams(options.camera_model, info.width, info.height, options.camera_params);
      it = shared_cameras.emplace(group, database->AddCamera(camera)).first;
    } else {
      const auto camera = database->ReadCamera(it->second);
      if (camera->width != info.width || camera->height != info.height) {
        throw std::runtime_error(image_path + "/" + info.name + ": size " + std::to_string(info.width) + "x" +
                                 std::to_string(info.height) + " differs from the shared camera's " +
                                 std::to_string(camera->width) + "x" + std::to_string(camera->height));
      }
    }
    database->AddImage(info.name, it->second);
    ++result.num_added;
  }
  txn.Commit();
  return result;
}

}  // namespace cgmatch

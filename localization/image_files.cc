#include "localization/image_files.h"

#include <FreeImage.h>
#include <util/bitmap.h>

#include "db_io/text_fields.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <set>
#include <stdexcept>

namespace cgmatch {
namespace fs = std::filesystem;

std::vector<std::string> ListImages(const std::string& image_path) {
  if (!fs::is_directory(image_path)) throw std::runtime_error(image_path + ": not a directory");
  static const std::set<std::string> kExtensions = {".jpg", ".jpeg", ".png", ".bmp", ".tif",
                                                    ".tiff", ".ppm", ".pgm", ".webp"};
  std::vector<std::string> names;
  // Names as the user sees them in the folder: a symlinked image keeps its own name
  // (fs::relative would resolve the link to its target's path), so two links to one file
  // are two images, as COLMAP's feature_extractor records them.
  fs::path root = fs::path(image_path).lexically_normal();
  if (!root.has_filename()) root = root.parent_path();
  for (const auto& entry : fs::recursive_directory_iterator(image_path)) {
    if (!entry.is_regular_file()) continue;
    std::string ext = entry.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    if (kExtensions.count(ext)) names.push_back(entry.path().lexically_normal().lexically_relative(root).generic_string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

namespace {

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// Walks the JPEG's segments from the start-of-image marker, skipping each scan's entropy-coded
// data, up to the end-of-image marker. Data appended after it (a phone's motion-photo video,
// say) is not looked at, and an EXIF thumbnail is inside a segment, so its own markers are
// skipped with it.
bool JpegIsComplete(const std::string& bytes) {
  const auto at = [&](size_t i) { return static_cast<unsigned char>(bytes[i]); };
  const size_t n = bytes.size();
  if (n < 4 || at(0) != 0xFF || at(1) != 0xD8) return false;
  size_t pos = 2;
  while (true) {
    if (pos >= n || at(pos) != 0xFF) return false;
    while (pos < n && at(pos) == 0xFF) ++pos;  // Fill bytes.
    if (pos >= n) return false;
    const unsigned marker = at(pos++);
    if (marker == 0xD9) return true;
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // No length field.
    if (pos + 2 > n) return false;
    const size_t length = (static_cast<size_t>(at(pos)) << 8) | at(pos + 1);
    if (length < 2 || pos + length > n) return false;
    pos += length;
    if (marker != 0xDA) continue;
    // Entropy-coded data runs to the next marker: 0xFF not followed by 0x00 (a stuffed
    // byte), a restart marker or another fill byte.
    while (true) {
      if (pos + 1 >= n) return false;
      const unsigned next = at(pos + 1);
      if (at(pos) == 0xFF && next != 0x00 && next != 0xFF && !(next >= 0xD0 && next <= 0xD7)) break;
      ++pos;
    }
  }
}

// Walks the PNG's chunks up to IEND.
bool PngIsComplete(const std::string& bytes) {
  const auto at = [&](size_t i) { return static_cast<unsigned char>(bytes[i]); };
  size_t pos = 8;  // The signature.
  while (pos + 12 <= bytes.size()) {
    const size_t length = (static_cast<size_t>(at(pos)) << 24) | (static_cast<size_t>(at(pos + 1)) << 16) |
                          (static_cast<size_t>(at(pos + 2)) << 8) | at(pos + 3);
    if (bytes.compare(pos + 4, 4, "IEND") == 0) return true;
    if (length > bytes.size() - pos - 12) return false;
    pos += 12 + length;
  }
  return false;
}

}  // namespace

ImageHeader CheckImageFile(const std::string& path) {
  if (!fs::exists(path)) throw std::runtime_error(path + ": no such image file");
  if (!fs::is_regular_file(path)) throw std::runtime_error(path + ": not a regular file");
  const FREE_IMAGE_FORMAT format = FreeImage_GetFileType(path.c_str(), 0);
  if (format == FIF_UNKNOWN) throw std::runtime_error(path + ": cannot decode image (not an image format COLMAP reads)");
  FIBITMAP* header = FreeImage_Load(format, path.c_str(), FIF_LOAD_NOPIXELS);
  if (!header) throw std::runtime_error(path + ": cannot decode image (unreadable header)");
  ImageHeader result{FreeImage_GetWidth(header), FreeImage_GetHeight(header)};
  const FREE_IMAGE_TYPE type = FreeImage_GetImageType(header);
  const unsigned bpp = FreeImage_GetBPP(header);
  FreeImage_Unload(header);
  if (type != FIT_BITMAP) {
    throw std::runtime_error(path + ": " + std::to_string(bpp) +
                             "-bit-per-pixel image of 16-bit or float channels; COLMAP reads 8-bit images only");
  }
  if (result.width == 0 || result.height == 0) throw std::runtime_error(path + ": image has no pixels");
  if (result.width * result.height > kMaxImagePixels) {
    throw std::runtime_error(path + ": image of " + std::to_string(result.width) + " x " + std::to_string(result.height) +
                             " pixels is over the limit of " + std::to_string(kMaxImagePixels) + " pixels");
  }
  if (format == FIF_JPEG && !JpegIsComplete(ReadBytes(path))) {
    throw std::runtime_error(path + ": truncated JPEG (its segments end before the end-of-image marker)");
  }
  if (format == FIF_PNG && !PngIsComplete(ReadBytes(path))) {
    throw std::runtime_error(path + ": truncated PNG (its chunks end before IEND)");
  }
  return result;
}

namespace {

// EXIF's Make and Model, "make/model"; empty when EXIF has neither. (COLMAP's
// Bitmap::ExifCameraModel gives nothing unless a focal length is recorded as well.)
std::string ExifMakeAndModel(const colmap::Bitmap& bitmap) {
  std::string text;
  for (const char* key : {"Make", "Model"}) {
    FITAG* tag = nullptr;
    if (FreeImage_GetMetadata(FIMD_EXIF_MAIN, const_cast<FIBITMAP*>(bitmap.Data()), key, &tag) && tag) {
      text += FreeImage_TagToString(FIMD_EXIF_MAIN, tag);
    }
    text += '/';
  }
  return text == "//" ? std::string() : text;
}

}  // namespace

ImageFileInfo ReadImageFileInfo(const std::string& image_path, const std::string& name) {
  const std::string path = (fs::path(image_path) / name).string();
  CheckImageFile(path);
  colmap::Bitmap bitmap;
  if (!bitmap.Read(path, /*as_rgb=*/false)) throw std::runtime_error(path + ": cannot decode image");
  ImageFileInfo info;
  info.name = name;
  info.width = static_cast<uint64_t>(bitmap.Width());
  info.height = static_cast<uint64_t>(bitmap.Height());
  double focal = 0;
  if (bitmap.ExifFocalLength(&focal) && focal > 0) info.exif_focal_px = focal;
  info.exif_camera = ExifMakeAndModel(bitmap);
  return info;
}

CameraMode CameraModeFromString(const std::string& mode) {
  if (mode == "per_image") return CameraMode::kPerImage;
  if (mode == "per_folder") return CameraMode::kPerFolder;
  if (mode == "single") return CameraMode::kSingle;
  if (mode == "grouped") return CameraMode::kGrouped;
  throw std::invalid_argument("unknown camera mode '" + mode + "' (per_image, per_folder, single, grouped)");
}

std::string CameraModeName(CameraMode mode) {
  switch (mode) {
    case CameraMode::kPerFolder:
      return "per_folder";
    case CameraMode::kSingle:
      return "single";
    case CameraMode::kGrouped:
      return "grouped";
    case CameraMode::kPerImage:
      break;
  }
  return "per_image";
}

void ImageImportOptions::Check() const {
  const auto& model = CameraModelByName(camera_model);
  if (!camera_params.empty() && static_cast<int>(camera_params.size()) != model.num_params) {
    throw std::invalid_argument("camera model " + camera_model + " takes " + std::to_string(model.num_params) +
                                " parameters, --camera_params has " + std::to_string(camera_params.size()));
  }
}

namespace {

// The images of one group share a camera.
std::string CameraGroup(const ImageFileInfo& info, CameraMode mode) {
  switch (mode) {
    case CameraMode::kSingle:
      return {};
    case CameraMode::kPerFolder:
      return fs::path(info.name).parent_path().generic_string();
    case CameraMode::kGrouped: {
      // The focal length in pixels is in the key as well as EXIF's string: two sizes of one
      // camera's images have different pixel focal lengths.
      std::ostringstream key;
      key.precision(17);
      key << info.width << 'x' << info.height << ' ' << info.exif_focal_px.value_or(0) << ' ' << info.exif_camera;
      return key.str();
    }
    case CameraMode::kPerImage:
      break;
  }
  return info.name;
}

}  // namespace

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
      if (const std::string why = WhyNameIsNotAField(name); !why.empty()) {
        throw std::runtime_error((fs::path(image_path) / name).string() + ": the image name " + why +
                                 "; rename the file");
      }
      infos.push_back(ReadImageFileInfo(image_path, name));
    } catch (const std::runtime_error& e) {
      if (!options.skip_bad_images) throw;
      result.skipped.push_back(e.what());
    }
  }
  if (progress) progress(names.size(), names.size());
  SqliteTransaction txn(database->connection());
  std::map<std::string, camera_t> shared_cameras;  // CameraGroup -> camera
  for (const auto& info : infos) {
    const std::string group = CameraGroup(info, options.camera_mode);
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

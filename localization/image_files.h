// Image files on disk -> images and cameras in a database, read through COLMAP's own
// Bitmap so that sizes and EXIF focal lengths are exactly what COLMAP's feature
// extractor would record.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "db_io/camera_models.h"
#include "db_io/colmap_database.h"

namespace cgmatch {

struct ImageFileInfo {
  std::string name;  // Relative to the image root, '/'-separated.
  uint64_t width = 0;
  uint64_t height = 0;
  std::optional<double> exif_focal_px;
  std::string exif_camera;  // EXIF's "make/model"; empty without either.
};

// Image names under `image_path` (recursive, COLMAP's usual extensions), sorted.
std::vector<std::string> ListImages(const std::string& image_path);

// The one verdict on an image file that every command gives before decoding it, so that
// `match-pair`, `match` and the database commands accept and refuse the same files:
//  - a format and pixel type that COLMAP's reader (FreeImage) decodes and converts to grey,
//    i.e. 1-32 bit-per-pixel bitmaps; 16-bit-per-channel and float images are refused, as
//    COLMAP's feature_extractor refuses them;
//  - at most kMaxImagePixels pixels, read from the header before any pixel is allocated (a
//    header claiming 60000 x 60000 would otherwise allocate gigabytes);
//  - JPEG and PNG files complete: a JPEG whose last scan has no end marker, or a PNG
//    without its IEND chunk, is truncated (decoders fill the missing rows with grey).
// Throws std::runtime_error naming the file and saying what is wrong.
constexpr uint64_t kMaxImagePixels = uint64_t{1} << 28;  // 16384 x 16384; a 3x larger RGB decode.
struct ImageHeader {
  uint64_t width = 0;
  uint64_t height = 0;
};
ImageHeader CheckImageFile(const std::string& path);

// Reads the header/pixels of one image (after CheckImageFile); throws std::runtime_error naming the file when it
// is missing or cannot be decoded.
ImageFileInfo ReadImageFileInfo(const std::string& image_path, const std::string& name);

// kGrouped: images that the EXIF (or its absence) cannot tell apart share a camera: the same
// size, make, model and focal length, or the same size and no EXIF camera. It is how
// AliceVision and openMVG group intrinsics. A camera shared by the views that really share it
// is estimated from all of them (with COLMAP's one camera per image, a focal length that
// EXIF does not give is refined from each image's points alone).
enum class CameraMode { kPerImage, kPerFolder, kSingle, kGrouped };
CameraMode CameraModeFromString(const std::string& mode);
std::string CameraModeName(CameraMode mode);  // CameraModeFromString's spelling.

struct ImageImportOptions {
  std::string camera_model = "SIMPLE_RADIAL";  // COLMAP's default model.
  CameraMode camera_mode = CameraMode::kPerImage;
  std::vector<double> camera_params;  // Given intrinsics (all images); empty: from size/EXIF.
  bool skip_bad_images = false;       // Report unreadable images and go on instead of stopping.
  void Check() const;
};

struct ImageImportResult {
  size_t num_added = 0;
  size_t num_existing = 0;
  std::vector<std::string> skipped;  // "name: why" for each unreadable image.
};

// Adds the images (names relative to image_path) that the database does not have yet,
// with cameras as COLMAP would create them; all in one transaction.
// `progress(done, total)` is called after each image is read.
ImageImportResult AddImagesToDatabase(ColmapDatabase* database, const std::string& image_path,
                                      const std::vector<std::string>& names, const ImageImportOptions& options,
                                      const std::function<void(size_t, size_t)>& progress = {});

}  // namespace cgmatch

// `cgmatch database create` as a library call: a COLMAP database with the images of a folder
// (cameras from EXIF or the given model), or with the cameras and images of a COLMAP model
// and their ids (hloc's create_db_from_model). `database info` reads a database with
// db_io/database_summary.h.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "localization/image_files.h"
#include "plugin/step.h"

namespace cgmatch {

struct CreateDatabaseOptions {
  std::string database_path;   // Created if missing; images already in it are kept.
  std::string image_path;      // Every image under this folder,
  std::string reference_path;  // or the cameras and images of this model (exactly one of the two).
  ImageImportOptions images;
};

struct CreateDatabaseResult {
  size_t num_cameras = 0, num_images = 0;   // In the database afterwards.
  std::vector<std::string> skipped_images;  // Unreadable images (with images.skip_bad_images), and why.
};

// A database this call created is removed again when it fails (plugin/new_database_guard.h).
CreateDatabaseResult CreateDatabase(const CreateDatabaseOptions& options, const StepCallbacks& callbacks = {});

}  // namespace cgmatch
